"""What the planner knows at one tick: the bound tracker's percepts, its estimated loc, the robot's pose.

The planner reasons on a ``Situation`` only, so backchaining and pose simulation are testable on
hand-made situations without a simulator. ``Observer`` makes one from each tick's percepts.

loc(tau) is Eq 14's object pose when perception gives it (``grounding.shapes.object_pose``, for a tracker
matched to a concept); otherwise a stand-in: the
readings of a snapshot lie on the near side of the object, so their centroid lies short of the
object's centre along the line of sight, by about 2/pi of the radius for a disc seen from afar and
by half the depth for a box seen face-on. ``centre_behind`` pushes the centroid back along the line
of sight by ``BEHIND`` times the tracker's size (the largest circle seen of it). Measured on the
push scenario's recycle bin (seeds 0 and 1, turning to it and pushing it 2 m): 0.014 m mean error
from afar and 0.018 m in contact, against 0.027 m and 0.12 m for the enclosing circle's centre.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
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
        bias: rad: how far off the robot's heading a push was seen to move the object (the
            description says along head(rho), within its epsilon'); 0 until a push is seen.
            Kept for the trace: the push's line precondition is the object's way instead.
        head: head(tau), the object's heading in the map, rad (Eq 14's; None when unknown).
        faces: the outward normals of the object's faces in its own frame, rad (its concept's,
            ``planner.faces.face_normals``; () when unknown).
    """

    t: float
    pose: Pose
    tracker: int | None = None
    percepts: Mapping[str, float] = field(default_factory=dict)
    loc: Point | None = None
    size: float = 0.0
    bias: float = 0.0
    head: float | None = None
    faces: tuple[float, ...] = ()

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


BEHIND = 0.55
"""Of the tracker's size: how far behind the readings' centroid the object's centre lies."""


def centre_behind(points: Sequence[Point], size: float, viewpoint: Point) -> Point:
    """The object's centre from a snapshot's readings (module doc): their centroid pushed back
    along the line of sight by ``BEHIND * size``.

    >>> centre_behind([(2.0, -0.1), (2.0, 0.0), (2.0, 0.1)], 0.2, (0.0, 0.0))
    (2.11, 0.0)
    """
    n = len(points)
    cx = sum(p[0] for p in points) / n
    cy = sum(p[1] for p in points) / n
    dx, dy = cx - viewpoint[0], cy - viewpoint[1]
    norm = math.hypot(dx, dy)
    if norm == 0.0:
        return (cx, cy)
    back = BEHIND * size
    return (round(cx + back * dx / norm, 12), round(cy + back * dy / norm, 12))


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
        self.bias = 0.0
        self.head: float | None = None
        self.faces: tuple[float, ...] = ()

    def bind(self, tracker: int) -> None:
        if tracker != self.tracker:
            self.tracker = tracker
            self.size = 0.0
            self.loc = None
            self.seen_at = None
            self.head = None

    def observe(self, percepts: PerceptsLike, snapshots: tuple = ()) -> Situation:
        """The situation at this tick; ``snapshots`` are the tick's (``Percepts.snapshots``)."""
        pose = Pose(*map(float, percepts.pose))
        if self.tracker is None:
            return Situation(percepts.t, pose)
        seen = percepts.of(self.tracker)
        scalars = {k: float(v) for k, v in seen.items() if k in ("angle", "dist")}
        given = seen.get("loc")
        if isinstance(seen.get("head"), float | int):
            self.head = float(seen["head"])  # type: ignore[arg-type]
        for snapshot in snapshots:
            if snapshot.tracker == self.tracker:
                self.size = max(self.size, float(snapshot.radius))
                if isinstance(given, tuple):  # Eq 14's object pose, when perception has it
                    self.loc = (float(given[0]), float(given[1]))
                else:
                    points = snapshot.points or (snapshot.center,)
                    self.loc = centre_behind(points, self.size, (pose.x, pose.y))
                self.seen_at = percepts.t
        return Situation(
            percepts.t, pose, self.tracker, scalars, self.loc, self.size, self.bias, self.head,
            self.faces,
        )  # fmt: skip


def centring_error(s: Situation) -> float | None:
    """rad: how far left of straight ahead the object's centre is (None: not in view).

    The bearing of loc(tau) (Eq 14's centre, or the stand-in's) about the heading when it is
    known, else the angle percept's offset from 90 (the mean bearing of the readings, which for
    a box seen on a slant lies off its centre, by a few degrees: a push aimed by it misses the
    goal by far * sin of that)."""
    if not s.in_view:
        return None
    if s.loc is not None:
        return math.remainder(
            math.atan2(s.loc[1] - s.pose.y, s.loc[0] - s.pose.x) - s.pose.theta, 2 * math.pi
        )
    angle = s.percepts.get("angle")
    return None if angle is None else math.radians(angle - 90.0)
