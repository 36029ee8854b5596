"""Binding: a goal's subject (a label, a concept, a tracker id) -> a live tracker the robot sees.

A goal's label names a concept (``kb.ontology.Label``); the right tracker is one whose view matches
that concept's prototype shape (issue 9): ``ConceptBinder``, which also has the bound tracker's
loc(tau) and head(tau) come from Eq 14 (``grounding.shapes.object_pose.ObjectPoses``). ``NearestInView``
is the explicit stand-in (``--nearest``): a label or concept binds to the nearest tracker in view
and the trace says so. A goal on ``tracker N`` binds to tracker N when it is in view. A ``Binder``
is any object with ``how`` and ``candidates``; one with ``bound_to(goal, tracker, perception)`` is
told which tracker was bound, and one with ``why`` says why it found none.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np

from grounding.shapes.match import MATCH_BOUND, match_cost, match_cost_reference  # noqa: F401  (re-exported)
from grounding.shapes.object_pose import object_pose, view_shape
from grounding.shapes.shape import ShapeModel, pack
from kb.errors import ShapeError
from kb.ontology import PerceptGoal, Point
from kb.rules import ref_id
from planner.ablation import off
from sim.sensors import Pose

MARGIN = 1.5
"""A tracker binds to a concept only when its accumulated match cost to the next-best labelled
concept is at least this many times its cost to the best (a look-alike within the margin is in
doubt, and more views are taken before committing)."""
VIEWS = 3
"""Views of a tracker whose match costs are accumulated before it may be bound."""
KEEP = 15
"""The most recent views whose match costs are kept per tracker (their median is the accumulated cost)."""


class TickLike(Protocol):
    """The part of ``grounding.pipeline.Percepts`` binding reads."""

    trackers: Sequence[object]

    def of(self, tracker: int | None) -> dict[str, object]: ...


class Binder(Protocol):
    """Which live trackers may be a goal's subject, best first."""

    how: str
    """How it binds, for the trace (``nearest tracker in view (stand-in for shape membership)``)."""

    def candidates(self, goal: PerceptGoal, percepts: TickLike) -> tuple[int, ...]: ...


def in_view(percepts: TickLike) -> list[tuple[float, int]]:
    """(dist, id) of the trackers perceived this tick, nearest first."""
    seen = []
    for tracker in percepts.trackers:
        tid = int(tracker.id)  # type: ignore[attr-defined]
        values = percepts.of(tid)
        if "dist" in values:
            seen.append((float(values["dist"]), tid))  # type: ignore[arg-type]
    return sorted(seen)


@dataclass(frozen=True)
class NearestInView:
    """The stand-in binder: a tracker id binds to itself; a label or concept to the nearest tracker
    in view, since no shape of a live tracker can be matched with a concept yet.

    Args:
        min_dist: trackers nearer than this (m) are ignored (parts of the robot's own shadow).
    """

    min_dist: float = 0.0
    how: str = "the nearest tracker in view (a stand-in: shape membership of the concept is not yet checked online)"

    def candidates(self, goal: PerceptGoal, percepts: TickLike) -> tuple[int, ...]:
        seen = [(d, t) for d, t in in_view(percepts) if d >= self.min_dist]
        if goal.subject_kind == "tracker":
            return tuple(t for _, t in seen if t == int(goal.subject))
        return tuple(t for _, t in seen)


def centred(shape: ShapeModel) -> ShapeModel:
    """The shape in the frame whose origin is its readings' smallest enclosing circle's centre
    (axes unchanged): the object's middle however densely each side was seen, so that Eq 14's
    loc(tau) is the object's centre, not its readings' mean."""
    from grounding.objects.snapshots import min_enclosing_circle

    cx, cy, _ = min_enclosing_circle(shape.world_points())
    poses = shape.poses.copy()
    poses[:, 0] -= cx
    poses[:, 1] -= cy
    moved = shape.with_poses(poses)
    return replace(moved, origin=shape.origin.compose(Pose(float(cx), float(cy), 0.0)), _thin={})


@dataclass
class ConceptBinder:
    """Binds a goal's label to a live tracker whose current view matches the labelled concept's shape.

    A label names a concept (``kb.ontology.Label``); the concept's prototype is a shape. Each
    tracker seen this tick with a view away from the scan's ends (both bounding rays exist) and
    at least ``min_support`` readings is matched by Eq 14 (``grounding.shapes.object_pose.object_pose``:
    the view, as a one-view shape, moved onto each labelled concept's prototype); it is a
    candidate for the goal's concept when (1) its match cost (``match_cost``) to that concept is
    at most ``bound`` and (2) that concept is its best match among the labelled concepts (a crate
    with a concept of its own is the crate's). Candidates come best match first. Once bound
    (``bound``), the tracker's Eq 14 pose is followed by ``grounding.shapes.object_pose.ObjectPoses``
    set on the loop's perception, so loc(tau) and head(tau) are Eq 14's.

    It reads only percepts and the robot's pose estimate, never the simulator's truth.

    Args:
        shapes: each labelled concept's prototype shape (object frame), by concept id.
        labels: concept id by label name.
        bound: see ``MATCH_BOUND``.
        min_support: fewer readings in a view match nothing.
    """

    shapes: Mapping[int, ShapeModel]
    labels: Mapping[str, int]
    bound: float = MATCH_BOUND
    min_support: int = 5
    last: dict[int, dict[int, tuple[float, Pose]]] = field(default_factory=dict)
    """The last call's (match cost, object frame in the map) per tracker seen, per concept."""
    why: str = ""
    """Why the last call found no candidate (for the trace's unbound reason)."""
    margin: float = MARGIN
    views: int = VIEWS
    history: dict[int, dict[int, list[float]]] = field(default_factory=dict)
    """Match costs of the views seen of each tracker, per concept (the latest ``KEEP``)."""
    pending: tuple[int, ...] = ()
    """Trackers in view the last call left in doubt (more views may decide them)."""
    seen_at: dict[int, Point] = field(default_factory=dict)
    """Where each tracker's readings were last seen (their snapshot's centre, m)."""
    hidden: dict[int, Point] = field(default_factory=dict)
    """Trackers whose last view was partly hidden behind a nearer object (``occluded``), and where."""
    lines: dict[int, list[float]] = field(default_factory=dict)
    """The lines of sight (rad, from the object to the robot) along which each tracker was bound
    with the margin (its verdict ``yes``), ``LINE_STEP`` or more apart (``saw_along``)."""
    tied: tuple[int, ...] = ()
    """Trackers the last call found matching the goal's concept together, none yet from two
    lines of sight (the tie rule, ``candidates``)."""
    rivals: dict[int, set[int]] = field(default_factory=dict)
    """Per concept, the trackers found matching it together, not yet refuted (the tie rule)."""
    two_views: bool = True
    """Whether a tie among trackers matching one name waits for a second line of sight."""

    @classmethod
    def from_knowledge_base(cls, kb: object, bound: float = MATCH_BOUND) -> ConceptBinder:
        """The binder of a KB's labelled shape concepts (their prototypes packed from the stored views).

        Raises:
            UnknownNameError: the KB has no labelled shape concept.
        """
        from kb.errors import UnknownNameError

        concepts = {c.id: c for c in kb.concepts() if c.percept == "shape"}  # type: ignore[attr-defined]
        labels = {lab.name: int(ref_id(lab.concept)) for lab in kb.labels()}  # type: ignore[attr-defined]
        labels = {name: cid for name, cid in labels.items() if cid in concepts}
        if not labels:
            raise UnknownNameError(
                "the knowledge base has no labelled shape concept to bind a goal's object to: "
                "label one with `ontogeny label CONCEPT NAME`"
            )
        wanted = {concepts[cid].prototype_id for cid in set(labels.values())}
        stored = {s.id: s for s in kb.shapes() if s.id in wanted}  # type: ignore[attr-defined]
        shapes = {}
        for cid in sorted(set(labels.values())):
            prototype = stored[concepts[cid].prototype_id]
            try:
                shapes[cid] = centred(pack(prototype.views).in_object_frame())
            except ShapeError as failure:
                names = ", ".join(sorted(n for n, c in labels.items() if c == cid))
                raise ShapeError(
                    f"concept {cid} ({names}) cannot bind a goal's object: its prototype shape "
                    f"{prototype.id} has {len(prototype.views)} views ({failure})"
                ) from None
        return cls(shapes, labels, bound)

    @property
    def how(self) -> str:
        """How it bound, for the trace: each tracker's match cost per labelled concept."""
        seen = "; ".join(
            f"tau{t}: " + ", ".join(f"c{c} {v[0]:.2g}" for c, v in sorted(per.items()))
            for t, per in sorted(self.last.items())
        )
        return (
            f"its view matches the labelled concept's shape (Eq 14; match cost <= {self.bound:g} m^2 "
            f"and the best of the labelled concepts): {seen or 'no tracker seen'}"
        )

    def matches(
        self, percepts: object, only: int | None = None
    ) -> dict[int, dict[int, tuple[float, Pose]]]:
        """(match cost, object frame in the map) of each tracker seen this tick (or of tracker
        ``only``), per labelled concept; the costs are added to ``history``."""
        robot = Pose(*map(float, percepts.pose))  # type: ignore[attr-defined]
        ranges = np.asarray(percepts.ranges, dtype=np.float64)  # type: ignore[attr-defined]
        n = len(ranges)
        out: dict[int, dict[int, tuple[float, Pose]]] = {}
        for snapshot in percepts.snapshots:  # type: ignore[attr-defined]
            support = tuple(int(i) for i in snapshot.support)
            if snapshot.tracker is None or len(support) < self.min_support:
                continue
            if only is not None and int(snapshot.tracker) != only:
                continue
            if support[0] < 1 or support[-1] > n - 2:
                continue
            if not off("hidden") and occluded(support, ranges):
                # Part of the object is hidden behind a nearer one: its shape cannot be told
                # from this view (a round can half behind a bucket matches a long box).
                self.hidden[int(snapshot.tracker)] = (
                    float(snapshot.center[0]),
                    float(snapshot.center[1]),
                )
                continue
            self.hidden.pop(int(snapshot.tracker), None)
            view = view_shape(support, ranges)
            per: dict[int, tuple[float, Pose]] = {}
            for cid, shape in self.shapes.items():
                where, in_object, _ = object_pose(shape, robot, support, ranges)
                per[cid] = (match_cost(shape, view, in_object), where)
            out[int(snapshot.tracker)] = per
            self.seen_at[int(snapshot.tracker)] = (
                float(snapshot.center[0]),
                float(snapshot.center[1]),
            )
            seen = self.history.setdefault(int(snapshot.tracker), {})
            for cid, (cost, _) in per.items():
                kept = seen.setdefault(cid, [])
                kept.append(cost)
                del kept[:-KEEP]
        return out

    def accumulated(self, tracker: int) -> tuple[dict[int, float], int]:
        """The median match cost of ``tracker``'s views per concept, and how many views."""
        seen = self.history.get(tracker, {})
        if not seen:
            return {}, 0
        return {c: float(np.median(v)) for c, v in seen.items()}, min(len(v) for v in seen.values())

    def verdict(self, tracker: int, wanted: int) -> tuple[str, str]:
        """Whether ``tracker`` is concept ``wanted`` by its accumulated views: ``yes`` (within
        the bound, the best concept, the next-best ``margin`` times worse, ``views`` views),
        ``doubt`` (the best, but within the margin or too few views) or ``no``; and why."""
        cost, n = self.accumulated(tracker)
        if wanted not in cost:
            return "doubt", f"tau{tracker} not yet seen"
        best = min(cost, key=cost.__getitem__)
        others = [v for c, v in cost.items() if c != wanted]
        second = min(others) if others else math.inf
        said = (
            f"tau{tracker}: c{wanted} {cost[wanted]:.2g}"
            + (f" against c{best} {cost[best]:.2g}" if best != wanted else f", next {second:.2g}")
            + f" over {n} views"
        )
        if cost[wanted] > self.bound or best != wanted:
            return "no", said
        margin = 1.0 if off("binding-margin") else self.margin
        if second < margin * cost[wanted]:
            return "doubt", f"{said} (the next concept within the margin x{margin:g})"
        if n < self.views:
            return "doubt", f"{said} ({self.views} needed)"
        return "yes", said

    def unsure(self, goal: PerceptGoal) -> list[tuple[int, Point]]:
        """Trackers seen that may yet be ``goal``'s concept from another viewpoint (its cost
        within the bound, not bound with the margin), and where they were seen, the most like
        the concept (least accumulated cost) first."""
        wanted = self._wanted(goal)
        out = []
        for tracker, at in self.seen_at.items():
            cost, _ = self.accumulated(tracker)
            if (
                wanted in cost
                and cost[wanted] <= self.bound
                and self.verdict(tracker, wanted)[0] != "yes"
            ):
                out.append((cost[wanted], tracker, at))
        # Tied trackers first (the most like the concept first), then the rest.
        tied = [(t, self.seen_at[t]) for t in self.tied if t in self.seen_at]
        out = [o for o in out if o[1] not in self.tied]
        # A tracker seen only partly hidden may be it, whatever its partial views matched.
        hidden = [
            (t, at)
            for t, at in self.hidden.items()
            if t not in {t for _, t, _ in out} and self.verdict(t, wanted)[0] != "yes"
        ]
        hidden = [h for h in hidden if h[0] not in self.tied]
        return tied + [(t, at) for _, t, at in sorted(out)] + hidden

    def inherit(self, old: int, new: int) -> None:
        """``new`` is ``old``'s object under a new tracker: it takes over ``old``'s views, the
        lines of sight it was bound along and its rivals' places (``old``'s are dropped)."""
        for record in (self.history, self.lines, self.seen_at):
            if old in record:
                record[new] = record.pop(old)  # type: ignore[attr-defined]
        for rivals in self.rivals.values():
            if old in rivals:
                rivals.discard(old)
                rivals.add(new)

    def forget(self, tracker: int) -> None:
        """Drop ``tracker``'s views (before it is looked at from elsewhere)."""
        self.history.pop(tracker, None)

    def check(self, goal: PerceptGoal, tracker: int, percepts: object) -> tuple[str, str]:
        """``verdict`` of ``tracker`` for ``goal``'s concept with this tick's view added (a goal
        on a tracker id, or without a labelled concept, is always ``yes``)."""
        wanted = self._wanted(goal)
        if wanted is None or wanted not in self.shapes:
            return "yes", ""
        self.matches(percepts, only=tracker)
        return self.verdict(tracker, wanted)

    def _wanted(self, goal: PerceptGoal) -> int | None:
        if goal.subject_kind == "label":
            return self.labels.get(str(goal.subject))
        if goal.subject_kind == "concept":
            return int(goal.subject)
        return None

    def unknown(self, goal: PerceptGoal) -> str:
        """Why no tracker can ever be ``goal``'s subject ('' when one may): its label names no
        labelled concept (looking around would not help)."""
        if goal.subject_kind == "tracker":
            return ""
        wanted = (
            self.labels.get(str(goal.subject))
            if goal.subject_kind == "label"
            else int(goal.subject)
        )
        if wanted is None or wanted not in self.shapes:
            known = ", ".join(sorted(self.labels)) or "none"
            return f"no concept is labelled {goal.subject!r} (the labels: {known})"
        return ""

    def candidates(self, goal: PerceptGoal, percepts: TickLike) -> tuple[int, ...]:
        """The trackers that may be ``goal``'s subject, best match first (``why`` says why none)."""
        if goal.subject_kind == "tracker":
            self.last = {}
            return tuple(t for _, t in in_view(percepts) if t == int(goal.subject))
        wanted = (
            self.labels.get(str(goal.subject))
            if goal.subject_kind == "label"
            else int(goal.subject)
        )
        if wanted is None or wanted not in self.shapes:
            self.last = {}
            self.why = self.unknown(goal)
            return ()
        self.last = self.matches(percepts)
        chosen, doubt = [], []
        for tracker in self.last:
            verdict, said = self.verdict(tracker, wanted)
            if verdict == "yes":
                chosen.append((self.accumulated(tracker)[0][wanted], tracker))
            elif verdict == "doubt":
                doubt.append((tracker, said))
        self.pending = tuple(t for t, _ in doubt if self.accumulated(t)[1] < KEEP)
        robot = Pose(*map(float, percepts.pose))  # type: ignore[attr-defined]
        for _, tracker in chosen:
            at = self.seen_at[tracker]
            self.saw_along(tracker, math.atan2(robot.y - at[1], robot.x - at[0]))
        chosen.sort()
        if self.two_views and not off("tie-rule"):
            chosen = self._tie_rule(wanted, chosen)
            if self.tied:
                return ()
        if not chosen:
            self.why = (
                f"no tracker in view matches concept {wanted}'s shape"
                + (f" ({self.how.split(': ', 1)[1]})" if self.last else " (none in view)")
                + "".join(f"; in doubt: {said}" for _, said in doubt)
            )
        return tuple(t for _, t in chosen)

    def _tie_rule(self, wanted: int, chosen: list[tuple[float, int]]) -> list[tuple[float, int]]:
        """The tie rule: several trackers match one name (a look-alike seen on one face matches
        as well as the object). They stay rivals until each is refuted (``no``) from elsewhere;
        while two or more are left, the best that matched is chosen only once it matched along
        a second line of sight (``seen_twice``); until then ``tied`` holds them, to be looked at
        from elsewhere (``unsure``), and nothing is chosen."""
        rivals = self.rivals.setdefault(wanted, set())
        if len(chosen) > 1:
            rivals.update(t for _, t in chosen)
        rivals.difference_update(
            [t for t in rivals if self.verdict(t, wanted)[0] == "no" or t not in self.seen_at]
        )
        self.tied = ()
        left = rivals | {t for _, t in chosen} if rivals else set()
        if len(left) < 2 or not chosen or self.seen_twice(chosen[0][1]):
            return chosen
        by_cost = sorted(left, key=lambda t: self.accumulated(t)[0].get(wanted, math.inf))
        self.tied = tuple(by_cost)
        costs = ", ".join(
            f"tau{t} {self.accumulated(t)[0].get(wanted, math.nan):.2g}" for t in by_cost
        )
        self.why = (
            f"{len(by_cost)} trackers match concept {wanted}'s shape ({costs}): the best is "
            f"chosen once it matches from a second line of sight, {math.degrees(TWO_VIEWS):g} "
            "degrees or more from the first"
        )
        return []

    def saw_along(self, tracker: int, line: float) -> None:
        """Record that ``tracker`` was bound with the margin along ``line`` (rad, object to
        robot). Only a line ``LINE_STEP`` or more from every one kept is added, so the first
        line of sight is never pushed out by the many ticks seen on the drive to a second."""
        seen = self.lines.setdefault(tracker, [])
        if all(abs(math.remainder(line - b, 2 * math.pi)) >= LINE_STEP for b in seen):
            seen.append(line)

    def seen_twice(self, tracker: int) -> bool:
        """Whether ``tracker`` was bound with the margin along two lines of sight ``TWO_VIEWS``
        or more apart."""
        seen = self.lines.get(tracker, [])
        return any(abs(math.remainder(a - b, 2 * math.pi)) >= TWO_VIEWS for a in seen for b in seen)

    def chose(self, goal: PerceptGoal, found: Sequence[int]) -> str:
        """The trace's words for a choice among several trackers that match one name."""
        wanted = self._wanted(goal)
        if len(found) < 2 or wanted is None:
            return ""
        costs = ", ".join(
            f"tau{t} {self.accumulated(t)[0].get(wanted, math.nan):.2g}" for t in found
        )
        return (
            f"{len(found)} trackers match {goal.subject!r} ({costs}): chose tau{found[0]}, "
            "the lowest accumulated match cost"
        )

    def faces(self, goal: PerceptGoal) -> tuple[float, ...]:
        """The outward face normals (rad, object frame) of ``goal``'s concept's shape; ()
        when the goal names no labelled concept (``planner.faces.face_normals``)."""
        from planner.faces import face_normals

        wanted = self.labels.get(str(goal.subject)) if goal.subject_kind == "label" else None
        if wanted is None and goal.subject_kind == "concept":
            wanted = int(goal.subject)
        if wanted is None or wanted not in self.shapes:
            return ()
        return face_normals(self.shapes[wanted].world_points())

    def bound_to(self, goal: PerceptGoal, tracker: int, perception: object) -> None:
        """Follow the bound tracker by Eq 14: ``ObjectPoses`` on the loop's perception, matched to
        the goal's concept, seeded with this tick's match (a tracker already followed for that
        concept hands its estimate on)."""
        from grounding.shapes.object_pose import ObjectPoses

        wanted = self.labels.get(str(goal.subject)) if goal.subject_kind == "label" else None
        if wanted is None and goal.subject_kind == "concept":
            wanted = int(goal.subject)
        if wanted is None or wanted not in self.shapes:
            return
        objects = getattr(perception, "objects", None)
        if objects is None:
            objects = ObjectPoses(trim=0.0 if off("trim") else TRIM)
            perception.objects = objects  # type: ignore[attr-defined]
        if tracker in objects.matched:
            return
        where = self.last.get(tracker, {}).get(wanted, (0.0, None))[1]
        for old in [t for t, f in objects.matched.items() if f.concept == wanted]:
            previous = objects.matched.pop(old)
            where = where or previous.seed
        objects.match(tracker, wanted, self.shapes[wanted], where)


TRIM = 0.08
"""m: the bound object's readings farther than this off its concept's outline, at the ends of its
snapshot, are left out of Eq 14 (``grounding.shapes.object_pose.trim_support``): a face of
something static beside it. About four times the laser's noise, and less than the object's
move in a tick at the push's 0.2 m/s (2 cm) plus its Eq 14 error."""
TWO_VIEWS = math.radians(30.0)
"""rad: two lines of sight this far apart show another face of an object (the tie rule)."""
LINE_STEP = math.radians(5.0)
"""rad: lines of sight nearer than this to one kept are not kept again (at most 72 a tracker)."""
OCCLUDED = 0.1
"""m: a beam beside a view's support that reads this much nearer than the support's end hides
part of the object (a nearer object stands in front of it)."""


def occluded(support: Sequence[int], ranges: np.ndarray, gap: float = OCCLUDED) -> bool:
    """Whether a view's object is partly hidden: the beam just outside either end of its support
    reads nearer than that end by more than ``gap`` (a nearer object in front of that edge).

    >>> occluded((3, 4, 5), np.array([5.0, 5.0, 1.0, 2.0, 2.0, 2.0, 5.0]))
    True
    >>> occluded((3, 4, 5), np.array([5.0, 5.0, 5.0, 2.0, 2.0, 2.0, 5.0]))
    False
    """
    lo, hi = support[0], support[-1]
    valid = np.isfinite(ranges)
    left = lo - 1 >= 0 and valid[lo - 1] and ranges[lo - 1] < ranges[lo] - gap
    right = hi + 1 < len(ranges) and valid[hi + 1] and ranges[hi + 1] < ranges[hi] - gap
    return bool(left or right)


def gather(actor: Any, goal: PerceptGoal, ticks: int = KEEP) -> tuple[int, ...]:
    """The binder's candidates, standing still up to ``ticks`` ticks while a tracker in view is
    in doubt (too few views, or a look-alike within the margin) and none is certain."""
    find: Callable[..., tuple[int, ...]] = actor.binder.candidates  # type: ignore[attr-defined]
    found = tuple(find(goal, actor.tick.percepts))  # type: ignore[attr-defined]
    for _ in range(ticks):
        if found or not getattr(actor.binder, "pending", ()):
            break
        actor.step()
        found = tuple(find(goal, actor.tick.percepts))  # type: ignore[attr-defined]
    return found
