"""Driving a learned action's control law on the closed loop (Eq 21-22), its context monitored: the loop face, approach and push share.

Each tick the action's constant output m is scaled by s = min(1, |E[f] - g| / epsilon), where
E[f] predicts the percept one latency ahead from its last change. The segment ends when the aim
is reached (or the percept one latency ahead is in its band), the context breaks (a constraint
failing ``DEBOUNCE`` ticks running), the percept passes its aim, the action shows no effect
(stalled), the object is out of view for ``LOST`` s, or a bound is hit. A skill built on it
(``LawSkill``) may add a rule that breaks the segment, one that ends it past a closest approach,
a steering term, and what it learns from the run; face and approach add none, push all four.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from kb.ontology import Action, Behaviour, PerceptGoal, Point
from planner.backchain import Aim, Choice, aim_of, checks_of
from planner.navigate import _s
from planner.situation import Situation
from planner.skills.base import LOST, Actor, Segment, begin
from planner.trace import fmt, percepts_record
from sim.sensors import TICK, MotorCommand

LATENCY = TICK
"""s: a percept is one tick old when the command it leads to starts."""
DEBOUNCE = 2
"""Ticks a constraint must fail running before its context counts as broken (noise at a bound)."""
STALL_WINDOW = 2.0
"""s over which an action that shows less than a quarter of its effect is stalled."""
BLOCKED = 0.01
"""m/s: driving, the static readings change at least this fast (median), or the robot is blocked."""


@dataclass(frozen=True)
class LawSkill:
    """Runs the leaf's action until its aim, a broken context, no effect, or the segment bound.

    Args:
        leaf: the backchained choice whose action runs (``Choice.leaf()``), with its goal and aim.
    """

    leaf: Choice
    name: ClassVar[str] = "law"

    def run(self, actor: Actor, parent: int) -> Segment:
        leaf = self.leaf
        action, goal = leaf.action, leaf.goal
        assert action is not None
        aim = leaf.aim or aim_of(goal, action.description.epsilon)
        s = actor.now()
        start = s.t
        before = percepts_record(s)
        step = begin(actor, self.name, f"run '{action.description}'", parent, s.t)
        history: deque[tuple[float, float | Point | None, float]] = deque(
            maxlen=int(STALL_WINDOW / TICK) + 1
        )
        failing: dict[str, int] = {}
        memo: dict[str, float] = {}
        start_loc = s.loc
        headings: list[float] = []
        last_seen = s.t
        end, why = "timeout", f"the segment bound {actor.budget.segment:g} s"
        target = goal.target if isinstance(goal.target, tuple) else None
        previous: float | Point | None = None
        scale_sum, ticks = 0.0, 0
        while s.t - start < actor.budget.segment:
            if s.t - actor.t0 > actor.budget.seconds:
                end, why = "timeout", f"the goal's bound {actor.budget.seconds:g} s"
                break
            value = s.value(goal.percept)
            if not s.in_view:
                if s.t - last_seen > LOST:
                    end, why = "lost", f"tau{s.tracker} out of view for {LOST:g} s"
                    break
            else:
                last_seen = s.t
                ahead = predict(value, previous)
                if aim.done(goal, value) or (aim.bound is None and aim.done(goal, ahead)):
                    # A within-goal is done when the percept one latency ahead is in its band:
                    # the command now would only carry it past the centre.
                    end, why = "done", f"{goal.percept} = {fmt(value)}: {goal} holds"
                    break
                broken = broken_context(action, s, aim, failing, goal) or self.off_line(
                    s, target, aim, failing
                )
                if broken:
                    end, why = "broke", broken
                    break
                left = remaining(action, aim, s, value)
                if left <= 0.0:
                    end, why = (
                        "passed",
                        f"{goal.percept} = {fmt(value)} passed the aim {fmt(aim.target)}",
                    )
                    break
                closest = self.past_closest(goal, value, aim, memo)
                if closest:
                    end, why = "closest", closest
                    break
                stalled = stalled_by(actor, action, history, s, value)
                if stalled:
                    end, why = "stalled", stalled
                    break
            predicted = predict(value, previous)
            left = remaining(action, aim, s, predicted) if s.in_view else 0.0
            scale = _s(left, action.description.epsilon) if s.in_view else 0.0
            tick = actor.tick.percepts
            history.append((s.t, value, scale, tick.ranges, tick.dynamic))
            previous = value
            m = action.control_law
            headings.append(s.pose.theta)
            scale_sum += scale
            ticks += 1
            s = actor.step(
                MotorCommand(scale * m.drive, scale * m.turn + self.steer(actor, s, target))
            )
        learned = self.learn(actor, start_loc, s, headings)
        actor.trace.update(
            step, summary=f"run '{action.description}': {end}", t_end=s.t, end=end, why=why,
            **learned, before=before, after=percepts_record(s),
            mean_scale=round(scale_sum / max(ticks, 1), 3),
        )  # fmt: skip
        if end in ("broke", "stalled", "lost"):
            actor.trace.add(end, why, parent=step, t_start=s.t)
        return Segment(self.name, end, step, why)

    # --- what a skill adds to the loop (none here) ---------------------------------------

    def off_line(
        self, s: Situation, target: Point | None, aim: Aim, failing: dict[str, int]
    ) -> str:
        """Why the segment breaks beyond its context ('' when it does not)."""
        return ""

    def past_closest(
        self, goal: PerceptGoal, value: float | Point | None, aim: Aim, memo: dict[str, float]
    ) -> str:
        """Why the segment ends past its closest approach to the aim ('' while it does not)."""
        return ""

    def steer(self, actor: Actor, s: Situation, target: Point | None) -> float:
        """rad/s added to the law's turn."""
        return 0.0

    def learn(
        self, actor: Actor, start: Point | None, s: Situation, headings: Sequence[float]
    ) -> dict[str, Any]:
        """What the run taught, for the trace step's data."""
        return {}


def predict(value: float | Point | None, previous: float | Point | None) -> float | Point | None:
    """E[f]: the percept one latency ahead, from its change over the last tick."""
    if value is None or previous is None:
        return value
    k = LATENCY / TICK
    if isinstance(value, tuple):
        return (
            value[0] + k * (value[0] - previous[0]),
            value[1] + k * (value[1] - previous[1]),
        )  # type: ignore[index]
    return value + k * (value - previous)  # type: ignore[operator]


def remaining(action: Action, aim: Aim, s: Situation, value: float | Point | None) -> float:
    """How much of the action's effect is still wanted (<= 0: past the aim)."""
    if value is None:
        return 0.0
    if isinstance(value, tuple):
        hx, hy = math.cos(s.pose.theta), math.sin(s.pose.theta)
        return (aim.target[0] - value[0]) * hx + (aim.target[1] - value[1]) * hy  # type: ignore[index]
    r = aim.remaining(value)
    return r if action.description.behaviour is Behaviour.UP else -r


def broken_context(
    action: Action, s: Situation, aim: Aim, failing: dict[str, int], goal: PerceptGoal | None = None
) -> str:
    """The first constraint of the context that failed ``DEBOUNCE`` ticks running, or ''; with
    ``goal``, the context as tightened for it (``planner.preconditions``): the effect is checked
    while acting, so a drive whose object drifted off the heading ends before it passes it."""
    scalar = None if isinstance(aim.target, tuple) else float(aim.target)
    for c in checks_of(action, s, None, aim.band, goal, scalar):
        if c.holds:
            failing.pop(c.what, None)
            continue
        failing[c.what] = failing.get(c.what, 0) + 1
        if failing[c.what] >= DEBOUNCE:
            return f"context broke: {c.what} (observed {fmt(c.value)})"
    return ""


def stalled_by(
    actor: Actor, action: Action, history: deque, s: Situation, value: float | Point | None
) -> str:
    """Less than a quarter of the description's effect over ``STALL_WINDOW`` at full output."""
    if len(history) < history.maxlen or value is None:
        return ""
    t0, v0, _, ranges0, dynamic0 = history[0]
    if v0 is None or min(h[2] for h in history) < 0.5:
        return ""
    if action.control_law.drive != 0.0:
        # Driving, the static world must move past the laser; if it does not, the robot is
        # blocked (against an object that does not move), whatever its wheels report.
        now = actor.tick.percepts
        static = ~(np.asarray(dynamic0) | np.asarray(now.dynamic))
        if len(now.ranges) == len(ranges0) and static.sum() > 10:
            moved = float(
                np.median(np.abs(np.asarray(now.ranges)[static] - np.asarray(ranges0)[static]))
            )
            if moved < BLOCKED * (s.t - t0):
                return (
                    f"the laser's static readings moved {moved:.3f} m in {s.t - t0:.1f} s while driving at "
                    f"{action.control_law.drive:g} m/s: the robot is blocked, the object does not move"
                )
    eps = action.description.epsilon
    change = math.dist(v0, value) if isinstance(value, tuple) else abs(float(value) - float(v0))  # type: ignore[arg-type]
    if change < 0.25 * eps * (s.t - t0):
        return (
            f"{action.description.percept}(tau) changed {change:.3g} in {s.t - t0:.1f} s at full output, "
            f"expected > {eps:g} per s"
        )
    return ""
