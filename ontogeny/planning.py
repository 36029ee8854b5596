"""Planning a goal in the simulator: compile it against the KB, run the planner's executor, store the trace.

The application's library for ``ontogeny goal``, the demo and ``eval tasks``. The planner sees only
the closed loop's percepts; the simulator's truth is read here, at the end and beside each tick,
for evaluation and pictures only.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from dsl import Names, compile_goals
from grounding.loop import Hold, Tick
from kb.errors import OntogenyError
from kb.ontology import Action, PerceptGoal
from kb.pushability import Pushability
from kb.store import KnowledgeBase
from ontogeny.experience import Experience
from planner import PAPER_ACTIONS, Binder, Budget, ConceptBinder, Executor, NearestInView, Result
from planner.trace import as_json
from sim.scenario import Scenario, load_scenario
from sim.sensors import STOP
from sim.world import World

ACTION_SETS = {"paper": PAPER_ACTIONS}
"""The hand-made action sets ``--actions`` may name instead of the KB's learned actions."""
ACTION_SET_NAMES = {
    "paper": "Figure 5's actions I-III and the mirrors of I and II, hand-made (not learned)"
}
LEARN_ACTIONS = "ontogeny eval actions --db URL"
"""The command that learns actions into a knowledge base (from babbling; or ``--runs`` of ``learn``)."""
LEARN_CONCEPTS = "ontogeny learn"
"""The command that records the experience concepts are learned from."""
ROBOT_SOURCE = "robot"
"""The pushability records the planner reads: the robot's own, keyed by its concepts."""
SETTLE = 1.0
"""s the robot watches after the scenario's last event before the goal is given."""


class NothingLearnedError(OntogenyError, LookupError):
    """Raised when a goal is given to a knowledge base without the concepts or actions it needs."""


@dataclass(frozen=True)
class GoalRun:
    """One goal text run in the simulator: its results (one per percept goal, in order) and more.

    Args:
        text: the goal as written.
        results: the planner's records, one per percept goal attempted.
        plan_ids: their ids in the KB (None where no KB was given).
        actions: which actions the planner had (``learned (N)`` or the hand-made set's name).
        truth: where the bound object and the robot really were at the end (evaluation only).
        truth_path: (t, robot x, y, theta, object x, y) every few ticks, from the simulator.
        step_truths: where the robot and every object really were when each percept goal's
            attempt ended, in order (evaluation only): ``{"t", "robot": [x, y, theta],
            "objects": {name: [x, y, theta, present]}}``.
    """

    text: str
    results: tuple[Result, ...]
    plan_ids: tuple[int | None, ...]
    actions: str
    truth: dict[str, Any] = field(default_factory=dict)
    truth_path: tuple[tuple[float, ...], ...] = ()
    step_truths: tuple[dict[str, Any], ...] = ()

    @property
    def last(self) -> Result:
        return self.results[-1]

    def summary(self) -> dict[str, Any]:
        """The ``--json`` form: status, reason, plan_id, steps, sim_s, truth (and more)."""
        last = self.last
        plan = as_json(last.plan)
        return {
            "status": str(last.outcome),
            "reason": last.reason,
            "plan_id": self.plan_ids[-1],
            "steps": plan["steps"],
            "sim_s": round(sum(r.seconds for r in self.results), 3),
            "truth": self.truth,
            "goal": self.text,
            "plan_status": str(last.plan.status),
            "actions": self.actions,
            "replans": sum(r.replans for r in self.results),
            "plans": [
                {
                    "plan_id": pid,
                    "goal": r.plan.goal,
                    "status": str(r.outcome),
                    "reason": r.reason,
                    "sim_s": round(r.seconds, 3),
                }
                for pid, r in zip(self.plan_ids, self.results, strict=True)
            ],  # fmt: skip
        }


def choose_actions(
    kb: KnowledgeBase | None, named: str | Sequence[Action] | None
) -> tuple[Sequence[Action], str]:
    """The actions to plan with: a hand-made set by name, the actions given, else the KB's learned actions.

    Raises:
        NothingLearnedError: the KB holds no actions, no set was named and none were given.
        OntogenyError: an unknown set name.
    """
    if named is not None and not isinstance(named, str):
        given = tuple(named)
        if not given:
            raise NothingLearnedError(
                "no actions were given to plan with: learn them first "
                f"(`{LEARN_ACTIONS}`) or pass --actions paper"
            )
        return given, f"learned ({len(given)} actions, given by the caller)"
    if named is not None:
        if named not in ACTION_SETS:
            raise NothingLearnedError(
                f"--actions must be one of {sorted(ACTION_SETS)}, actual value: {named!r}"
            )
        return ACTION_SETS[named], f"{named}: {ACTION_SET_NAMES[named]}"
    run_id, learned = kb.latest_learning() if kb is not None else (None, ())
    if not learned:
        raise NothingLearnedError(
            "the knowledge base holds no learned actions, which planning needs: run "
            f"`{LEARN_ACTIONS}` to learn them (or pass --actions paper to plan with Figure 5's "
            "hand-made actions, labelled so)"
        )
    older = len(kb.actions()) - len(learned) if kb is not None else 0
    return learned, (
        f"learned ({len(learned)} actions of the newest learning, run {run_id}, from the "
        f"knowledge base" + (f"; {older} older actions not used" if older else "") + ")"
    )


def compile_against(
    kb: KnowledgeBase | None, text: str, scenario: Scenario, hand_made: bool
) -> list[PerceptGoal]:
    """The goal's percept goals, its names checked against the KB.

    With a hand-made action set (or binding by the nearest tracker) on a KB without concepts,
    labels are not checked (nothing is labelled yet) and ``center`` is the room's centre.

    Raises:
        NothingLearnedError: the KB has no concepts and no hand-made set was named.
    """
    room = (0.0, 0.0, scenario.width, scenario.height)
    if kb is None:
        return compile_goals(text, Names(room=room) if not hand_made else None)
    concepts = kb.concepts()
    if not concepts:
        if not hand_made:
            raise NothingLearnedError(
                "the knowledge base holds no concepts, so no goal's object can be named: run "
                f"`{LEARN_CONCEPTS}` to learn concepts, then `ontogeny label CONCEPT NAME` (or pass "
                "--nearest to bind the goal's object to the nearest tracker in view, labelled so)"
            )
        places = {p.name: p.point for p in kb.places()}
        names = Names(
            labels=frozenset(_labels_in(text)),
            places=places,
            room=room,
            center=places.get("center"),
        )
        return compile_goals(text, names)
    return compile_goals(text, Names.from_knowledge_base(kb, room=room))


def _labels_in(text: str) -> set[str]:
    from dsl import LabelRef, parse

    found: set[str] = set()

    def walk(node: Any) -> None:
        if isinstance(node, LabelRef):
            found.add(node.name)
        for value in getattr(node, "__dict__", {}).values():
            if isinstance(value, list | tuple):
                for v in value:
                    walk(v)
            elif hasattr(value, "__dict__"):
                walk(value)

    walk(parse(text))
    return found


def choose_binder(kb: KnowledgeBase | None, nearest: bool = False) -> Binder:
    """How goals are bound: by concept membership (``planner.ConceptBinder``, Eq 14) when the KB
    has labelled shape concepts, else (or with ``nearest``) the nearest tracker in view, the
    stand-in the trace names."""
    if nearest or kb is None:
        return NearestInView()
    concepts = {c.id for c in kb.concepts() if c.percept == "shape"}
    if not any(label.concept in concepts for label in kb.labels()):
        return NearestInView()
    return ConceptBinder.from_knowledge_base(kb)


def pushability_of(kb: KnowledgeBase | None) -> Callable[[PerceptGoal], str] | None:
    """Why a goal's object will not move when pushed, from what the robot learned about its own
    concepts: the pushability records of source ``robot`` (the learned push action's tries and
    successes per concept, ``kb.pushability``), summed over the concepts the goal's label names
    (a record keyed by a concept id the label names, or by the label where the robot's concept
    is known by its label alone). A record keyed by the experimenter's kinds (source ``truth``)
    is evaluation only and never read here. None without a KB (the executor then finds out by
    pushing: a blocked push is a stall)."""
    if kb is None:
        return None
    own = [r for r in kb.pushability() if r.source == ROBOT_SOURCE]
    named: dict[str, set[int]] = {}
    for label in kb.labels():
        concept = label.concept if isinstance(label.concept, int) else label.concept.id
        if concept is not None:
            named.setdefault(label.name, set()).add(concept)

    def refuse(goal: PerceptGoal) -> str:
        if goal.subject_kind == "label":
            ids = named.get(str(goal.subject), set())
            mine = [r for r in own if r.subject in ids or r.subject == goal.subject]
        else:
            mine = [r for r in own if isinstance(r.subject, int) and r.subject == goal.subject]
        if not mine:
            return ""
        record = Pushability(
            goal.subject,
            sum(r.pushes for r in mine),
            sum(r.moved for r in mine),
            ROBOT_SOURCE,
        )
        said = record.refusal()
        concepts = ", ".join(str(r.subject) for r in mine)
        return f"{said} (the robot's own pushes, by its concept {concepts})" if said else ""

    return refuse


def settle_time(scenario: Scenario) -> float:
    """When the goal is given: after the experimenter's last event, plus ``SETTLE``."""
    last = max((e.t for e in scenario.events), default=0.0)
    return last + SETTLE


class _TruthLog:
    """Keeps the simulator's truth beside the planner's ticks (evaluation only)."""

    def __init__(self, world: World, every: int = 5) -> None:
        self.world = world
        self.every = every
        self.rows: list[tuple[tuple[float, ...], dict[str, tuple[float, float]]]] = []
        self.n = 0

    def __call__(self, tick: Tick) -> None:
        if self.n % self.every == 0:
            truth = self.world.truth()
            objects = {
                k: (round(o.pose.x, 4), round(o.pose.y, 4))
                for k, o in truth.objects.items()
                if o.present
            }
            self.rows.append(((round(truth.t, 3), *(round(v, 4) for v in truth.robot)), objects))
        self.n += 1

    def path(self, focus: str | None) -> tuple[tuple[float, ...], ...]:
        """(t, robot x, y, theta, object x, y) rows; the object's NaN where it is absent."""
        nan = (math.nan, math.nan)
        return (
            tuple((*robot, *objects.get(focus, nan)) for robot, objects in self.rows)
            if focus
            else tuple(r for r, _ in self.rows)
        )


def nearest_object(world: World, loc: tuple[float, float] | None) -> str | None:
    """The present object whose true centre is nearest an estimated loc (evaluation only)."""
    if loc is None:
        return None
    present = [
        (math.dist((o.pose.x, o.pose.y), loc), name)
        for name, o in world.truth().objects.items()
        if o.present
    ]
    return min(present)[1] if present else None


def run_goal(
    text: str,
    *,
    scenario: str | Scenario = "push",
    seed: int = 0,
    kb: KnowledgeBase | None = None,
    actions: str | Sequence[Action] | None = None,
    budget: Budget | None = None,
    goals: Sequence[PerceptGoal] | None = None,
    nearest: bool = False,
    binder: Binder | None = None,
) -> GoalRun:
    """Compile ``text``, give it to the planner in a fresh simulation of ``scenario``, store the traces.

    Args:
        text: the goal in the goal language.
        scenario: a built-in scenario, a path, or a ``Scenario``.
        seed: seeds the world's noise and pose simulation.
        kb: where the goal, its plans and traces are stored, and names and actions come from.
        actions: a hand-made action set's name (``paper``), or the learned actions themselves,
            instead of the KB's learned actions.
        budget: the planner's bounds.
        goals: the compiled goals, when the caller compiled them already.
        nearest: bind a label to the nearest tracker in view (the stand-in; on a KB without
            concepts its name unchecked, as ``actions`` does); said so in the trace.
        binder: how a goal's subject is bound to a tracker (default: ``choose_binder``).
    """
    scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    chosen, described = choose_actions(kb, actions)
    compiled = (
        list(goals)
        if goals is not None
        else compile_against(kb, text, scenario, actions is not None or nearest)
    )
    binder = binder if binder is not None else choose_binder(kb, nearest)
    experience = Experience.in_world(scenario, seed=seed, driver=Hold(STOP))
    world = experience.world
    assert world is not None
    truth_log = _TruthLog(world)
    executor = Executor(
        experience.loop, chosen, binder=binder, budget=budget or Budget(), seed=seed,
        on_tick=truth_log, pushability=pushability_of(kb),
    )  # fmt: skip
    start = settle_time(scenario)
    while executor.step().t < start - 1e-9:
        pass
    goal_id = kb.assert_goal(text, compiled) if kb is not None else None
    results: list[Result] = []
    plan_ids: list[int | None] = []
    step_truths: list[dict[str, Any]] = []
    for goal in compiled:
        result = executor.achieve(goal, f"{text} :: {goal}" if len(compiled) > 1 else text)
        steps = result.plan.steps
        first = replace(steps[0], data={**steps[0].data, "actions": described, "scenario": scenario.name,
                                         "seed": seed, "path": [list(row) for row in result.path]})  # fmt: skip
        result = replace(result, plan=replace(result.plan, steps=(first, *steps[1:])))
        plan_ids.append(kb.assert_plan(result.plan, goal_id=goal_id) if kb is not None else None)
        results.append(result)
        step_truths.append(_truth_now(world))
        if str(result.outcome) != "succeeded":
            break
    truth = world.truth()
    focus = nearest_object(world, results[-1].situation.loc)
    final = {
        "robot_pose": [round(v, 4) for v in truth.robot],
        "object_xy": None
        if focus is None
        else [round(truth.objects[focus].pose.x, 4), round(truth.objects[focus].pose.y, 4)],
        "object": focus,
        "object_theta": None if focus is None else round(truth.objects[focus].pose.theta, 4),
        "objects": {
            name: [round(o.pose.x, 4), round(o.pose.y, 4), round(o.pose.theta, 4), o.present]
            for name, o in truth.objects.items()
        },
    }
    return GoalRun(
        text, tuple(results), tuple(plan_ids), described, final, truth_log.path(focus),
        tuple(step_truths),
    )  # fmt: skip


def _truth_now(world: World) -> dict[str, Any]:
    """The robot's and every object's true pose now (evaluation only)."""
    truth = world.truth()
    return {
        "t": round(truth.t, 3),
        "robot": [round(v, 4) for v in truth.robot],
        "objects": {
            name: [round(o.pose.x, 4), round(o.pose.y, 4), round(o.pose.theta, 4), o.present]
            for name, o in truth.objects.items()
        },
    }
