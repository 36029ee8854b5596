"""Inspection: the pre-wired skill that circles a tracked object at about 1 m, gathering views.

The paper's robot "starts with an understanding of space": this skill is that understanding,
given, not learned. It works in the map frame of the robot's own pose estimate and the object's
centre estimated from its snapshots (``grounding.shapes.views.ViewSelector``), never the simulator's
truth. It goes round the object by waypoints ``step`` apart on a circle of radius ``standoff``
plus the object's size; at each waypoint it turns to face the object (the whole object then lies
well inside the laser's 180 degrees, so the tick's view is eligible), then turns to the next
waypoint and drives there. It stops when it has gone once around.

``Inspection`` is a ``grounding.loop.Driver`` (``command(percepts)``); ``observe(percepts)``, called
once per tick whoever drives (the babbler before it), follows the object and offers its views.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from grounding.objects.percepts import Percepts
from grounding.shapes.views import ViewConfig, ViewSelector
from kb.ontology import Snapshot
from sim.sensors import STOP, MotorCommand, wrap_angle


@dataclass(frozen=True)
class InspectionConfig:
    """How the inspection circles.

    Args:
        standoff: m, the distance kept from the object's nearest surface (about).
        step: rad, the angle around the object between two waypoints.
        speed: m/s forward between waypoints.
        turn: rad/s, the fastest turn.
        reach: m, a waypoint is reached within this.
        facing: rad, the object counts as faced within this.
        follow: m, a new tracker within this of the centre estimate is the same object.
    """

    standoff: float = 1.0
    step: float = math.radians(24.0)
    speed: float = 0.3
    turn: float = 0.8
    reach: float = 0.06
    facing: float = math.radians(4.0)
    follow: float = 0.5


@dataclass
class Inspection:
    """Follow one object, collect its situated views, and (as a driver) circle it once."""

    config: InspectionConfig = field(default_factory=InspectionConfig)
    views: ViewSelector = field(default_factory=lambda: ViewSelector(ViewConfig()))
    target: int | None = None
    """The tracker followed now (it changes when a tracker ends and a successor is born)."""
    trackers: list[int] = field(default_factory=list)
    size: float = 0.0
    """The largest snapshot radius seen of the object, m."""
    state: str = "face"
    waypoint: tuple[float, float] | None = None
    progress: float = 0.0
    """rad gone around the object since the inspection started."""
    _last_bearing: float | None = None

    @property
    def done(self) -> bool:
        return self.progress >= 2 * math.pi

    def observe(self, percepts: Percepts) -> Snapshot | None:
        """Follow the object in this tick's percepts and offer its view; return its snapshot."""
        snapshots = [s for s in percepts.snapshots if s.tracker is not None]
        mine = next((s for s in snapshots if s.tracker == self.target), None)
        if mine is None and snapshots:
            centre = self.views.centre
            if centre is None:  # the first object seen: the largest
                mine = max(snapshots, key=lambda s: len(s.support))
            else:
                near = min(snapshots, key=lambda s: math.dist(s.center, centre))
                if math.dist(near.center, centre) <= self.config.follow + self.size:
                    mine = near
            if mine is not None:
                self.target = mine.tracker
                self.trackers.append(mine.tracker)
        if mine is None:
            return None
        self.size = max(self.size, mine.radius)
        self.views.offer(percepts.t, percepts.pose, mine, percepts.ranges)
        return mine

    def command(self, percepts: Percepts) -> MotorCommand:
        """The next command of the circling (STOP once around, or while nothing is followed)."""
        centre = self.views.centre
        if centre is None or self.done:
            return STOP
        cfg = self.config
        pose = percepts.pose
        bearing = math.atan2(pose.y - centre[1], pose.x - centre[0])
        if self._last_bearing is not None:
            self.progress += wrap_angle(bearing - self._last_bearing)
        self._last_bearing = bearing
        radius = cfg.standoff + self.size
        if math.dist((pose.x, pose.y), centre) < self.size + 0.35:  # too close: back off
            return MotorCommand(-0.15, 0.0)
        if self.state == "face":
            error = wrap_angle(math.atan2(centre[1] - pose.y, centre[0] - pose.x) - pose.theta)
            if abs(error) > cfg.facing:
                return MotorCommand(0.0, _clip(1.5 * error, cfg.turn))
            ahead = bearing + cfg.step
            self.waypoint = (
                centre[0] + radius * math.cos(ahead),
                centre[1] + radius * math.sin(ahead),
            )
            self.state = "go"
            return STOP  # this tick's view, facing the object, is the waypoint's view
        wx, wy = self.waypoint  # type: ignore[misc]
        gap = math.hypot(wx - pose.x, wy - pose.y)
        if gap < cfg.reach:
            self.state = "face"
            return STOP
        error = wrap_angle(math.atan2(wy - pose.y, wx - pose.x) - pose.theta)
        if abs(error) > math.radians(20.0):
            return MotorCommand(0.0, _clip(1.5 * error, cfg.turn))
        return MotorCommand(min(cfg.speed, 1.5 * gap + 0.05), _clip(1.5 * error, cfg.turn))


def _clip(value: float, limit: float) -> float:
    return max(-limit, min(limit, value))
