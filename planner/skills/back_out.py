"""Back out: drive the learned backward law (``dist up``), away from the object until dist reads a bound, or out of a pocket for a time.

Against the object the robot backs away before turning (turning would drag it along): to
``BACK_OFF`` before navigating around it, ``BACK_OFF_SHORT`` before a short, straight
correction. When no simulated pose is reachable (a pocket between the object and the walls) it
backs up for ``BACK_UP`` s and the poses are simulated again from there.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from planner.skills.base import Actor, Segment, begin
from planner.trace import percepts_record
from sim.sensors import MotorCommand

BACK_OFF = 0.35
"""m of dist the robot backs away to before navigating around the object."""
BACK_OFF_SHORT = 0.25
"""m of dist it backs away to before a short, straight correction (turning in place, a disc
sweeps nothing; this only frees the bumper)."""
BACK_OFF_BOUND = 3.0
"""s: the longest the robot backs away from the object."""
BACK_UP = 1.0
"""s of the backward law when no pose is reachable even so; then the poses are simulated again."""


@dataclass(frozen=True)
class BackOut:
    """Drives backwards: until dist reads ``until`` (m; skipped when it already does, or the
    object is not in view), or, with ``until`` None, for ``seconds`` out of a pocket. Skipped
    when no backward law was learned.
    """

    until: float | None = None
    seconds: float = BACK_UP
    name: ClassVar[str] = "back out"

    def run(self, actor: Actor, parent: int) -> Segment:
        s = actor.now()
        laws = actor.laws
        if self.until is None:
            if laws is None or laws.back >= 0.0:
                return Segment(self.name, "skipped", None, "no backward law")
            start = s.t
            step = begin(
                actor, self.name, "back up with 'dist up': no simulated pose is reachable from here",
                parent, s.t, data={"before": percepts_record(s)},
            )  # fmt: skip
            while s.t - start < self.seconds:
                s = actor.step(MotorCommand(laws.back, 0.0))
            actor.trace.update(step, t_end=s.t, after=percepts_record(s))
            return Segment(self.name, "done", step)
        dist = s.percepts.get("dist")
        if dist is None or dist >= self.until - 0.02 or laws is None or laws.back >= 0.0:
            return Segment(self.name, "skipped", None)
        start = s.t
        step = begin(actor, self.name, "back away from the object", parent, s.t)
        while (s.percepts.get("dist", 1.0) < self.until) and s.t - start < BACK_OFF_BOUND:
            s = actor.step(MotorCommand(laws.back, 0.0))
        actor.trace.update(step, t_end=s.t, after=percepts_record(s))
        return Segment(self.name, "done", step)
