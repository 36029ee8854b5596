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

**One view's match** (``match_view``): from the concept's last estimate of the object's frame
when there is one (Levenberg-Marquardt alone), else, or when that fit is not ``GOOD``, the full
multi-start search (``SEARCH``), and when that is not ``GOOD`` either, seeds along the line of
sight (``line_of_sight_seeds``: a view sees the near side of an object, whose middle lies behind
it; the full search seeds the middles to coincide and ranks its headings there on two readings a
view, which misses a flat face seen close up: a crate's 0.55 m face from 2 cm, a bin's long face
against the robot's front). A wrong concept's view is searched as hard as the right one's, so
the costs compared are each concept's true best fit, not the luck of its starts.

**Keying by evidence** (``decide``): which concept an object is, for counting what was done to
it (the push trials' pushability), is decided over all its views, not taken from whichever
concept was followed last: the concept of least median view cost (uncapped), when that median is
within ``KEY_BOUND`` (tighter than the bound a view is followed by), over at least ``KEY_VIEWS``
views, and the next concept's median at least
``KEY_MARGIN`` times it; otherwise *undecided*: a flat face that a bin's side and a crate's side
explain alike is left uncounted rather than counted for the wrong concept. Several trackers
known to be one object (the one object the experimenter placed) pool their views.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Protocol, TypeVar

import numpy as np

from grounding.objects.percepts import DEFAULT_HOLD, Percepts
from grounding.shapes.match import MATCH_BOUND, match_cost
from grounding.shapes.object_pose import ObjectPoses, view_shape
from grounding.shapes.shape import ShapeConfig, ShapeModel
from grounding.shapes.shape_search import cross_terms, refine_match, shape_distance
from sim.sensors import Pose

MIN_SUPPORT = 5
"""Readings a tracker's view needs before it is matched to the concepts."""
MATCH_TRIES = 5
"""Views a tracker gets to come within the bound of some concept before it is taken for none."""
MATCH_EVERY = 10
"""Ticks between a tracker's views (1 s). On the l-shape trials of seeds 0 and 1 (34 trackers on
an L): every 5 ticks with ``PRUNE_VIEWS`` 4, 11 recognised as the L in 6.7 CPU s; every 10 with
2, 10 in 6.1 s; every 5 with 2, 8 in 6.3 s (the recognizer matching once: 4 of the 19 on seed 0)."""
SEARCH = ShapeConfig(nudge=0.2, nudged=20, refine=8)
"""The full search's settings: the offset nudged 20 cm, not 3, around 20 of the best headings,
not 3, and 8 refined, not 4. On 216 synthetic views (6 kinds, 9 headings, 2 to 120 cm from the
robot's disc; ``tests``' catalogue shapes), a view's own kind fit above the bound on 25 with
(0.1 m, 6, 4), on 9 with these at the same time per search (1.0 ms), and on none with the
line-of-sight seeds after them (``match_view``; 4 ms a search where they run)."""
GOOD = MATCH_BOUND / 4
"""m^2: a view's fit this good is taken without searching further (right fits measure 1e-6 to
2e-5; the fits of a look-alike's flat face 3e-5 to 2e-4)."""
LOS_HEADINGS = 36
"""Headings of the line-of-sight seeds (every 10 degrees)."""
LOS_DEPTHS = (1 / 3, 2 / 3, 1.0)
"""How far behind the view's middle the line-of-sight seeds put the shape's middle, as shares of
the shape's mean distance from its middle to its readings."""
LOS_KEEP = 4
"""The line-of-sight seeds of least cost refined (Levenberg-Marquardt)."""
K = TypeVar("K")

ON_SURFACE = 0.05
"""m: the median distance from a view's readings to the shape's nearest readings above which a
match is no fit (``on_surface``; readings 1 cm noisy, a shape's views a few cm apart)."""

KEY_MARGIN = 3.0
"""The next concept's median view cost must be at least this many times the best one's for an
object to be keyed to the best (``decide``)."""
KEY_BOUND = MATCH_BOUND / 10
"""m^2: the best concept's median view cost must be within this for an object to be keyed to it
(``decide``): tighter than the bound a view is followed by. On ``look-alikes-dev`` (a box-medium,
a box-small and a crate, 42 push trials of seed 0) right keys' medians were 3e-7 to 1.3e-5; a
crate's face sliding along the box-medium's (the crate's own concept, from an inspection cut
short, lacking that side) 4.5e-5 to 6.1e-5, keyed wrong on 6 trials with the bound alone."""
KEY_VIEWS = 2
"""Views an object needs before it is keyed to a concept (``decide``)."""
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
    views: dict[int, list[float]] = field(default_factory=dict)
    """Each concept's (uncapped) match cost on each view it was tried on (``decide``)."""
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


def line_of_sight_seeds(
    shape: ShapeModel, view: ShapeModel, headings: int = LOS_HEADINGS
) -> np.ndarray:
    """Starts (x, y, theta) of the view in the shape's frame with the shape's middle behind the
    view's middle along the line of sight (the viewer is the view frame's origin), at each of
    ``headings`` headings and ``LOS_DEPTHS`` depths; rows of an (N, 3) array."""
    a = shape.thinned(SEARCH.distance_points)
    ca = np.asarray(a.centroid, dtype=np.float64)
    reach = float(np.mean(np.hypot(*(a.world_points() - ca).T)))
    cb = np.asarray(view.centroid, dtype=np.float64)
    sight = cb / max(1e-9, float(np.hypot(*cb)))
    seeds = []
    for k in range(headings):
        gamma = 2.0 * math.pi * k / headings
        c, s = math.cos(gamma), math.sin(gamma)
        for depth in LOS_DEPTHS:
            q = cb + depth * reach * sight  # lands on the shape's middle
            seeds.append((ca[0] - (c * q[0] - s * q[1]), ca[1] - (s * q[0] + c * q[1]), gamma))
    return np.array(seeds, dtype=np.float64).reshape(-1, 3)


def match_view(
    shape: ShapeModel, view: ShapeModel, seed: Pose | None = None, good: float = GOOD
) -> tuple[float, Pose]:
    """One view's match cost to ``shape`` and the view's pose in the shape's frame (module doc):
    from ``seed`` (the view's pose by the last estimate) alone when that fit is within ``good``,
    else the full search, else the line-of-sight seeds as well; the least cost found."""
    best: tuple[float, Pose] | None = None

    def consider(in_object: Pose) -> None:
        nonlocal best
        cost = match_cost(shape, view, in_object)
        if not on_surface(shape, view, in_object):
            cost = math.inf  # the view put where no reading of the shape is: no fit at all
        if best is None or cost < best[0]:
            best = (cost, in_object)

    if seed is not None:
        consider(refine_match(shape, view, seed).transform)
    if best is None or best[0] > good:
        consider(shape_distance(shape, view, SEARCH).transform)  # every start
    if best[0] > good:  # type: ignore[index]
        seeds = line_of_sight_seeds(shape, view)
        thin = shape.thinned(SEARCH.distance_points)
        ranked = sorted(
            range(len(seeds)), key=lambda k: cross_terms(thin, view, Pose(*seeds[k]))[0]
        )
        for k in ranked[:LOS_KEEP]:
            consider(refine_match(shape, view, Pose(*map(float, seeds[k]))).transform)
    return best  # type: ignore[return-value]


def on_surface(shape: ShapeModel, view: ShapeModel, in_object: Pose) -> bool:
    """Whether the view's readings, moved into the shape's frame, lie on the shape's readings:
    their median distance to the nearest reading of the shape within ``ON_SURFACE``. The match
    cost counts only the error vectors a pair of views constrains, so a view moved off the
    shape's outline, where no view of the shape saw anything, can cost nothing."""
    points = in_object.to_world(view.world_points())
    outline = shape.world_points()
    gaps = np.sqrt(((points[:, None, :] - outline[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
    return bool(np.median(gaps) <= ON_SURFACE)


@dataclass(frozen=True)
class Verdict:
    """Which concept an object is by its views (``decide``): the concept (None: undecided), the
    median view cost of each concept, how many views, and why, in words."""

    concept: int | str | None
    medians: dict
    views: int
    why: str


def decide(
    costs: dict[int | str, Sequence[float]],
    bound: float = KEY_BOUND,
    margin: float = KEY_MARGIN,
    min_views: int = KEY_VIEWS,
) -> Verdict:
    """The concept an object's views say it is, or undecided (module doc).

    Args:
        costs: each concept's (uncapped) match cost on each of the object's views; a concept
            given no views (dropped as far behind) does not compete.
        bound: the median cost the best concept must be within, m^2.
        margin: how many times the best median the next one must be.
        min_views: fewer views of the best concept than this decide nothing.

    >>> decide({"bin": [1e-6, 2e-6, 1e-4], "crate": [5e-5, 6e-5, 8e-5]}).concept
    'bin'
    >>> decide({"bin": [4e-5, 5e-5], "crate": [5e-5, 6e-5]}).concept is None
    True
    """
    medians = {c: float(np.median(v)) for c, v in costs.items() if len(v)}
    if not medians:
        return Verdict(None, {}, 0, "no view matched")
    order = sorted(medians, key=lambda c: (medians[c], str(c)))
    best = order[0]
    n = len(costs[best])
    nxt = medians[order[1]] if len(order) > 1 else math.inf
    said = f"{best} {medians[best]:.2g} over {n} views, next " + (
        f"{order[1]} {nxt:.2g}" if len(order) > 1 else "none"
    )
    if medians[best] > bound:
        return Verdict(None, medians, n, f"undecided: no concept within the bound ({said})")
    if n < min_views:
        return Verdict(None, medians, n, f"undecided: {n} of {min_views} views ({said})")
    if nxt < margin * max(medians[best], 1e-12):
        return Verdict(
            None, medians, n, f"undecided: the next within the margin x{margin:g} ({said})"
        )
    return Verdict(best, medians, n, said)


def pooled(evidences: Iterable[Evidence]) -> dict[int, list[float]]:
    """The views of several trackers known to be one object, per concept (``Evidence.views``);
    a concept dropped on any of them (``pruned``) does not compete."""
    return pool({c: v for c, v in e.views.items() if c not in e.pruned} for e in evidences)


def pool(views: Iterable[dict[K, Sequence[float]]]) -> dict[K, list[float]]:
    """Several trackers' view costs per concept (each tracker's concepts still tried on it) as
    one object's: the concepts every tracker still tried, their views together."""
    out: dict[K, list[float]] = {}
    kept: set[K] | None = None
    for per in views:
        kept = set(per) if kept is None else kept & set(per)
        for concept, costs in per.items():
            out.setdefault(concept, []).extend(float(c) for c in costs)
    return {c: v for c, v in out.items() if kept is not None and c in kept}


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
            last = evidence.where.get(concept)  # this concept's last estimate of the frame
            seed = last.relative(robot) if last is not None else None
            cost, in_object = match_view(shape, view, seed, good=min(GOOD, self.bound))
            evidence.views.setdefault(concept, []).append(cost)
            evidence.total[concept] = evidence.total.get(concept, 0.0) + min(cost, self.bound)
            evidence.explained[concept] = evidence.explained.get(concept, 0) + (cost <= self.bound)
            evidence.last[concept] = cost
            evidence.where[concept] = robot.compose(in_object.inverse())
        least = min(evidence.total[c] for c in evidence.total if c not in evidence.pruned)
        for concept in evidence.total:
            if evidence.total[concept] > least + PRUNE_VIEWS * self.bound:
                evidence.pruned.add(concept)

    def verdict(self, trackers: Iterable[int]) -> Verdict:
        """Which concept (its label) the object seen as ``trackers`` is by all their views, or
        undecided (``decide``; several trackers are taken to be one object)."""
        views = pooled(self.evidence[t] for t in trackers if t in self.evidence)
        return decide({self.labels[c]: v for c, v in views.items()})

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
