"""Look around: turn in place with the learned turn law, a bounded time and at most a full turn, until a tracker that can be the goal's subject comes into view."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from kb.ontology import PerceptGoal
from planner.skills.base import Actor, Segment, begin
from sim.sensors import TICK, MotorCommand


@dataclass(frozen=True)
class Search:
    """Looks for the goal's subject (the binder's candidates) for at most ``Budget.look`` s.

    Args:
        goal: the goal whose subject is looked for.
    """

    goal: PerceptGoal
    name: ClassVar[str] = "search"

    def run(self, actor: Actor, parent: int) -> Segment:
        """Traced as a ``look`` step; ``found`` is the candidates when it ends ``found``."""
        s = actor.now()
        assert actor.laws is not None
        start = s.t
        step = begin(
            actor, self.name, "turn in place to look for the object", parent, s.t, kind="look"
        )
        turned = 0.0
        while s.t - start < actor.budget.look and turned < 2 * math.pi + 0.5:
            s = actor.step(MotorCommand(0.0, actor.laws.turn))
            turned += actor.laws.turn * TICK
            found = actor.binder.candidates(self.goal, actor.tick.percepts)
            if found:
                actor.trace.update(step, t_end=s.t, found=list(found))
                return Segment(self.name, "found", step, found=tuple(found))
        actor.trace.update(step, t_end=s.t, found=[])
        return Segment(self.name, "not found", step)
