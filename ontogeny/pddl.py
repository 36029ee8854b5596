"""The learned actions as a PDDL domain and a goal as a PDDL problem, for standard planners.

The abstraction (said again in the files' comments):

- **Kept.** Each learned action <D, C, H> is one operator. Its context C is its precondition; its
  description D its effect. A scalar percept of an object (``dist``, ``angle``) becomes a set of
  *bands*: the intervals between the thresholds the learned contexts and the goal name (the
  contexts' ``dist >= 0.43``, ``angle <= 112``, ...; the goal's ``angle within 10 of 90``). A
  constraint becomes a named static predicate over bands (``(dist-ge-0p43 ?b)``: every value of
  band ``?b`` satisfies dist >= 0.43). ``up`` / ``down`` moves the percept from its band to any
  band above / below it (the executor holds the control law until the aim is reached); the
  context is checked on the band the action starts from, as the backchainer checks it when it
  chooses. ``loc(tau) dir[head(rho)]`` (the push) moves the object from one place to another.
  The objects are the KB's labels (else the trackers in view), the places its places, ``center``
  and the goal's point; the initial state is what the robot perceives at the start of a scenario.
- **Lost.** Continuous values become intervals on named predicates: how far an action moves a
  percept (its epsilon), the control law's scaling near the goal, and the side effects an action
  has on the other percepts (driving towards an object off-centre changes its angle too) are not
  represented. Pose simulation does not exist in PDDL: the push's heading precondition (the
  robot behind the object on the line to the place) and the robot's own pose are dropped, so a
  push plan says *that* the object is pushed from where the context holds, not how the robot
  gets behind it (the executor's pose simulation and navigation do that). A ``<=`` or ``>=``
  goal becomes the band just inside its bound, a ``within`` goal the band holding its centre:
  where the backchainer aims.
"""

from __future__ import annotations

import bisect
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from kb.errors import OntogenyError
from kb.ontology import Action, Behaviour, Constraint, PerceptGoal, Point
from kb.store import KnowledgeBase

DOMAIN = "ontogeny"
ELSEWHERE = "elsewhere"
"""The place of an object that is at none of the problem's places."""
PLANNER = "pyperplan"
"""The unified-planning engine ``solve`` asks for (the ``up-pyperplan`` package)."""
SEARCH = "bfs"
"""pyperplan's search: breadth first, so the plan is a shortest one."""


class ExportError(OntogenyError, ValueError):
    """Raised when a knowledge base or goal cannot be written as PDDL."""


class NoActionsError(ExportError, LookupError):
    """Raised when the knowledge base holds no learned actions to export."""


class UnsolvedError(ExportError):
    """Raised when the planner finds no plan for the exported problem."""


def number(value: float) -> str:
    """A number as a PDDL name part: ``0.43`` -> ``0p43``, ``-1.5`` -> ``m1p5``."""
    return f"{value:g}".replace("-", "m").replace(".", "p").replace("+", "")


def name_of(text: str) -> str:
    """A PDDL name for a label or tracker: lower case, letters, digits and dashes."""
    cleaned = re.sub(r"[^a-z0-9-]+", "-", str(text).lower()).strip("-") or "x"
    return cleaned if cleaned[0].isalpha() else f"x-{cleaned}"


@dataclass(frozen=True)
class Band:
    """One interval [lo, hi) of a scalar percept between two neighbouring thresholds."""

    percept: str
    lo: float
    hi: float

    @property
    def name(self) -> str:
        lo = "min" if self.lo == -math.inf else number(self.lo)
        hi = "max" if self.hi == math.inf else number(self.hi)
        return f"{self.percept}-{lo}-{hi}"

    def satisfies(self, c: Constraint) -> bool:
        """Every value of the band satisfies ``c``."""
        return self.lo >= c.value if c.op == ">=" else self.hi <= c.value

    def __str__(self) -> str:
        return f"{self.lo:g} <= {self.percept} < {self.hi:g}"


def constraint_predicate(c: Constraint) -> str:
    """The static predicate of a context constraint: ``dist >= 0.43`` -> ``dist-ge-0p43``."""
    return f"{c.percept}-{'ge' if c.op == '>=' else 'le'}-{number(c.value)}"


def operator_name(action: Action, index: int) -> str:
    """An action's operator name, its KB id first so a plan's step maps back to it."""
    d = action.description
    what = (
        f"{d.percept}-dir-{d.direction}"
        if d.behaviour is Behaviour.DIR
        else f"{d.percept}-{d.behaviour}"
    )
    key = action.id if action.id is not None else index + 1
    return f"a{key}-{what}"


def _moves_place(action: Action) -> bool:
    return action.description.behaviour is Behaviour.DIR and action.description.percept == "loc"


@dataclass(frozen=True)
class Abstraction:
    """The bands of each scalar percept, from the actions' and the goals' thresholds."""

    bands: Mapping[str, tuple[Band, ...]]

    @classmethod
    def of(cls, actions: Sequence[Action], goals: Sequence[PerceptGoal] = ()) -> Abstraction:
        thresholds: dict[str, set[float]] = {}
        for action in actions:
            d = action.description
            if not _moves_place(action):
                thresholds.setdefault(d.percept, set())
            for c in action.context.constraints:
                thresholds.setdefault(c.percept, set()).add(c.value)
        for goal in goals:
            if goal.percept == "loc":
                continue
            target = float(goal.target)  # type: ignore[arg-type]
            points = (
                {target - goal.tolerance, target + goal.tolerance}
                if goal.relation == "within"
                else {target}
            )
            thresholds.setdefault(goal.percept, set()).update(points)
        bands = {}
        for percept, values in sorted(thresholds.items()):
            edges = [-math.inf, *sorted(values), math.inf]
            bands[percept] = tuple(
                Band(percept, a, b) for a, b in zip(edges, edges[1:], strict=False)
            )
        return cls(bands)

    def band(self, percept: str, value: float) -> Band:
        """The band holding ``value`` (a value on a threshold: the band above it)."""
        bands = self.bands[percept]
        return bands[bisect.bisect_right([b.lo for b in bands], value) - 1]

    def goal_band(self, goal: PerceptGoal) -> Band:
        """Where the backchainer aims a scalar goal: the band just inside a bound, or the band
        holding a ``within`` goal's centre."""
        bands = self.bands[goal.percept]
        target = float(goal.target)  # type: ignore[arg-type]
        if goal.relation == "<=":
            return next(b for b in bands if b.hi == target)
        if goal.relation == ">=":
            return next(b for b in bands if b.lo == target)
        return self.band(goal.percept, target)


@dataclass(frozen=True)
class Start:
    """What the robot perceives of each object at the start: its scalar percepts and loc."""

    percepts: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    loc: Mapping[str, Point] = field(default_factory=dict)
    how: str = ""
    pose: tuple[float, float, float] | None = None
    """The robot's own pose estimate then (x, y, theta), m and rad: not in the problem (module doc)."""


def _lines(text: str, prefix: str = "; ") -> str:
    return "\n".join(prefix + line if line else prefix.rstrip() for line in text.splitlines())


KEEPS_AND_LOSES = """\
What the abstraction keeps: each learned action <D, C, H> is an operator; its context C is the
precondition (checked on the band the action starts from, as the backchainer checks it), its
description D the effect. A scalar percept (dist, angle) is a set of bands between the thresholds
the contexts and the goal name; a constraint is a static predicate over bands. up / down moves the
percept to any band above / below (the control law is held until the aim); loc(tau) dir[head(rho)]
moves the object from one place to another.
What it loses: continuous contexts become intervals on named predicates, so how far an action
moves a percept (epsilon), the control law's scaling near the goal and an action's side effects on
the other percepts are gone. Pose simulation does not exist in PDDL: the push's heading
precondition (the robot behind the object on the line to the place) and the robot's own pose are
dropped; the executor's pose simulation and navigation put the robot there."""


def domain_text(actions: Sequence[Action], source: str = "") -> str:
    """The PDDL domain of ``actions``: one operator per learned action (module doc)."""
    if not actions:
        raise NoActionsError(
            "a PDDL domain needs at least one learned action, actual value: 0 actions"
            + (f" in {source}" if source else "")
            + ": learn them first (`ontogeny eval actions --db URL`)"
        )
    scalars = sorted(
        {a.description.percept for a in actions if not _moves_place(a)}
        | {c.percept for a in actions for c in a.context.constraints}
    )
    constraints = sorted(
        {c for a in actions for c in a.context.constraints},
        key=lambda c: (c.percept, c.op, c.value),
    )
    out = [
        f"; Ontogeny's learned actions as a PDDL domain{f', from {source}' if source else ''}.",
        "; Written by `ontogeny export pddl`; read it with unified_planning's PDDLReader.",
        ";",
        _lines(KEEPS_AND_LOSES),
        f"(define (domain {DOMAIN})",
        "  (:requirements :strips :typing)",
        f"  (:types thing place {' '.join(f'{p}-band' for p in scalars)})",
        "  (:predicates",
        "    (at ?o - thing ?p - place) ; loc(tau) is at the place (within the goal's tolerance)",
    ]
    for p in scalars:
        out.append(f"    ({p} ?o - thing ?b - {p}-band) ; {p}(tau) lies in band ?b")
        out.append(f"    ({p}-below ?a - {p}-band ?b - {p}-band) ; band ?a lies below band ?b")
    for c in constraints:
        out.append(
            f"    ({constraint_predicate(c)} ?b - {c.percept}-band) ; every value of ?b has {c}"
        )
    out.append("  )")
    for i, action in enumerate(actions):
        out.extend(_operator(action, i))
    out.append(")")
    return "\n".join(out) + "\n"


def _operator(action: Action, index: int) -> list[str]:
    d = action.description
    params: list[str] = ["?o - thing"]
    pre: list[str] = []
    band_of: dict[str, str] = {}
    if _moves_place(action):
        params.append("?from ?to - place")
        pre.append("(at ?o ?from)")
        effect = ["(not (at ?o ?from))", "(at ?o ?to)"]
    else:
        p = d.percept
        params.append(f"?from ?to - {p}-band")
        band_of[p] = "?from"
        pre.append(f"({p} ?o ?from)")
        pre.append(
            f"({p}-below ?from ?to)" if d.behaviour is Behaviour.UP else f"({p}-below ?to ?from)"
        )
        effect = [f"(not ({p} ?o ?from))", f"({p} ?o ?to)"]
    for c in action.context.constraints:
        if c.percept not in band_of:
            band_of[c.percept] = f"?{c.percept}"
            params.append(f"?{c.percept} - {c.percept}-band")
            pre.append(f"({c.percept} ?o ?{c.percept})")
        pre.append(f"({constraint_predicate(c)} {band_of[c.percept]})")
    comment = [
        f"  ; learned action {action.id if action.id is not None else index + 1} (U = {action.utility:.2f})",
        *(f"  ;   {line}" for line in str(action).splitlines()),
    ]
    if d.behaviour is Behaviour.DIR:
        comment.append("  ;   (its heading precondition needs pose simulation: dropped, see above)")
    return [
        *comment,
        f"  (:action {operator_name(action, index)}",
        f"    :parameters ({' '.join(params)})",
        f"    :precondition (and {' '.join(pre)})",
        f"    :effect (and {' '.join(effect)}))",
    ]


def problem_text(
    actions: Sequence[Action],
    goals: Sequence[PerceptGoal],
    things: Sequence[str],
    start: Start,
    places: Mapping[str, Point],
    goal_text: str = "",
) -> str:
    """The PDDL problem: the objects and places, the start as perceived, the goal's bands."""
    abstraction = Abstraction.of(actions, goals)
    named = {name_of(t): t for t in things}
    place_names = dict(places)
    goal_facts: list[str] = []
    tolerances: dict[str, float] = {}
    for goal in goals:
        who = name_of(_subject_name(goal))
        if who not in named:
            named[who] = _subject_name(goal)
        if goal.percept == "loc":
            xy = tuple(goal.target)  # type: ignore[arg-type]
            place = next((n for n, p in place_names.items() if math.dist(p, xy) < 1e-9), None)
            if place is None:
                place = f"point-{number(xy[0])}-{number(xy[1])}"
                place_names[place] = xy  # type: ignore[assignment]
            tolerances[place] = max(tolerances.get(place, 0.0), goal.tolerance)
            goal_facts.append(f"(at {who} {place})")
        elif goal.percept in abstraction.bands:
            goal_facts.append(f"({goal.percept} {who} {abstraction.goal_band(goal).name})")
        else:
            raise ExportError(
                f"a goal's percept must be one a learned action moves or constrains "
                f"({', '.join(sorted(abstraction.bands)) or 'none'}, or loc), actual value: {goal.percept!r}"
            )
    objects = [f"    {' '.join(sorted(named))} - thing"]
    place_list = sorted({ELSEWHERE, *(name_of(p) for p in place_names)})
    objects.append(f"    {' '.join(place_list)} - place")
    init: list[str] = []
    for p, bands in abstraction.bands.items():
        objects.append(f"    {' '.join(b.name for b in bands)} - {p}-band")
        for i, a in enumerate(bands):
            init.extend(f"({p}-below {a.name} {b.name})" for b in bands[i + 1 :])
        for c in sorted(
            {c for a in actions for c in a.context.constraints if c.percept == p}, key=str
        ):
            init.extend(f"({constraint_predicate(c)} {b.name})" for b in bands if b.satisfies(c))
    unknown = []
    for who, label in sorted(named.items()):
        seen = start.percepts.get(label)
        if seen is None:
            unknown.append(label)
            continue
        for p in abstraction.bands:
            if p in seen:
                init.append(f"({p} {who} {abstraction.band(p, seen[p]).name})")
        loc = start.loc.get(label)
        here = [
            n for n, xy in place_names.items()
            if loc is not None and math.dist(xy, loc) <= tolerances.get(n, 0.0)
        ]  # fmt: skip
        init.extend(f"(at {who} {name_of(n)})" for n in here or [ELSEWHERE])
    head = [
        f"; The goal{f' {goal_text!r}' if goal_text else ''} as a PDDL problem of domain {DOMAIN}.",
        *(f";   {g}" for g in goals),
        f"; The start: {start.how or 'what the robot perceives'}.",
    ]
    for p, bands in abstraction.bands.items():
        head.append(f"; {p} bands: " + ", ".join(f"{b.name} = [{b.lo:g}, {b.hi:g})" for b in bands))
    for n, xy in sorted(place_names.items()):
        head.append(
            f"; place {name_of(n)} = ({xy[0]:g}, {xy[1]:g})"
            + (f", within {tolerances[n]:g} m" if n in tolerances else "")
        )
    if unknown:
        head.append(f"; not perceived at the start (no facts of them): {', '.join(unknown)}")
    head.append(
        "; A <= or >= goal is the band just inside its bound, a within goal the band of its centre."
    )
    return (
        "\n".join(
            [
                *head,
                f"(define (problem {name_of(goal_text or 'start')})",
                f"  (:domain {DOMAIN})",
                "  (:objects",
                *objects,
                "  )",
                "  (:init",
                *(f"    {fact}" for fact in init),
                "  )",
                f"  (:goal (and {' '.join(goal_facts)}))",
                ")",
            ]
        )
        + "\n"
    )


def _subject_name(goal: PerceptGoal) -> str:
    if goal.subject_kind == "label":
        return str(goal.subject)
    return f"tau{goal.subject}" if goal.subject_kind == "tracker" else f"concept{goal.subject}"


# --- The start, as the robot perceives it ---------------------------------------------------


def observe_start(
    kb: KnowledgeBase | None,
    goals: Sequence[PerceptGoal],
    actions: Sequence[Action],
    scenario: object = "push",
    seed: int = 0,
    nearest: bool = False,
) -> Start:
    """Watch ``scenario`` until a goal would be given (as ``ontogeny goal`` does), bind each goal's
    object as the planner would, and read its percepts: the problem's initial state.

    Raises:
        ExportError: a goal's object is not in view then.
    """
    from grounding.loop import Hold
    from ontogeny.experience import Experience
    from ontogeny.planning import choose_binder, settle_time
    from planner import Executor
    from sim.scenario import Scenario, load_scenario
    from sim.sensors import STOP

    sc = scenario if isinstance(scenario, Scenario) else load_scenario(str(scenario))
    binder = choose_binder(kb, nearest)
    experience = Experience.in_world(sc, seed=seed, driver=Hold(STOP))
    executor = Executor(experience.loop, actions, binder=binder, seed=seed)
    t_start = settle_time(sc)
    while executor.step().t < t_start - 1e-9:
        pass
    tick = executor.tick.percepts  # type: ignore[union-attr]
    percepts: dict[str, dict[str, float]] = {}
    locs: dict[str, Point] = {}
    for goal in goals:
        who = _subject_name(goal)
        if who in percepts:
            continue
        found = binder.candidates(goal, tick)
        if not found:
            raise ExportError(
                f"a goal's object must be in view at the start to export its state, actual value: "
                f"no tracker in view could be {who} at t = {t_start:g} s in scenario {sc.name!r}"
            )
        hook = getattr(binder, "bound_to", None)
        if hook is not None:
            hook(goal, found[0], experience.loop.perception)
        executor.observer.bind(found[0])
        s = executor.observer.observe(tick, tick.snapshots)
        percepts[who] = {k: float(v) for k, v in s.percepts.items()}
        if s.loc is not None:
            locs[who] = (float(s.loc[0]), float(s.loc[1]))
    how = (
        f"the robot's own percepts at t = {t_start:g} s of scenario {sc.name!r}, seed {seed}, "
        f"objects bound {binder.how}"
    )
    pose = executor.situation.pose if executor.situation is not None else None
    return Start(percepts, locs, how, None if pose is None else (pose.x, pose.y, pose.theta))


# --- Export and solve -----------------------------------------------------------------------


@dataclass(frozen=True)
class Export:
    """The written files and what their names stand for."""

    domain: Path
    problem: Path
    operators: Mapping[str, Action]
    goals: tuple[PerceptGoal, ...]


def export(
    kb: KnowledgeBase,
    out: Path,
    goal: str | None = None,
    *,
    scenario: str = "push",
    seed: int = 0,
    nearest: bool = False,
    source: str = "",
    start: Start | None = None,
) -> Export:
    """Write ``domain.pddl`` and ``problem.pddl`` for the KB's learned actions and a goal sentence.

    ``start``: the initial state, when the caller observed it already (else ``observe_start`` in
    ``scenario`` with ``seed``).

    Raises:
        NoActionsError: the KB holds no learned actions.
        GoalSyntaxError, UnknownNameError: the goal does not parse or names what the KB lacks.
        ExportError: a goal's object is not in view at the start, or its percept has no bands.
    """
    from ontogeny.planning import compile_against
    from sim.scenario import load_scenario

    actions = tuple(kb.actions())
    text = domain_text(actions, source)  # raises NoActionsError first
    sc = load_scenario(scenario)
    goals = tuple(compile_against(kb, goal, sc, True)) if goal else ()
    labels = sorted({label.name for label in kb.labels()})
    if start is None:
        start = (
            observe_start(kb, goals, actions, sc, seed, nearest)
            if goals
            else Start(how="none given (no goal)")
        )
    places = {p.name: p.point for p in kb.places()}
    places.setdefault("center", (sc.width / 2, sc.height / 2))
    out.mkdir(parents=True, exist_ok=True)
    domain_path, problem_path = out / "domain.pddl", out / "problem.pddl"
    domain_path.write_text(text)
    problem_path.write_text(problem_text(actions, goals, labels, start, places, goal or ""))
    operators = {operator_name(a, i): a for i, a in enumerate(actions)}
    return Export(domain_path, problem_path, operators, goals)


@dataclass(frozen=True)
class Step:
    """One step of a PDDL plan: the operator, its arguments and the learned action it stands for."""

    operator: str
    arguments: tuple[str, ...]
    action: Action | None

    def __str__(self) -> str:
        call = f"({self.operator} {' '.join(self.arguments)})"
        if self.action is None:
            return call
        which = f"action {self.action.id}: " if self.action.id is not None else ""
        return f"{call}  ->  {which}{self.action.description}; {self.action.control_law}"


def solve(
    domain: Path, problem: Path, operators: Mapping[str, Action] | None = None
) -> tuple[Step, ...]:
    """Read the files with unified_planning's PDDL reader and solve them with pyperplan through it.

    Returns:
        The plan's steps, each mapped back to its learned action by the operator's name.

    Raises:
        UnsolvedError: the planner reports no plan (its status is in the message).
    """
    import unified_planning.shortcuts as up
    from unified_planning.engines import PlanGenerationResultStatus as Status
    from unified_planning.io import PDDLReader

    up.get_environment().credits_stream = None
    task = PDDLReader().parse_problem(str(domain), str(problem))
    with up.OneshotPlanner(name=PLANNER, params={"search": SEARCH}) as planner:
        result = planner.solve(task)
    if result.status not in (Status.SOLVED_SATISFICING, Status.SOLVED_OPTIMALLY):
        raise UnsolvedError(
            f"{PLANNER} must find a plan for {problem}, actual status: {result.status.name}"
        )
    known = dict(operators or {})
    return tuple(
        Step(
            step.action.name,
            tuple(str(p) for p in step.actual_parameters),
            known.get(step.action.name),
        )
        for step in result.plan.actions
    )


def steps_by_id(actions: Iterable[Action]) -> dict[str, Action]:
    """Operator names of a KB's actions (``a3-dist-down`` -> action 3), to map a plan back."""
    return {operator_name(a, i): a for i, a in enumerate(actions)}
