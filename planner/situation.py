"""What the planner knows at one tick: the bound tracker's percepts, its estimated loc, the robot's pose.

The planner reasons on a ``Situation`` only, so backchaining and pose simulation are testable on
hand-made situations without a simulator. ``Observer`` makes one from each tick's percepts.

loc(tau) stands in for the object pose of issue 9 (shape at loc/head, Eq 14) until that lands:
the snapshot's enclosing circle holds only the part of the object in view, so its centre lies
short of the object's centre along the line of sight. With R the tracker's size (the largest
circle seen of it) and r this circle's radius, the visible part is a chord of the object's
circumscribed circle, whose centre lies ``sqrt(R^2 - r^2)`` further along the line of sight; that
is exact for a disc and for a box seen face-on or across a corner.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Protocol

from kb.ontology import Point
from sim.sensors import Pose


class PerceptsLike(Protocol):
    """The part of ``grounding.pipeline.Percepts`` the planner reads."""

    t: float
    pose: Pose

    def of(self, tracker: int | None) -> dict[str, object]: ...


@dataclass(frozen=True)
class Situation:
    """The planner's view of one tick.

    Args:
        t: time, s.
        pose: the robot's pose estimate (loc(rho), head(rho)), map frame.
        tracker: the bound tracker's id, None before binding.
        percepts: the bound tracker's scalar percepts this tick (``angle`` in beam-index degrees,
            ``dist`` in m); empty when it is not in view.
        loc: loc(tau), the object's estimated centre, m; None when never seen.
        size: the object's estimated radius about loc, m (0 when unknown).
    """

    t: float
    pose: Pose
    tracker: int | None = None
    percepts: Mapping[str, float] = field(default_factory=dict)
    loc: Point | None = None
    size: float = 0.0

    @property
    def in_view(self) -> bool:
        return bool(self.percepts)

    def value(self, percept: str) -> float | Point | None:
        """The current value of a percept of the object (or of the robot for ``head``)."""
        if percept == "loc":
            return self.loc
        if percept == "head":
            return self.pose.theta
        return self.percepts.get(percept)


def centre_behind(center: Point, radius: float, size: float, viewpoint: Point) -> Point:
    """The object's centre from a snapshot circle (module doc): pushed back along the line of sight.

    >>> centre_behind((2.0, 0.0), 0.19, 0.235, (0.0, 0.0))  # a 0.38 x 0.28 box seen face-on
    (2.138..., 0.0)
    """
    dx, dy = center[0] - viewpoint[0], center[1] - viewpoint[1]
    norm = math.hypot(dx, dy)
    if norm == 0.0:
        return center
    back = math.sqrt(max(size * size - radius * radius, 0.0))
    return (center[0] + back * dx / norm, center[1] + back * dy / norm)


class Observer:
    """Turns each tick's percepts into a ``Situation`` of one tracker, keeping its size and loc.

    Args:
        tracker: the bound tracker's id (None: only the robot's pose is observed).
    """

    def __init__(self, tracker: int | None = None) -> None:
        self.tracker = tracker
        self.size = 0.0
        self.loc: Point | None = None
        self.seen_at: float | None = None

    def bind(self, tracker: int) -> None:
        if tracker != self.tracker:
            self.tracker = tracker
            self.size = 0.0
            self.loc = None
            self.seen_at = None

    def observe(self, percepts: PerceptsLike, snapshots: tuple = ()) -> Situation:
        """The situation at this tick; ``snapshots`` are the tick's (``Percepts.snapshots``)."""
        pose = Pose(*map(float, percepts.pose))
        if self.tracker is None:
            return Situation(percepts.t, pose)
        seen = percepts.of(self.tracker)
        scalars = {k: float(v) for k, v in seen.items() if k in ("angle", "dist")}
        for snapshot in snapshots:
            if snapshot.tracker == self.tracker:
                self.size = max(self.size, float(snapshot.radius))
                self.loc = centre_behind(
                    snapshot.center, float(snapshot.radius), self.size, (pose.x, pose.y)
                )
                self.seen_at = percepts.t
        return Situation(percepts.t, pose, self.tracker, scalars, self.loc, self.size)
