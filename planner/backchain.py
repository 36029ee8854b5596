"""Means-ends backchaining over learned actions: the action that reduces a goal's difference, and its subgoals.

For each unmet percept goal the planner chooses an action whose description reduces the
difference: ``up`` or ``down`` for a scalar percept below or above its aim, ``dir[head]`` for
loc(tau), whose precondition is that the robot's heading points from the object to the goal. The
action's context constraints that fail become subgoals, each achieved with an action in turn
(bounded depth, no cycles). When more than one precondition fails at once, satisfying them one
after the other can undo each other, so the choice asks for pose simulation instead (the paper's
key step, ``planner.pose_simulation``). The result is a tree of ``Choice``s, plain data: it is
decided afresh from each tick's ``Situation`` (a reactive plan), and its ``leaf`` is what to do now.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

from kb.ontology import Action, Behaviour, Constraint, PerceptGoal, Point
from planner.ablation import off
from planner.preconditions import derived
from planner.situation import Situation

MAX_DEPTH = 4
"""Subgoals below the goal at most; deeper chains fail with that reason."""
PRECISION = 0.25
"""A goal with a tolerance is driven to its centre and done within this share of the tolerance."""
LOC_PRECISION = 0.2
"""The same for a goal on loc(tau): Table 1's push ends about its band from the goal by the
robot's own estimate, and the truth lies about as far again (50 trials, seed 0: at 0.25, error
0.046 m, median 57 s; at 0.2, 0.039 m, median 58 s; the target is 0.045 m)."""
MARGIN = 0.25
"""Of an action's epsilon: how far inside a one-sided bound a constraint's subgoal aims."""
LINE_DEGREES = 12.0
"""deg: how far the heading may be off the direction from the object to the goal to push."""


def _fmt(value: float | Point | None) -> str:
    if value is None:
        return "not perceived"
    if isinstance(value, tuple):
        return f"({value[0]:.3g}, {value[1]:.3g})"
    return f"{value:.3g}"


@dataclass(frozen=True)
class Aim:
    """Where a goal is driven and when it is done.

    Args:
        target: the value to drive the percept towards (beyond a one-sided bound, at the centre of
            a tolerance).
        band: done when the percept is within this of ``target`` (or past it, for a bound).
        bound: for ``<=`` or ``>=`` goals, the operator: done as soon as the goal holds.
    """

    target: float | Point
    band: float
    bound: str | None = None

    def remaining(self, value: float | Point) -> float:
        """Signed distance still to go (a scalar), or the distance to the target (loc)."""
        if isinstance(self.target, tuple):
            return math.dist(value, self.target)  # type: ignore[arg-type]
        return float(self.target) - float(value)  # type: ignore[arg-type]

    def done(self, goal: PerceptGoal, value: float | Point | None) -> bool:
        if value is None:
            return False
        if self.bound is not None:
            # At the aim, a margin past the bound: stopping at the bound itself leaves the
            # truth on either side of it by the percept's noise.
            past = self.remaining(value)
            return goal.satisfied(value) and (past >= 0 if self.bound == "<=" else past <= 0)
        return goal.satisfied(value) and abs(self.remaining(value)) <= self.band


def aim_of(goal: PerceptGoal, epsilon: float = 0.0) -> Aim:
    """The aim of a goal: the centre of a ``within`` goal, a little past a ``<=``/``>=`` bound.

    Args:
        goal: the percept goal.
        epsilon: the chosen action's epsilon; a bound is aimed ``MARGIN * epsilon`` past.

    >>> aim_of(PerceptGoal("x", "label", "angle", "within", 90.0, 10.0))
    Aim(target=90.0, band=2.5, bound=None)
    """
    if goal.relation == "within":
        share = LOC_PRECISION if goal.percept == "loc" else PRECISION
        return Aim(goal.target, goal.tolerance * share)
    margin = (0.0 if off("stop-margin") else MARGIN) * epsilon
    target = float(goal.target)  # type: ignore[arg-type]
    return Aim(target - margin if goal.relation == "<=" else target + margin, margin, goal.relation)


@dataclass(frozen=True)
class Check:
    """A precondition as observed when a choice was made: a context constraint or the push line.

    Args:
        what: the precondition as printed (``dist <= 0.22``).
        value: the value observed then (None: not perceived).
        holds: whether it held.
        constraint: the context constraint, None for the heading precondition of ``dir[head]``.
    """

    what: str
    value: float | None
    holds: bool
    constraint: Constraint | None = None


@dataclass(frozen=True)
class Choice:
    """A node of the backchaining tree: a goal, the action chosen for it and why, its subgoals.

    Args:
        goal: the percept goal of this node.
        value: the goal's percept when the choice was made.
        satisfied: the goal already holds (its aim is reached): nothing to do.
        difference: the difference the action reduces, in words (``angle 135 above 90: down``).
        action: the chosen action, None when none applies (see ``failure``) or none is needed.
        checks: the action's preconditions with the values observed.
        subgoals: one per failed precondition when exactly one failed.
        simulate: several preconditions failed at once (or the one subgoal cannot be met): find
            a pose where all hold by pose simulation, go there, then act.
        failure: why no action can reduce the difference (no such action, a cycle, the depth).
        depth: 0 for the goal, 1 for its subgoals, ...
    """

    goal: PerceptGoal
    value: float | Point | None
    satisfied: bool
    difference: str = ""
    action: Action | None = None
    checks: tuple[Check, ...] = ()
    subgoals: tuple[Choice, ...] = ()
    simulate: bool = False
    failure: str | None = None
    depth: int = 0
    aim: Aim | None = None
    alternatives: int = field(default=0)

    def leaf(self) -> Choice:
        """What to do now: the first unmet subgoal's leaf, or this node (act, simulate or fail)."""
        if self.satisfied or self.failure or self.simulate:
            return self
        for sub in self.subgoals:
            if not sub.satisfied:
                return sub.leaf()
        return self

    @property
    def unmet(self) -> tuple[Check, ...]:
        return tuple(c for c in self.checks if not c.holds)


def wanted(goal: PerceptGoal, value: float | Point, aim: Aim) -> Behaviour:
    """The behaviour that reduces the difference: up or down for a scalar, dir for loc."""
    if goal.percept == "loc":
        return Behaviour.DIR
    return Behaviour.UP if aim.remaining(value) > 0 else Behaviour.DOWN  # type: ignore[arg-type]


def heading_check(situation: Situation, target: Point, band: float, action: Action) -> Check:
    """The precondition of ``loc dir[head(rho)]``: the heading points from the object to the goal.

    The description's cosine bound (> 1 - epsilon') says where the object goes; to arrive within
    the goal's done band the heading must also be within ``LINE_DEGREES`` of the direction from the
    object to the goal (or the line along it pass within the band). ``value`` is that angle, deg.
    """
    loc = situation.loc
    cosine_floor = 1.0 - (action.description.epsilon_prime or 0.0)
    what = (
        f"head(rho) points from loc(tau) to {_fmt(target)}: cos > {cosine_floor:.3g}, "
        f"within {LINE_DEGREES:g} deg"
    )
    if loc is None:
        return Check(what, None, False)
    pose = situation.pose
    # Where a push moves the object: along the line from the robot's centre through it (the
    # bumper is a disc; the push law holds the object straight ahead, so this is head(rho)).
    moves = (pose.x, pose.y, math.atan2(loc[1] - pose.y, loc[0] - pose.x))
    return Check(what, *line_holds(moves, loc, target, band, cosine_floor))


def line_holds(
    pose: tuple[float, float, float],
    loc: Point,
    target: Point,
    band: float,
    cosine_floor: float,
    degrees: float | None = None,
) -> tuple[float, bool]:
    """(the heading's angle off the direction from ``loc`` to ``target`` in degrees, whether the
    heading precondition holds: cosine above the floor and within ``degrees`` or the line within
    ``band``)."""
    miss, cosine = push_line(pose, loc, target)
    off = math.degrees(math.acos(max(-1.0, min(1.0, cosine))))
    limit = LINE_DEGREES if degrees is None else degrees
    return round(off, 2), cosine > cosine_floor and (off <= limit or miss <= band)


def push_line(pose: tuple[float, float, float], loc: Point, target: Point) -> tuple[float, float]:
    """(miss, cosine): how far the line from ``loc`` along the heading passes from ``target``, and
    the cosine between the heading and the direction from ``loc`` to ``target``."""
    hx, hy = math.cos(pose[2]), math.sin(pose[2])
    dx, dy = target[0] - loc[0], target[1] - loc[1]
    norm = math.hypot(dx, dy)
    if norm == 0.0:
        return 0.0, 1.0
    along = hx * dx + hy * dy
    miss = abs(hx * dy - hy * dx) if along > 0 else norm
    return miss, along / norm


def constraint_goal(
    constraint: Constraint, context: Sequence[Constraint], subject: str | int, kind: str
) -> PerceptGoal:
    """A failed constraint as a subgoal: inside both of the context's bounds on its percept when
    it has two (their middle, within half the gap), else just past the bound."""
    same = [c for c in context if c.percept == constraint.percept]
    lows = [c.value for c in same if c.op == ">="]
    highs = [c.value for c in same if c.op == "<="]
    if lows and highs and max(lows) < min(highs):
        lo, hi = max(lows), min(highs)
        return PerceptGoal(
            subject, kind, constraint.percept, "within", (lo + hi) / 2, (hi - lo) / 2
        )  # type: ignore[arg-type]
    return PerceptGoal(subject, kind, constraint.percept, constraint.op, constraint.value)  # type: ignore[arg-type]


def checks_of(
    action: Action,
    situation: Situation,
    target: Point | None,
    band: float,
    goal: PerceptGoal | None = None,
    aim_target: float | None = None,
) -> tuple[Check, ...]:
    """The action's preconditions observed in ``situation``: its context (for ``goal``, its angle
    bounds tightened to where the action reaches ``aim_target``: ``planner.preconditions``), and
    for ``dir[head]`` the heading precondition towards ``target``."""
    out = []
    for c in derived(action, goal, aim_target, situation.percepts):
        value = situation.value(c.percept)
        v = None if value is None or isinstance(value, tuple) else float(value)
        what = (
            str(c) if c in action.context.constraints else f"{c} (where the drive reaches {goal})"
        )
        out.append(Check(what, v, v is not None and c.holds(v), c))
    if action.description.behaviour is Behaviour.DIR and target is not None:
        out.append(heading_check(situation, target, band, action))
    return tuple(out)


def backchain(
    goal: PerceptGoal,
    situation: Situation,
    actions: Sequence[Action],
    *,
    depth: int = 0,
    stack: tuple[tuple[str, str], ...] = (),
    max_depth: int = MAX_DEPTH,
) -> Choice:
    """Choose how to reduce ``goal``'s difference from ``situation``, backchaining on contexts.

    Args:
        goal: the percept goal (its subject already bound: the situation is of that tracker).
        situation: what the planner knows now.
        actions: the learned actions (or the hand-made set).
        depth: this goal's depth below the top goal.
        stack: the (percept, behaviour) pairs pursued above, so no chain cycles.
        max_depth: the depth bound.

    Returns:
        The choice tree; never None: a goal no action can reduce has ``failure`` set.
    """
    value = situation.value(goal.percept)
    aim = aim_of(goal)
    if value is None:
        return Choice(
            goal, None, False, failure=f"{goal.percept}(tau) is not perceived", depth=depth, aim=aim
        )
    if aim.done(goal, value):
        return Choice(goal, value, True, "holds", depth=depth, aim=aim)
    behaviour = wanted(goal, value, aim)
    if depth > max_depth:
        return Choice(
            goal,
            value,
            False,
            failure=f"the depth bound {max_depth} is reached",
            depth=depth,
            aim=aim,
        )
    difference = _difference(goal, value, aim, behaviour)
    if (goal.percept, str(behaviour)) in stack or _undoes(goal.percept, behaviour, stack):
        return Choice(
            goal,
            value,
            False,
            difference,
            failure=f"a cycle: {goal.percept} {behaviour} is already pursued above",
            depth=depth,
            aim=aim,
        )
    candidates = [
        a
        for a in actions
        if a.description.percept == goal.percept
        and a.description.behaviour is behaviour
        and (behaviour is not Behaviour.DIR or a.description.direction == "head")
    ]
    if not candidates:
        return Choice(
            goal, value, False, difference,
            failure=f"no learned action moves {goal.percept}(tau) {behaviour}"
            + ("[head(rho)]" if behaviour is Behaviour.DIR else ""),
            depth=depth, aim=aim,
        )  # fmt: skip
    target = goal.target if isinstance(goal.target, tuple) else None
    scored = []
    scalar_aim = None if isinstance(aim.target, tuple) else float(aim.target)
    for action in candidates:
        checks = checks_of(action, situation, target, aim.band, goal, scalar_aim)
        scored.append(
            (sum(not c.holds for c in checks), -action.utility, len(scored), action, checks)
        )
    scored.sort(key=lambda s: s[:3])
    _, _, _, action, checks = scored[0]
    aim = aim_of(goal, action.description.epsilon)
    unmet = [c for c in checks if not c.holds]
    base = Choice(
        goal,
        value,
        False,
        difference,
        action,
        checks,
        depth=depth,
        aim=aim,
        alternatives=len(candidates) - 1,
    )
    if not unmet:
        return base
    if len(unmet) > 1 or unmet[0].constraint is None:
        return replace(base, simulate=True)
    context = tuple(c.constraint for c in checks if c.constraint is not None)
    sub_goal = constraint_goal(unmet[0].constraint, context, goal.subject, goal.subject_kind)
    sub = backchain(
        sub_goal, situation, actions,
        depth=depth + 1, stack=(*stack, (goal.percept, str(behaviour))), max_depth=max_depth,
    )  # fmt: skip
    leaf = sub.leaf()
    if leaf.failure is not None or leaf.simulate:
        # The chain below cannot meet the precondition by itself: find a pose where this
        # action's whole context holds instead (the subgoal stays in the tree, for the trace).
        return replace(base, subgoals=(sub,), simulate=True)
    return replace(base, subgoals=(sub,))


def _undoes(percept: str, behaviour: Behaviour, stack: tuple[tuple[str, str], ...]) -> bool:
    """Moving a percept against what a goal above moves it would undo that goal."""
    opposite = {Behaviour.UP: "down", Behaviour.DOWN: "up"}.get(behaviour)
    return opposite is not None and (percept, opposite) in stack


def _difference(goal: PerceptGoal, value: float | Point, aim: Aim, behaviour: Behaviour) -> str:
    if goal.percept == "loc":
        return f"loc(tau) {_fmt(value)} is {aim.remaining(value):.3g} m from {_fmt(aim.target)}: move it dir[head(rho)]"
    side = "below" if behaviour is Behaviour.UP else "above"
    return f"{goal.percept}(tau) {_fmt(value)} is {side} {_fmt(aim.target)}: {behaviour}"
