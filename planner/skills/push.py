"""Push along a line: drive a ``loc dir[head(rho)]`` action's law against the object, steering it on the bumper, the line to the goal monitored.

The loop is the learned law's (``planner.skills._law``); a push adds to it: turning towards the
object keeps it on the bumper (without it a box slides off within a second); the line along the
object's way (from the robot's centre through loc(tau)) must pass near the goal, or the push has
lost it and the planner repositions; near the goal it ends past its closest approach; and a push
that moved the object tells how far off the heading it went (its bias, kept by the observer).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar

from kb.ontology import Behaviour, PerceptGoal, Point
from planner.backchain import Aim, push_line
from planner.situation import Situation, centring_error
from planner.skills._law import DEBOUNCE, LawSkill
from planner.skills.base import Actor
from planner.trace import fmt

BIAS_TRAVEL = 0.08
"""m a push must move the object before its bias off the heading is measured."""
CENTRE_GAIN = 3.0
"""Gain on the object's angle off ahead when pushing (radians of error per radian)."""
BREAK_DEGREES = 24.0
"""deg: a push whose line passes the goal at this angle from the object has lost it..."""
LINE_MISS = 2.0
"""... or, near the goal, whose line passes this many done bands from it."""


class Push(LawSkill):
    """Pushes the object along the line to the goal with the leaf's ``loc dir`` action."""

    name: ClassVar[str] = "push"

    def off_line(
        self, s: Situation, target: Point | None, aim: Aim, failing: dict[str, int]
    ) -> str:
        """The line along the object's way passes too far from the goal ``DEBOUNCE`` ticks running."""
        if target is not None and s.loc is not None:
            miss, _ = push_line((s.pose.x, s.pose.y, way_of(s)), s.loc, target)
            far = math.dist(s.loc, target)
            if (
                miss > max(LINE_MISS * aim.band, far * math.sin(math.radians(BREAK_DEGREES)))
                and far > aim.band
            ):
                failing["line"] = failing.get("line", 0) + 1
                if failing["line"] >= DEBOUNCE:
                    return f"the line along the heading passes {miss:.3f} m from {fmt(target)}, {far:.2f} m ahead"
            else:
                failing.pop("line", None)
        return ""

    def past_closest(
        self, goal: PerceptGoal, value: float | Point | None, aim: Aim, memo: dict[str, float]
    ) -> str:
        """A loc that holds and has gone past its closest approach to the aim."""
        if goal.percept == "loc" and value is not None:
            error = goal.error(value) + (aim.remaining(value) if goal.satisfied(value) else 0.0)
            best = memo.get("best", math.inf)
            if goal.satisfied(value) and error > best + 0.01:
                return f"loc = {fmt(value)}: past its closest approach to {fmt(aim.target)}"
            memo["best"] = min(best, error)
        return ""

    def steer(self, actor: Actor, s: Situation, target: Point | None) -> float:
        """While pushing, the turn law scaled (Eq 21) by the object's angle off straight ahead,
        added to the push law: turning towards the object keeps it on the bumper, pushed stably
        (without it a box slides off within a second). The line to the goal is monitored, not
        steered: a box pushed on a face slides along it, so the robot repositions instead."""
        action = self.leaf.action
        assert action is not None
        if action.description.behaviour is not Behaviour.DIR or target is None:
            return 0.0
        assert actor.laws is not None
        error = centring_error(s)
        if error is None:
            return 0.0
        error *= CENTRE_GAIN
        laws = actor.laws
        return math.copysign(laws.turn * min(1.0, abs(error) / laws.turn_epsilon), error)

    def learn(
        self, actor: Actor, start: Point | None, s: Situation, headings: Sequence[float]
    ) -> dict[str, Any]:
        """After a push that moved the object, how far off the heading it went (rad), averaged
        with what was seen before and kept within the description's cone (epsilon'); traced in
        degrees as ``bias_deg``."""
        action = self.leaf.action
        assert action is not None
        if (
            action.description.behaviour is not Behaviour.DIR
            or start is None
            or s.loc is None
            or not headings
        ):
            return {}
        dx, dy = s.loc[0] - start[0], s.loc[1] - start[1]
        if math.hypot(dx, dy) < BIAS_TRAVEL:
            return {}
        heading = math.atan2(sum(math.sin(h) for h in headings), sum(math.cos(h) for h in headings))
        seen = math.remainder(math.atan2(dy, dx) - heading, 2 * math.pi)
        cone = math.acos(1.0 - (action.description.epsilon_prime or 0.0))
        old = actor.observer.bias
        bias = seen if old == 0.0 else 0.5 * (old + seen)
        actor.observer.bias = max(-cone, min(cone, bias))
        return {"bias_deg": round(math.degrees(actor.observer.bias), 2)}


def way_of(s: Situation) -> float:
    """rad: where a push moves the object now: along the line from the robot's centre through
    loc(tau) (the bumper is a disc, so its contact normal passes through the centre)."""
    assert s.loc is not None
    return math.atan2(s.loc[1] - s.pose.y, s.loc[0] - s.pose.x)
