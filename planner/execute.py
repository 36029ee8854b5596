"""Execution: bind, backchain, and run the skill for the chosen action, replanning when a context breaks.

The executor keeps the goal, the attempt and its bounds, and the explanation trace; the ways of
acting are skills (``planner.skills``), each named in the trace step it writes. A leaf action of
the backchained plan runs as the skill for it (face for angle, approach for dist, push for a
``loc dir`` action): its control law drives the closed loop (``grounding.loop.ClosedLoop``),
scaled by Eq 21-22, its context monitored every tick; when it breaks (the object slid off the
bumper) the segment ends and the planner decides again from what it perceives now (a reactive
plan), a bounded number of times within a bounded time. When several preconditions fail at once
the planner simulates poses and goes to a reachable one (``planner.reposition``: back out,
drive to a standoff, dock) until the context holds, then acts. A lost object is searched for.

The result is a typed record, never None: an ``Outcome`` (succeeded, failed, timed-out,
unreachable, unbound, each mapped onto the stored ``kb.ontology.PlanStatus``), the reason naming
the constraint, action or value, the failing step, and the explanation trace (``planner.trace``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from grounding.loop import ClosedLoop, Tick
from kb.ontology import Action, Behaviour, PerceptGoal
from planner.ablation import off
from planner.backchain import Choice, backchain
from planner.binding import Binder, NearestInView
from planner.identity import doubt, gather, reacquire, same_shape, split_heirs
from planner.navigate import Laws
from planner.outcome import Budget, Outcome, Result, Stop, confirm
from planner.pose_simulation import Predictor
from planner.reposition import NoPushPose, detour, go_to_context
from planner.route import (
    MIN_RADIUS,
    ROUTE_CLEARANCE,
    blocked_target,
    blocked_way,
    object_route,
    route_legs,
)
from planner.situation import Observer, Situation
from planner.skills import Approach, Face, Push, Search
from planner.trace import Trace, fmt, percepts_record
from sim.sensors import STOP, MotorCommand


class _Relay:
    """The loop's driver: the executor sets the command before each tick."""

    def __init__(self) -> None:
        self.next = STOP

    def command(self, percepts: object) -> MotorCommand:
        return self.next


REBIND = 0.3
"""m beyond the object's size: a new tracker this near where it was last is the same object."""
CONFIRM = 5
"""Ticks the robot stands still to confirm a goal from its own percepts before reporting success."""
RECORD_EVERY = 5
"""Ticks between two rows of ``Result.path``."""
SETTLE = 0.5
"""Of a place goal's tolerance: a goal that holds this near its centre is settled for rather
than repositioning (going round the object, about 15 s) to push it nearer its centre."""
NO_ROUTE = 2
"""Decisions running with no route for a place goal's object before the goal ends."""
DETOURS = 2
"""Detours a place goal may take when no pose behind the object fits for its push (``_detour``)..."""
DETOUR_BAND = 0.1
"""... each reached when loc(tau) is this near its point, m (a third of the nearest ring: the
second push's poses were simulated with the object at that point)."""
WATCH_EVERY, DOUBTS = 10, 2
"""Ticks between two views of the bound object added to its binder's match history; confirmations
with the bound object's identity in doubt before the goal fails."""


@dataclass
class Executor:
    """Achieves percept goals on a closed loop with a set of actions.

    Args:
        loop: the closed loop to drive (its body: the simulator, a robot).
        actions: the learned actions (or the hand-made set, ``planner.paper_actions``).
        binder: binds goals to trackers (default ``NearestInView``).
        budget: the attempt's bounds.
        predictor: pose simulation's percept prediction (default: the map's, ``MapPredictor``).
        seed: seeds pose simulation's sampling.
        on_tick: called with every tick (evaluation keeps the truth beside it).
        pushability: given a goal on loc(tau), why its object will not move when pushed ('' when
            it will or nobody knows): the learned pushability of its concept (issue 10).
    """

    loop: ClosedLoop
    actions: Sequence[Action]
    binder: Binder = field(default_factory=NearestInView)
    budget: Budget = field(default_factory=Budget)
    predictor: Predictor | None = None
    seed: int = 0
    on_tick: Callable[[Tick], None] | None = None
    pushability: Callable[[PerceptGoal], str] | None = None

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        self.laws = Laws.from_actions(self.actions)
        self._relay = _Relay()
        self._ticks: Iterator[Tick] = self.loop.run(self._relay)
        self.observer = Observer()
        self.tick: Tick | None = None
        self.situation: Situation | None = None
        self.path: list[tuple[float | None, ...]] = []
        self._n = 0
        self.detours = 0

    # --- the loop ---------------------------------------------------------------------------

    def step(self, command: MotorCommand = STOP) -> Situation:
        """Hold ``command`` for a tick (the first call perceives the first frame) and observe."""
        self._relay.next = command
        try:
            tick = next(self._ticks)
        except StopIteration:
            raise Stop(Outcome.FAILED, "the body ended (no more frames)", None) from None
        self.tick = tick
        if self.on_tick is not None:
            self.on_tick(tick)
        s = self.observer.observe(tick.percepts, tick.percepts.snapshots)
        if not s.in_view and s.tracker is not None and self.observer.loc is not None:
            s = self._rebind_near(tick, s)
        elif s.in_view and self._n % WATCH_EVERY == 0 and getattr(self, "goal", None) is not None:
            same_shape(self, self.goal, s.tracker)  # adds this view to the binder's history
        self.situation = s
        if self._n % RECORD_EVERY == 0:
            loc = (round(s.loc[0], 4), round(s.loc[1], 4)) if s.loc is not None else (None, None)
            self.path.append((round(s.t, 3), *(round(v, 4) for v in s.pose), *loc))
        self._n += 1
        return s

    def _rebind_near(self, tick: Tick, s: Situation) -> Situation:
        """The bound tracker is gone from view: a tracker seen where the object was last is the
        same object under a new tracker (trackers end while an object is out of view)."""
        last = self.observer.loc
        near = [
            (math.dist(snap.center, last), snap.tracker)
            for snap in tick.percepts.snapshots
            if snap.tracker is not None and snap.tracker != s.tracker
        ]
        near = [(d, t) for d, t in near if d <= REBIND + self.observer.size]
        heirs = () if off("split-heir") else split_heirs(tick.percepts, s.tracker)
        how = "is seen where the object was last"
        if near and min(near)[1] in heirs:
            # The bound tracker split this tick (a face beside the object joined its readings,
            # then parted): the part born nearest where the object was is the object, whatever
            # one view from contact range matches; it takes over the views seen before.
            _, tracker = min(near)
            how = f"is the part of tau{s.tracker}'s split born nearest where the object was"
            inherit = getattr(self.binder, "inherit", None)
            if inherit is not None:
                inherit(s.tracker, tracker)
        else:
            near = [
                (d, t)
                for d, t in near
                if getattr(self, "goal", None) is None or same_shape(self, self.goal, t)
            ]
            if not near:
                return s
            _, tracker = min(near)
        size = self.observer.size
        if getattr(self, "goal", None) is not None:
            self._bound(self.goal, tracker)
        self.observer.bind(tracker)
        self.observer.size = size
        s = self.observer.observe(tick.percepts, tick.percepts.snapshots)
        if hasattr(self, "trace"):
            self.trace.add(
                "bind", f"rebind: tau{tracker} {how}, {fmt(last)}",
                parent=self.root, t_start=s.t, data={"tracker": tracker},
            )  # fmt: skip
        return s

    def now(self) -> Situation:
        """The situation at the last tick (the first call perceives the first frame)."""
        if self.situation is None or self.loop.percepts is None:
            return self.step()
        return self.situation

    # --- one attempt ------------------------------------------------------------------------

    def achieve(self, goal: PerceptGoal, text: str | None = None) -> Result:
        """Bind, plan and act until ``goal`` holds or a bound is hit; return the record."""
        s = self.now()
        self.goal: PerceptGoal | None = goal
        self.t0 = s.t
        self.path = []
        self.trace = Trace(text or str(goal))
        self.root = self.trace.add(
            "goal", str(goal), t_start=s.t,
            data={"goal": str(goal), "percept": goal.percept, "relation": goal.relation,
                  "target": list(goal.target) if isinstance(goal.target, tuple) else goal.target,
                  "tolerance": goal.tolerance},
        )  # fmt: skip
        self.replans = 0
        self.stalls = 0
        self.satisfied_at: float | None = None
        try:
            outcome, reason, failing = self._attempt(goal)
        except Stop as stop:
            outcome, reason, failing = stop.outcome, stop.reason, stop.step
        s = self.now()
        if outcome is not Outcome.SUCCEEDED and goal.percept == "loc" and s.loc is not None:
            way = blocked_way(self.loop.perception.grid, s.loc, goal.target, s.size)  # type: ignore[arg-type]
            reason = f"{reason}; {way}" if way and "furniture" not in reason else reason
        self.trace.update(self.root, t_end=s.t)
        self.trace.add(
            "outcome", f"{outcome}: {reason}", parent=self.root, t_start=s.t,
            data={"outcome": str(outcome), "failing_step": failing, "seconds": round(s.t - self.t0, 3),
                  "replans": self.replans, **percepts_record(s)},
        )  # fmt: skip
        plan = self.trace.plan(outcome.plan_status, f"{outcome}: {reason}")
        return Result(
            outcome,
            reason,
            failing,
            plan,
            s.tracker,
            self.t0,
            s.t,
            s,
            self.replans,
            tuple(self.path),
        )

    def _attempt(self, goal: PerceptGoal) -> tuple[Outcome, str, int | None]:
        if self.laws is None:
            step = self.trace.add(
                "fail", "no turn and drive actions to move with", parent=self.root
            )
            return (
                Outcome.FAILED,
                "the action set has no turn-in-place (angle up/down) and drive (dist down) actions",
                step,
            )
        refused = self._refused_up_front(goal)
        if refused:
            step = self.trace.add("fail", refused, parent=self.root)
            return Outcome.FAILED, refused, step
        self._bind(goal)
        self._place = goal if goal.percept == "loc" and isinstance(goal.target, tuple) else None
        self._no_route = 0
        self.detours = 0
        for leg in route_legs(self, goal):
            outcome = self._pursue(leg, final=False)
            if outcome[0] is not Outcome.SUCCEEDED:
                return outcome
        return self._pursue(goal)

    def _refused_up_front(self, goal: PerceptGoal) -> str:
        """Why the goal is refused before binding ('' if not): only a push (a dir action) changes
        its percept and the robot's own record says its object does not move when pushed."""
        if self.pushability is None:
            return ""
        movers = [a for a in self.actions if a.description.percept == goal.percept]
        if not movers or any(a.description.behaviour is not Behaviour.DIR for a in movers):
            return ""
        refused = self.pushability(goal)
        return f"{refused}; refused before binding" if refused else ""

    def _pursue(self, goal: PerceptGoal, final: bool = True) -> tuple[Outcome, str, int | None]:
        """Plan and act until ``goal`` holds (confirmed when ``final``) or a bound is hit."""
        last_end = ""
        while True:
            s = self.now()
            if s.t - self.t0 > self.budget.seconds:
                value = s.value(goal.percept)
                if value is not None and goal.satisfied(value):
                    return (
                        Outcome.SUCCEEDED,
                        f"{goal.percept}(tau{s.tracker}) = {fmt(value)}: {goal} holds (at the time bound, short of its centre)",
                        None,
                    )
                return (
                    Outcome.TIMED_OUT,
                    f"{self.budget.seconds:g} s passed before {goal} held",
                    None,
                )
            if not s.in_view:
                reacquire(self, goal)  # wait a moment, then rebind or search
                s = self.now()
            self._still_possible(s)
            choice = backchain(goal, s, self.actions)
            value = s.value(goal.percept)
            closest = last_end in ("passed", "closest", "done")
            holds = value is not None and goal.satisfied(value)
            if holds and not final:
                return (
                    Outcome.SUCCEEDED,
                    f"{goal.percept}(tau{s.tracker}) = {fmt(value)}: {goal} holds",
                    None,
                )
            if holds and self.satisfied_at is None:
                self.satisfied_at = s.t
            polished = (
                self.satisfied_at is not None and s.t - self.satisfied_at >= self.budget.polish
            )
            settle = holds and settles(goal, value, choice)
            if choice.satisfied or (
                holds and (polished or settle or (closest and last_end == "done"))
            ):
                seen = confirm(self.step, goal, CONFIRM)
                why = doubt(self, goal, self.now().tracker) if seen is not None else ""
                if why:
                    self.doubts = getattr(self, "doubts", 0) + 1
                    step = self.trace.add("bind", why, parent=self.root, t_start=self.now().t)
                    if self.doubts >= DOUBTS:
                        return Outcome.FAILED, f"{goal} seemed to hold, but {why}", step
                    self._bind(goal, again=True)
                    last_end = ""
                    continue
                if seen is not None:
                    return (
                        Outcome.SUCCEEDED,
                        f"{goal.percept}(tau{s.tracker}) = {fmt(seen)}: {goal} holds "
                        f"(confirmed over {CONFIRM} views, stopped)",
                        None,
                    )
                last_end = ""
                continue
            decide = self._decide_step(choice, s)
            leaf = choice.leaf()
            if leaf.failure is not None and not leaf.simulate:
                return Outcome.FAILED, f"{leaf.failure} (for {leaf.goal})", decide
            if (
                self.pushability is not None
                and choice.action is not None
                and choice.action.description.behaviour is Behaviour.DIR
            ):
                refused = self.pushability(goal)
                if refused:
                    step = self.trace.add("fail", refused, parent=decide, t_start=s.t)
                    return Outcome.FAILED, refused, step
            if leaf.simulate:
                try:
                    go_to_context(self, leaf, decide)
                except Stop as stop:
                    settled = self._settle_unreachable(goal, final and holds, stop)
                    if settled is not None:
                        return settled
                    leg = self._detour(goal, leaf, stop)
                    if leg is None:
                        raise
                    outcome = self._pursue(leg, final=False)
                    if outcome[0] is not Outcome.SUCCEEDED:
                        return outcome
                last_end = ""
                continue
            ran = skill_for(leaf).run(self, decide)
            end, segment = ran.end, ran.step
            last_end = end if leaf.depth == 0 else ""
            if end == "stalled":
                self.stalls += 1
                if self.stalls >= self.budget.stalls:
                    action = leaf.action
                    return Outcome.FAILED, (
                        f"the action '{action.description}' ({action.control_law}) showed no effect "
                        f"with its context holding, {self.stalls} times: {self.trace.data(segment).get('why', '')}"
                    ), segment  # fmt: skip
            if end in ("broke", "lost", "stalled", "timeout"):
                self._replan(self.trace.data(segment).get("why", end), segment)

    def _detour(self, goal: PerceptGoal, leaf: Choice, stop: Stop) -> PerceptGoal | None:
        """A place goal's push with no pose behind the object that fits (``NoPushPose``) goes
        by a detour: a leg to a point from which it does (``planner.reposition.detour``), at
        most ``DETOURS`` times a goal; None otherwise (the goal fails as the reposition did).
        Never with ``--ablate detour``."""
        if not isinstance(stop, NoPushPose) or off("detour") or self.detours >= DETOURS:
            return None
        s = self.now()
        point = detour(self, leaf)
        if point is None:
            self.trace.add(
                "decide", f"no detour either: {stop.reason}", parent=self.root, t_start=s.t
            )
            return None
        self.detours += 1
        self.trace.add(
            "decide", f"no pose behind the object fits for its push to {fmt(goal.target)}: first to "
            f"{fmt(point)}, from where one does (detour {self.detours} of at most {DETOURS})",
            parent=self.root, t_start=s.t, data={"detour": [round(v, 3) for v in point]},
        )  # fmt: skip
        return replace(goal, target=point, tolerance=DETOUR_BAND)

    def _settle_unreachable(
        self, goal: PerceptGoal, holds: bool, stop: Stop
    ) -> tuple[Outcome, str, int | None] | None:
        """A goal that holds, whose object no pose can be reached to push nearer the centre
        from, is settled for as it is: confirmed over ``CONFIRM`` still views with its identity
        not in doubt, it succeeded (the goal asks for its tolerance, no more); None otherwise
        (the goal fails as the reposition did). Never with ``--ablate settle-unreachable``."""
        if not holds or stop.outcome is not Outcome.UNREACHABLE or off("settle-unreachable"):
            return None
        seen = confirm(self.step, goal, CONFIRM)
        if seen is None or doubt(self, goal, self.now().tracker):
            return None
        s = self.now()
        return (
            Outcome.SUCCEEDED,
            f"{goal.percept}(tau{s.tracker}) = {fmt(seen)}: {goal} holds (confirmed over "
            f"{CONFIRM} views, stopped; nearer its centre is out of reach: {stop.reason})",
            None,
        )

    def _still_possible(self, s: Situation) -> None:
        """A place goal found impossible on the map as it is now (the furniture test, or no
        route for the object, twice running) ends at once with that reason (``Stop``), not after
        pushing at it: the map grows as the robot moves, so what was open at the start may not be."""
        goal = getattr(self, "_place", None)
        grid = getattr(self.loop.perception, "grid", None)
        if goal is None or grid is None or s.loc is None:
            return
        size = self.observer.size
        if math.dist(s.loc, goal.target) <= 2 * max(size, MIN_RADIUS) + ROUTE_CLEARANCE:
            return  # the object itself beside the target: its own cells are no furniture
        why = blocked_target(grid, goal.target, size, s.loc)
        if not why:
            self._no_route = (
                self._no_route + 1 if object_route(grid, s.loc, goal.target, size) is None else 0
            )
            if self._no_route >= NO_ROUTE:
                why = (
                    f"no way exists for the object from {fmt(s.loc)} to {fmt(goal.target)} over the "
                    f"map grown by its radius {size:.2f} m, as the robot sees it now"
                )
        if why:
            step = self.trace.add("fail", why, parent=self.root, t_start=s.t)
            raise Stop(Outcome.FAILED, why, step)

    def _replan(self, cause: str, segment: int) -> None:
        self.replans += 1
        s = self.now()
        self.trace.add(
            "replan",
            f"replan {self.replans}: {cause}",
            parent=self.root,
            t_start=s.t,
            data={"cause": cause},
        )
        if self.replans > self.budget.replans:
            raise Stop(
                Outcome.FAILED,
                f"replanned {self.replans} times (bound {self.budget.replans}); last cause: {cause}",
                segment,
            )

    # --- binding ----------------------------------------------------------------------------

    def _bind(self, goal: PerceptGoal, again: bool = False) -> None:
        s = self.now()
        unknown = getattr(self.binder, "unknown", None)
        why = unknown(goal) if unknown is not None else ""
        if why:  # no tracker can ever be it: no looking around
            step = self.trace.add("bind", why, parent=self.root, t_start=s.t)
            raise Stop(Outcome.UNBOUND, f"{_subject(goal)} cannot be bound: {why}", step)
        found = gather(self, goal)
        if again:  # the bound tracker was in doubt: another, or search
            found = tuple(t for t in found if t != s.tracker)
        searched = None
        if not found:
            searched = Search(goal).run(self, self.root)
            found = searched.found
        if not found:
            why = getattr(self.binder, "why", "")
            s = self.now()
            step = self.trace.add(
                "bind", f"no tracker in view can be {_subject(goal)}" + (f": {why}" if why else ""),
                parent=self.root, t_start=s.t,
            )  # fmt: skip
            raise Stop(
                Outcome.UNBOUND,
                f"no tracker could be bound to {_subject(goal)}: "
                + (searched.why if searched is not None else "none in view")
                + (f"; {why}" if why else ""),
                step,
            )
        tracker = found[0]
        self._bound(goal, tracker)
        self.observer.bind(tracker)
        tick = self.tick.percepts  # type: ignore[union-attr]
        s = self.situation = self.observer.observe(tick, tick.snapshots)  # this tick, bound
        chose = getattr(self.binder, "chose", None)
        several = chose(goal, found) if chose is not None else ""
        self.trace.add(
            "bind", f"{_subject(goal)} -> tau{tracker} ({self.binder.how})" + (f"; {several}" if several else ""),
            parent=self.root, t_start=s.t,
            data={"tracker": tracker, "candidates": list(found), **percepts_record(s)},
        )  # fmt: skip

    def _bound(self, goal: PerceptGoal, tracker: int) -> None:
        """Tell the binder which tracker was bound (a ``ConceptBinder`` turns on Eq 14 for it)."""
        hook = getattr(self.binder, "bound_to", None)
        if hook is not None:
            hook(goal, tracker, self.loop.perception)
        faces = getattr(self.binder, "faces", None)
        if faces is not None:
            self.observer.faces = tuple(faces(goal))

    # --- trace helpers ----------------------------------------------------------------------

    def _decide_step(self, choice: Choice, s: Situation) -> int:
        step = self.trace.add(
            "decide",
            choice.difference or str(choice.goal),
            parent=self.root,
            t_start=s.t,
            data=percepts_record(s),
        )
        self._choice_steps(choice, step, s)
        return step

    def _choice_steps(self, choice: Choice, parent: int, s: Situation) -> None:
        if choice.action is not None:
            a = choice.action
            node = self.trace.add(
                "action", f"{a.description}; {a.control_law}; U = {a.utility_text}", parent=parent,
                data={"action": a.id, "description": str(a.description), "control_law": str(a.control_law),
                      "utility": None if a.hand_made else round(a.utility, 4), "reduces": choice.difference, "alternatives": choice.alternatives},
            )  # fmt: skip
            for c in choice.checks:
                self.trace.add(
                    "check",
                    f"{c.what}: observed {fmt(c.value)}",
                    parent=node,
                    data={"holds": c.holds, "value": c.value},
                )
        elif choice.failure:
            self.trace.add("fail", choice.failure, parent=parent)
        for sub in choice.subgoals:
            node = self.trace.add(
                "subgoal",
                f"{sub.goal} (now {fmt(sub.value)})",
                parent=parent,
                data={"satisfied": sub.satisfied},
            )
            self._choice_steps(sub, node, s)
        if choice.simulate:
            self.trace.add(
                "check",
                f"{len(choice.unmet)} preconditions fail at once: simulate poses"
                if len(choice.unmet) > 1
                else f"no action meets '{choice.unmet[0].what}' from here: simulate poses",
                parent=parent,
                data={"holds": False},
            )


def settles(goal: PerceptGoal, value: object, choice: Choice) -> bool:
    """Whether a place goal that holds is settled for as it is: its loc within ``SETTLE`` of its
    tolerance from the target, and driving it nearer its centre would take a reposition (the
    choice asks for pose simulation), about 15 s for precision the goal does not ask for."""
    return (
        goal.percept == "loc"
        and isinstance(goal.target, tuple)
        and isinstance(value, tuple)
        and not off("settle")
        and goal.satisfied(value)
        and choice.leaf().simulate
        and math.dist(value, goal.target) <= SETTLE * goal.tolerance
    )


def _subject(goal: PerceptGoal) -> str:
    return {
        "label": f"'{goal.subject}'",
        "tracker": f"tracker {goal.subject}",
        "concept": f"concept {goal.subject}",
    }[goal.subject_kind]


def skill_for(leaf: Choice) -> Face | Approach | Push:
    """The skill that runs a leaf's action: push for a ``loc dir`` action (or any goal on loc),
    face for an action on angle, approach for one on dist (or any other scalar percept)."""
    action, goal = leaf.action, leaf.goal
    assert action is not None
    if (
        action.description.behaviour is Behaviour.DIR
        or goal.percept == "loc"
        or isinstance(goal.target, tuple)
    ):
        return Push(leaf)
    if action.description.percept == "angle":
        return Face(leaf)
    return Approach(leaf)
