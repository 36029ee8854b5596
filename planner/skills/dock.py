"""Dock: drive forward from the standoff, the object straight ahead (or, for a push, back onto its line), until the context's bounds on dist hold."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from kb.ontology import Action
from planner.navigate import _s
from planner.situation import Situation, centring_error
from planner.skills.base import Actor, Segment, begin
from planner.skills.standoff import STANDOFF
from planner.trace import percepts_record
from sim.sensors import MotorCommand

DOCK_LOOKAHEAD = 0.2
"""m: docking for a push steers back onto the goal's line over about this distance."""
DOCK_STEER = math.radians(30.0)
"""rad: the most docking turns off the line's direction to regain it."""
DOCK_BOUND = 10.0
"""s: the longest docking drives."""
OVERSHOOT = 0.25
"""m beyond the standoff docking may drive before it gives up (``too far``)."""


@dataclass(frozen=True)
class Dock:
    """Drives until ``action``'s context bounds on dist hold; the planner then checks the whole
    context again.

    Args:
        action: the action whose context docking completes.
        standoff: m: how far behind the pose docking starts.
        way: rad: a push's heading (docking follows its line through loc(tau)); None: face
            the object.
    """

    action: Action
    standoff: float = STANDOFF
    way: float | None = None
    name: ClassVar[str] = "dock"

    def run(self, actor: Actor, parent: int) -> Segment:
        """Ends ``holds``, ``too far`` (past the standoff by ``OVERSHOOT``) or ``timeout``."""
        laws = actor.laws
        assert laws is not None
        s = actor.now()
        start, origin = s.t, (s.pose.x, s.pose.y)
        before = percepts_record(s)
        step = begin(actor, self.name, "dock: drive until the context's dist holds", parent, s.t)
        dist_bounds = [c for c in self.action.context.constraints if c.percept == "dist"]
        end = "timeout"
        while s.t - start < DOCK_BOUND:
            dist = s.percepts.get("dist")
            if dist is not None and all(c.holds(dist) for c in dist_bounds):
                end = "holds"
                break
            if math.dist(origin, (s.pose.x, s.pose.y)) > self.standoff + OVERSHOOT:
                end = "too far"
                break
            error = dock_error(s, self.way)
            turn = (
                math.copysign(laws.turn * _s(error, laws.turn_epsilon), error)
                if abs(error) > 0.02
                else 0.0
            )
            goal_dist = min((c.value for c in dist_bounds if c.op == "<="), default=0.2)
            drive = laws.drive * _s(
                max((dist if dist is not None else STANDOFF) - goal_dist + 0.03, 0.0),
                laws.drive_epsilon,
            )
            s = actor.step(MotorCommand(drive, turn))
        actor.trace.update(
            step,
            summary=f"dock: drive until the context's dist holds: {end}",
            t_end=s.t,
            end=end,
            before=before,
            after=percepts_record(s),
        )
        return Segment(self.name, end, step)


def dock_error(s: Situation, way: float | None) -> float:
    """rad: the heading error docking steers by (positive: turn left).

    For a push (``way``: the push's heading, rad) the robot follows the line along it through
    loc(tau), so that it meets the object on that line, heading along it: a
    Stanley law, the line's direction less atan(lateral offset / ``DOCK_LOOKAHEAD``). Arriving at
    the standoff within the follower's few centimetres would otherwise leave the push a few
    degrees off the line, which misses the goal by far * sin of that. Otherwise (and when loc(tau)
    is not known): the object's centre straight ahead (``centring_error``)."""
    if way is None or s.loc is None or not s.in_view:
        return centring_error(s) or 0.0
    offset = -(s.pose.x - s.loc[0]) * math.sin(way) + (s.pose.y - s.loc[1]) * math.cos(way)
    wanted = way - max(-DOCK_STEER, min(DOCK_STEER, math.atan2(offset, DOCK_LOOKAHEAD)))
    return math.remainder(wanted - s.pose.theta, 2 * math.pi)
