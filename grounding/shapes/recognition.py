"""Recognition by accumulated views: each tracker's match cost to every concept, summed over its views.

One view of an object is often not enough to tell its concept: one arm of an L is a long box to
the laser, the outer corner of an L a crate's corner. So a tracker is not matched once, at birth,
but every ``MATCH_EVERY`` ticks while it is seen (views with at least ``MIN_SUPPORT`` readings and
both bounding rays inside the scan), each view against each concept separately: Eq 14 (the view,
a one-view shape, moved onto the concept's shape; ``grounding.shapes.shape_search``), then the view's
match cost (``grounding.shapes.match.match_cost``). Each concept keeps its own estimate of the object's
frame in the map, and a later view is refined from it (the object has not moved, to first order),
searching every start as well when the refined cost is above the bound: the full search alone
misses a narrow basin now and then (an L's outer corner: 7e-3 on one view, 1e-6 on the next).

A concept's *accumulated cost* sums its views' match costs, each capped at the bound: a view the
concept does not explain (its cost above the bound, or a search that missed) costs the bound
whatever its cost, so the sum counts the views a concept fails to explain first and its fits to the
others second, and one early view of something else (the tracker born on part of the object) is
outweighed by the views after it. The tracker is followed by Eq 14
(``grounding.shapes.object_pose.ObjectPoses``) as the concept of least accumulated cost once that concept
explains a view (``grounding.shapes.match.MATCH_BOUND``), and re-matched when another concept's
accumulated cost falls below the followed one's by more than ``SWITCH_VIEWS`` views' worth (the
bound each): the L seen arm-first is followed as a long box until views show both arms, which no
box explains (1e-3 and more against the L's 1e-6), and from then on as the L; two boxes a view
does not tell apart do not trade places on every view. The switch moves loc(tau)'s frame;
``ObjectPoses`` gives no loc on the tick after it, so no delta spans two frames (its module doc).

A concept whose accumulated cost exceeds the least by more than ``PRUNE_VIEWS`` views' worth is no
longer tried on that tracker (the search is the cost, and it is that many views behind), and a
tracker no concept explains in ``MATCH_TRIES`` views is taken for no object (a phantom, a wall's
edge) and no longer tried. It reads percepts and the pose estimate only, never the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from grounding.objects.percepts import DEFAULT_HOLD, Percepts
from grounding.shapes.match import MATCH_BOUND, match_cost
from grounding.shapes.object_pose import ObjectPoses, view_shape
from grounding.shapes.shape import ShapeConfig, ShapeModel
from grounding.shapes.shape_search import refine_match, shape_distance
from sim.sensors import Pose

MIN_SUPPORT = 5
"""Readings a tracker's view needs before it is matched to the concepts."""
MATCH_TRIES = 5
"""Views a tracker gets to come within the bound of some concept before it is taken for none."""
MATCH_EVERY = 10
"""Ticks between a tracker's views (1 s). On the l-shape trials of seeds 0 and 1 (34 trackers on
an L): every 5 ticks with ``PRUNE_VIEWS`` 4, 11 recognised as the L in 6.7 CPU s; every 10 with
2, 10 in 6.1 s; every 5 with 2, 8 in 6.3 s (the recognizer matching once: 4 of the 19 on seed 0)."""
SEARCH = ShapeConfig(nudge=0.1, nudged=6)
"""The full search's settings: the offset nudged 10 cm, not 3, around 6 of the best headings, not
3 (one view of an L, 48 views around it: its alignment found on 29, not 22)."""
SWITCH_VIEWS = 1.0
"""A followed tracker is re-matched when another concept's accumulated cost is below its own by
more than this many times the bound (views it explains and the followed concept does not)."""
PRUNE_VIEWS = 3.0
"""A concept more than this many times the bound behind the least accumulated cost is no longer
tried (the full search of a concept that explains nothing is most of recognition's cost; with 2,
an L seen arm-first for three views, its search missing each, is dropped before its inside shows)."""


@dataclass
class Evidence:
    """One tracker's accumulated match costs, per concept (parallel to the recognizer's shapes).

    ``total[c]`` sums the views' match costs to concept c, each capped at the bound;
    ``explained[c]`` counts the views within the bound; ``where[c]`` is the object's frame in the
    map by concept c's last match; ``last[c]`` the last view's (uncapped) cost.
    """

    total: dict[int, float] = field(default_factory=dict)
    explained: dict[int, int] = field(default_factory=dict)
    last: dict[int, float] = field(default_factory=dict)
    where: dict[int, Pose] = field(default_factory=dict)
    pruned: set[int] = field(default_factory=set)
    seen: int = 0
    """How many views the tracker has had."""

    def cost(self, concept: int) -> float:
        """Concept's accumulated cost (inf: never matched, or pruned)."""
        if concept in self.pruned:
            return float("inf")
        return self.total.get(concept, float("inf"))

    def best(self) -> tuple[float, int] | None:
        """(accumulated cost, concept) of least cost, None before any view."""
        costs = [(self.cost(c), c) for c in self.total if c not in self.pruned]
        return min(costs) if costs else None


class FollowsObjects(Protocol):
    """The part of the loop's perception (``grounding.pipeline.Perception``) the recognizer sets."""

    objects: ObjectPoses | None


class Recognizer:
    """Matches the trackers seen to the concepts' shapes by accumulated views (module doc) and
    has the matched ones followed by Eq 14 (``ObjectPoses`` set on the perception).

    Args:
        shapes: each concept's shape, by its label.
        perception: the loop's perception (its ``objects`` is set).
        bound: the largest accumulated match cost, m^2 (``grounding.shapes.match.MATCH_BOUND``).
    """

    def __init__(
        self, shapes: dict[str, ShapeModel], perception: FollowsObjects, bound: float | None = None
    ) -> None:
        self.labels = sorted(shapes)
        self.shapes = {i: shapes[name] for i, name in enumerate(self.labels)}
        self.bound = MATCH_BOUND if bound is None else bound
        self.objects = ObjectPoses(period=DEFAULT_HOLD)
        perception.objects = self.objects
        self.evidence: dict[int, Evidence] = {}
        self.tried_at: dict[int, int] = {}
        self.concept: dict[int, str] = {}
        """The label of the concept each followed tracker is followed as now (or inherited)."""
        self.switches: list[tuple[int, float, str, str]] = []
        """(tracker, t, from, to) of every re-match to another concept."""
        self.ticks = 0

    def observe(self, percepts: Percepts) -> None:
        """Add this tick's views to the evidence (a match or re-match takes effect next tick)."""
        self.ticks += 1
        for tracker, followed in self.objects.matched.items():
            self.concept.setdefault(tracker, self.labels[followed.concept])
        robot = Pose(*map(float, percepts.pose))
        ranges = np.asarray(percepts.ranges, dtype=np.float64)
        n = len(ranges)
        for snapshot in percepts.snapshots:
            tracker = snapshot.tracker
            if tracker is None:
                continue
            if self.ticks - self.tried_at.get(tracker, -MATCH_EVERY) < MATCH_EVERY:
                continue
            evidence = self.evidence.setdefault(tracker, Evidence())
            followed = self.objects.matched.get(tracker)
            if followed is None and evidence.seen >= MATCH_TRIES:
                continue  # no concept explained its views: a phantom, a wall's edge
            support = tuple(int(i) for i in snapshot.support)
            if len(support) < MIN_SUPPORT or support[0] < 1 or support[-1] > n - 2:
                continue
            self.tried_at[tracker] = self.ticks
            self.add_view(evidence, robot, view_shape(support, ranges))
            self._follow(tracker, evidence, percepts.t)

    def add_view(self, evidence: Evidence, robot: Pose, view: ShapeModel) -> None:
        """One view's match cost to every concept still tried, into ``evidence``."""
        evidence.seen += 1
        for concept, shape in self.shapes.items():
            if concept in evidence.pruned:
                continue
            best: tuple[float, Pose] | None = None
            last = evidence.where.get(concept)
            if last is not None:  # from this concept's last estimate of the object's frame
                in_object = refine_match(shape, view, last.relative(robot)).transform
                best = (match_cost(shape, view, in_object), in_object)
            if best is None or best[0] > self.bound:
                in_object = shape_distance(shape, view, SEARCH).transform  # every start
                cost = match_cost(shape, view, in_object)
                if best is None or cost < best[0]:
                    best = (cost, in_object)
            cost, in_object = best
            evidence.total[concept] = evidence.total.get(concept, 0.0) + min(cost, self.bound)
            evidence.explained[concept] = evidence.explained.get(concept, 0) + (cost <= self.bound)
            evidence.last[concept] = cost
            evidence.where[concept] = robot.compose(in_object.inverse())
        least = min(evidence.total[c] for c in evidence.total if c not in evidence.pruned)
        for concept in evidence.total:
            if evidence.total[concept] > least + PRUNE_VIEWS * self.bound:
                evidence.pruned.add(concept)

    def _follow(self, tracker: int, evidence: Evidence, t: float) -> None:
        """Follow ``tracker`` as its concept of least accumulated cost once that explains a view;
        re-match it when another's is lower by more than ``SWITCH_VIEWS`` bounds."""
        best = evidence.best()
        if best is None or not evidence.explained.get(best[1], 0):
            return
        cost, concept = best
        followed = self.objects.matched.get(tracker)
        if followed is not None and (
            followed.concept == concept
            or cost >= evidence.cost(followed.concept) - SWITCH_VIEWS * self.bound
        ):
            return
        label = self.labels[concept]
        if followed is not None:
            self.switches.append((tracker, t, self.labels[followed.concept], label))
        self.objects.match(tracker, concept, self.shapes[concept], evidence.where[concept])
        self.concept[tracker] = label
