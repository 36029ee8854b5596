"""Binding by concept: a goal's label -> the live tracker whose current view matches the labelled concept's shape.

The planner's own binder (``planner.binding.NearestInView``) binds a label to the nearest tracker
in view. ``ConceptBinder`` checks membership instead: each tracker seen this tick is matched,
by Eq 14 (``grounding.object_pose.object_pose``: the tick's view as a one-view shape, moved onto
the concept's shape), against every labelled concept's shape; a tracker is a candidate for a
label when the labelled concept is its best match (nearest concept) and that match's distance
is within ``max_distance`` (the concepts' eta: membership, Eq 10). It reads only percepts and the robot's pose estimate, never the
simulator's truth.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from grounding.object_pose import object_pose
from grounding.shapes import ShapeModel
from kb.ontology import PerceptGoal
from sim.sensors import Pose

MAX_DISTANCE = 0.02
"""The largest one-view match distance d (Eq 13) a tracker may have to its concept's shape by
default (the paper's eta); the demo passes the eta its concepts were formed with."""


@dataclass
class ConceptBinder:
    """Binds a label to the trackers whose view matches the labelled concept's shape best.

    Args:
        shapes: each labelled concept's shape, by concept id (its prototype's shape model).
        labels: concept id by label name.
        max_distance: see ``MAX_DISTANCE``.
    """

    shapes: Mapping[int, ShapeModel]
    labels: Mapping[str, int]
    max_distance: float = MAX_DISTANCE
    last: dict[int, dict[int, float]] = field(default_factory=dict)
    """The last call's d per tracker seen, per concept (for the trace and the report)."""

    @property
    def how(self) -> str:
        """How it bound, for the trace: the shape match of each tracker seen."""
        seen = "; ".join(
            f"tau{t}: " + ", ".join(f"d(c{c}) = {d:.3g}" for c, d in sorted(ds.items()))
            for t, ds in sorted(self.last.items())
        )
        return f"the tracker whose view matches the labelled concept's shape best (Eq 14; {seen or 'none seen'})"

    def distances(self, percepts: object) -> dict[int, dict[int, float]]:
        """d of each tracker seen this tick (with a view away from the scan's ends) to each concept."""
        robot = Pose(*percepts.pose)  # type: ignore[attr-defined]
        ranges = np.asarray(percepts.ranges)  # type: ignore[attr-defined]
        n = len(ranges)
        out: dict[int, dict[int, float]] = {}
        for snapshot in percepts.snapshots:  # type: ignore[attr-defined]
            support = tuple(snapshot.support)
            if snapshot.tracker is None or len(support) < 3:
                continue
            if support[0] < 1 or support[-1] > n - 2:
                continue
            out[int(snapshot.tracker)] = {
                cid: float(object_pose(shape, robot, support, ranges)[2])
                for cid, shape in self.shapes.items()
            }
        return out

    def candidates(self, goal: PerceptGoal, percepts: object) -> tuple[int, ...]:
        """The trackers that may be ``goal``'s subject, best match first."""
        self.last = self.distances(percepts)
        if goal.subject_kind == "tracker":
            return tuple(t for t in self.last if t == int(goal.subject))
        if goal.subject_kind == "label":
            wanted = self.labels.get(str(goal.subject))
        else:
            wanted = int(goal.subject)
        if wanted is None:
            return ()
        chosen = [
            (ds[wanted], t)
            for t, ds in self.last.items()
            if wanted in ds
            and min(ds, key=ds.__getitem__) == wanted
            and ds[wanted] <= self.max_distance
        ]
        return tuple(t for _, t in sorted(chosen))
