"""Drive to a standoff: follow a path through free space with the learned turn and drive laws (``planner.navigate.PathFollower``) to a staging point behind a simulated pose, at its heading."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

from kb.ontology import Point
from planner.navigate import NAV_STALL, PathFollower, Progress
from planner.skills.base import Actor, Segment, begin
from planner.trace import percepts_record

STANDOFF = 0.3
"""m behind a simulated pose that navigation goes to; the robot docks from there."""
ARRIVE = 0.05
"""m: the standoff is a staging point (the robot docks from it): Eq 21 scales the drive into it
over this, not over the drive action's epsilon (at 0.2 m/s a tick's latency is 0.02 m)."""
STAGING_REACH = 0.02
"""m: a push's staging point is reached this near (the usual 4 cm, across the line, would
leave the push a few degrees off it)."""
TURN_ARRIVE = 0.05
"""rad: Eq 21's epsilon on the final turn at a push's staging point (docking steers onto the
line from there, so the turn need not creep into its band at the turn action's 12 degrees)."""


@dataclass(frozen=True)
class Standoff:
    """Follows ``waypoints`` and turns to ``heading`` (rad) within the segment and goal bounds.

    Args:
        waypoints: the path, the robot's position first, the staging point last (m).
        heading: rad, the heading to end at (the pose's, or a push's line).
        reach: m: the staging point is reached this near (a push's, ``STAGING_REACH``; the
            final turn then scales over ``TURN_ARRIVE``); None: the follower's own.
    """

    waypoints: Sequence[Point]
    heading: float
    reach: float | None = None
    name: ClassVar[str] = "standoff"

    def run(self, actor: Actor, parent: int) -> Segment:
        """Ends ``done`` at the pose, ``stalled`` when it gets no nearer (``planner.navigate.Progress``)
        or ``timeout`` (``why`` says where it did not arrive)."""
        assert actor.laws is not None
        s = actor.now()
        follower = PathFollower(self.waypoints, self.heading, actor.laws, arrive=ARRIVE)
        if self.reach is not None:
            follower.reach = self.reach
            follower.turn_arrive = TURN_ARRIVE
        start = s.t
        before = percepts_record(s)
        step = begin(actor, self.name, "navigate with the turn and drive laws", parent, s.t)
        progress, stuck = Progress(follower), False
        while not follower.done and s.t - start < actor.budget.segment:
            if s.t - actor.t0 > actor.budget.seconds:
                break
            if progress.stuck(s.t, s.pose):
                stuck = True
                break
            s = actor.step(follower.command(s.pose))
        end = "done" if follower.done else "stalled" if stuck else "timeout"
        actor.trace.update(step, t_end=s.t, end=end, before=before, after=percepts_record(s))
        last = self.waypoints[-1]
        why = (
            ""
            if follower.done
            else f"navigation to ({last[0]:.2f}, {last[1]:.2f}) got no nearer in {NAV_STALL:g} s "
            f"({progress.best:.2f} m of path and final turn left, {s.t - start:.0f} s in)"
            if stuck
            else f"navigation to ({last[0]:.2f}, {last[1]:.2f}) did not arrive in {s.t - start:.0f} s"
        )
        return Segment(self.name, end, step, why)
