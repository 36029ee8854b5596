"""Preconditions a learned context leaves out: the window of angle in which driving carries dist to its goal.

A learned context says where an action's effect shows at all, not how far it goes: the learned
``dist down`` (drive forward) holds its effect wherever the object lies ahead of the robot's
side (``angle >= 36`` in a typical run), but driving straight brings an object at bearing
``off`` from the heading (``angle - 90`` deg: the laser's beam of straight ahead) no nearer than
``dist * |sin(off)|``: it passes it. So for a goal ``dist <= g`` the drive reaches the goal only
inside a window about straight ahead, ``|angle - 90| <= asin(REACH_SHARE * g / dist)``, and
this window, intersected with the learned one, is the action's precondition for this goal.
Backchaining makes it a subgoal (face first, with the learned turn actions); the law's loop
checks it every tick (``planner.skills._law.broken_context``), so an object that drifts off the
heading ends the drive and the planner turns again. Near the object the window widens (the
same lateral miss is a larger angle), so a straight drive that starts inside it stays inside.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from kb.ontology import Action, Behaviour, Constraint, PerceptGoal

AHEAD = 90.0
"""deg: the angle percept of straight ahead (the bearing of the laser's middle beam)."""
REACH_SHARE = 0.5
"""Of the goal's distance: how far the straight drive may pass the object's readings (the
object's own size and the robot's drift over the drive take the rest)."""
NARROWEST = 3.0
"""deg: the window is never narrower than this (the turn law's noise at a bearing)."""


def reach_window(action: Action, goal: PerceptGoal, aim_target: float, dist: float) -> float | None:
    """deg: the half-width about straight ahead in which ``action`` carries dist to ``aim_target``
    from ``dist``; None when the action is not a straight drive towards a ``dist`` goal below."""
    law = action.control_law
    if (
        goal.percept != "dist"
        or action.description.percept != "dist"
        or action.description.behaviour is not Behaviour.DOWN
        or law.drive <= 0.0
        or law.turn != 0.0
        or dist <= 0.0
    ):
        return None
    ratio = REACH_SHARE * max(aim_target, 0.0) / dist
    if ratio >= 1.0:
        return None
    return max(NARROWEST, math.degrees(math.asin(ratio)))


def derived(
    action: Action,
    goal: PerceptGoal | None,
    aim_target: float | None,
    percepts: Mapping[str, float],
) -> tuple[Constraint, ...]:
    """The context of ``action`` for ``goal``: its learned constraints, with the learned bounds on
    angle tightened to the reach window (module doc) where that is narrower. Constraints on
    other percepts come first and unchanged; the learned context when nothing is derived."""
    learned = action.context.constraints
    dist = percepts.get("dist")
    if goal is None or aim_target is None or dist is None:
        return learned
    half = reach_window(action, goal, aim_target, float(dist))
    if half is None:
        return learned
    lows = [c.value for c in learned if c.percept == "angle" and c.op == ">="]
    highs = [c.value for c in learned if c.percept == "angle" and c.op == "<="]
    lo = max([*lows, round(AHEAD - half, 1)])
    hi = min([*highs, round(AHEAD + half, 1)])
    if lo >= hi:  # the learned window holds no straight-ahead: keep what was learned
        return learned
    others = tuple(c for c in learned if c.percept != "angle")
    return (*others, Constraint("angle", ">=", lo), Constraint("angle", "<=", hi))
