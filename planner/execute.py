"""Execution: bind, backchain, simulate poses, navigate, and drive the chosen control law, replanning when a context breaks.

Each tick the chosen action's control law drives the closed loop (``grounding.loop.ClosedLoop``):
its constant output m scaled by s = min(1, |E[f] - g| / epsilon) (Eq 21-22), where E[f] predicts
the percept one latency ahead from its last change. The action's context is monitored every tick;
when it breaks (the object slid off the bumper) the segment ends and the planner decides again
from what it perceives now (a reactive plan), a bounded number of times within a bounded time.
When several preconditions fail at once the planner simulates poses (``planner.pose_simulation``),
goes to a reachable one (``planner.navigate``) and docks until the context holds, then acts.

The result is a typed record, never None: an ``Outcome`` (succeeded, failed, timed-out,
unreachable, unbound, each mapped onto the stored ``kb.ontology.PlanStatus``), the reason naming
the constraint, action or value, the failing step, and the explanation trace (``planner.trace``).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np

from grounding.loop import ClosedLoop, Tick
from kb.ontology import Action, Behaviour, PerceptGoal, Point
from planner.backchain import Aim, Check, Choice, aim_of, backchain, checks_of, push_line
from planner.binding import Binder, NearestInView
from planner.navigate import Laws, _s
from planner.outcome import Budget, Outcome, Result, Stop
from planner.pose_simulation import Predictor
from planner.reposition import Repositioning
from planner.situation import Observer, Situation, centring_error
from planner.trace import Trace
from sim.sensors import STOP, TICK, MotorCommand


class _Relay:
    """The loop's driver: the executor sets the command before each tick."""

    def __init__(self) -> None:
        self.next = STOP

    def command(self, percepts: object) -> MotorCommand:
        return self.next


LATENCY = TICK
"""s: a percept is one tick old when the command it leads to starts."""
DEBOUNCE = 2
"""Ticks a constraint must fail running before its context counts as broken (noise at a bound)."""
STALL_WINDOW = 2.0
"""s over which an action that shows less than a quarter of its effect is stalled."""
BLOCKED = 0.01
"""m/s: driving, the static readings change at least this fast (median), or the robot is blocked."""
BIAS_TRAVEL = 0.08
"""m a push must move the object before its bias off the heading is measured."""
LOST = 1.0
"""s out of view before a segment ends for it."""
CENTRE_GAIN = 3.0
"""Gain on the object's angle off ahead when pushing (radians of error per radian)."""
BREAK_DEGREES = 24.0
"""deg: a push whose line passes the goal at this angle from the object has lost it..."""
LINE_MISS = 2.0
"""... or, near the goal, whose line passes this many done bands from it."""
REBIND = 0.3
"""m beyond the object's size: a new tracker this near where it was last is the same object."""
RECORD_EVERY = 5
"""Ticks between two rows of ``Result.path``."""


@dataclass
class Executor(Repositioning):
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
                "bind", f"rebind: tau{tracker} is seen where the object was last, {_fmt(last)}",
                parent=self.root, t_start=s.t, data={"tracker": tracker},
            )  # fmt: skip
        return s

    def _now(self) -> Situation:
        if self.situation is None or self.loop.percepts is None:
            return self.step()
        return self.situation

    # --- one attempt ------------------------------------------------------------------------

    def achieve(self, goal: PerceptGoal, text: str | None = None) -> Result:
        """Bind, plan and act until ``goal`` holds or a bound is hit; return the record."""
        s = self._now()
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
        s = self._now()
        self.trace.update(self.root, t_end=s.t)
        self.trace.add(
            "outcome", f"{outcome}: {reason}", parent=self.root, t_start=s.t,
            data={"outcome": str(outcome), "failing_step": failing, "seconds": round(s.t - self.t0, 3),
                  "replans": self.replans, **self._percepts(s)},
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
        self._bind(goal)
        last_end = ""
        while True:
            s = self._now()
            if s.t - self.t0 > self.budget.seconds:
                value = s.value(goal.percept)
                if value is not None and goal.satisfied(value):
                    return (
                        Outcome.SUCCEEDED,
                        f"{goal.percept}(tau{s.tracker}) = {_fmt(value)}: {goal} holds (at the time bound, short of its centre)",
                        None,
                    )
                return (
                    Outcome.TIMED_OUT,
                    f"{self.budget.seconds:g} s passed before {goal} held",
                    None,
                )
            if not s.in_view:
                self._reacquire(goal)
                s = self._now()
            choice = backchain(goal, s, self.actions)
            value = s.value(goal.percept)
            closest = last_end in ("passed", "closest", "done")
            holds = value is not None and goal.satisfied(value)
            if holds and self.satisfied_at is None:
                self.satisfied_at = s.t
            polished = (
                self.satisfied_at is not None and s.t - self.satisfied_at >= self.budget.polish
            )
            if choice.satisfied or (holds and (polished or (closest and last_end == "done"))):
                return (
                    Outcome.SUCCEEDED,
                    f"{goal.percept}(tau{s.tracker}) = {_fmt(value)}: {goal} holds",
                    None,
                )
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
                self._simulate_and_go(leaf, decide)
                last_end = ""
                continue
            end, segment = self._act(leaf, decide)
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

    def _replan(self, cause: str, segment: int) -> None:
        self.replans += 1
        s = self._now()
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

    def _bind(self, goal: PerceptGoal) -> None:
        s = self._now()
        unknown = getattr(self.binder, "unknown", None)
        why = unknown(goal) if unknown is not None else ""
        if why:  # no tracker can ever be it: no looking around
            step = self.trace.add("bind", why, parent=self.root, t_start=s.t)
            raise Stop(Outcome.UNBOUND, f"{_subject(goal)} cannot be bound: {why}", step)
        found = self.binder.candidates(goal, self.tick.percepts)  # type: ignore[union-attr]
        if not found:
            found = self._look(goal)
        if not found:
            why = getattr(self.binder, "why", "")
            step = self.trace.add(
                "bind", f"no tracker in view can be {_subject(goal)}" + (f": {why}" if why else ""),
                parent=self.root, t_start=s.t,
            )  # fmt: skip
            raise Stop(
                Outcome.UNBOUND,
                f"no tracker in view could be bound to {_subject(goal)} after looking around for {self.budget.look:g} s"
                + (f": {why}" if why else ""),
                step,
            )
        tracker = found[0]
        self._bound(goal, tracker)
        self.observer.bind(tracker)
        tick = self.tick.percepts  # type: ignore[union-attr]
        s = self.situation = self.observer.observe(tick, tick.snapshots)  # this tick, bound
        self.trace.add(
            "bind", f"{_subject(goal)} -> tau{tracker} ({self.binder.how})", parent=self.root, t_start=s.t,
            data={"tracker": tracker, "candidates": list(found), **self._percepts(s)},
        )  # fmt: skip

    def _bound(self, goal: PerceptGoal, tracker: int) -> None:
        """Tell the binder which tracker was bound (a ``ConceptBinder`` turns on Eq 14 for it)."""
        hook = getattr(self.binder, "bound_to", None)
        if hook is not None:
            hook(goal, tracker, self.loop.perception)
        faces = getattr(self.binder, "faces", None)
        if faces is not None:
            self.observer.faces = tuple(faces(goal))

    def _look(self, goal: PerceptGoal) -> tuple[int, ...]:
        """Turn in place (bounded) until a candidate comes into view."""
        s = self._now()
        assert self.laws is not None
        start = s.t
        step = self.trace.add(
            "look", "turn in place to look for the object", parent=self.root, t_start=s.t
        )
        turned = 0.0
        while s.t - start < self.budget.look and turned < 2 * math.pi + 0.5:
            s = self.step(MotorCommand(0.0, self.laws.turn))
            turned += self.laws.turn * TICK
            found = self.binder.candidates(goal, self.tick.percepts)  # type: ignore[union-attr]
            if found:
                self.trace.update(step, t_end=s.t, found=list(found))
                return found
        self.trace.update(step, t_end=s.t, found=[])
        return ()

    def _reacquire(self, goal: PerceptGoal) -> None:
        """The bound tracker is out of view: wait a moment, then rebind near where it was."""
        s = self._now()
        lost_at = s.t
        for _ in range(int(LOST / TICK)):
            s = self.step()
            if s.in_view:
                return
        last = self.observer.loc
        found = self.binder.candidates(goal, self.tick.percepts)  # type: ignore[union-attr]
        if not found:
            found = self._look(goal)
        if not found:
            raise Stop(
                Outcome.UNBOUND,
                f"lost sight of tau{s.tracker} at t = {lost_at:.1f} s and found no tracker to rebind to",
                None,
            )
        old_size, old_loc = self.observer.size, last
        self._bound(goal, found[0])
        self.observer.bind(found[0])
        self.observer.size = old_size  # the same object under a new tracker
        s = self.step()
        self.trace.add(
            "bind",
            f"rebind: tau{found[0]} (tau{s.tracker} was last at {_fmt(old_loc)})",
            parent=self.root,
            t_start=s.t,
        )

    # --- trace helpers ----------------------------------------------------------------------

    def _percepts(self, s: Situation) -> dict[str, object]:
        return {
            "pose": [round(v, 4) for v in s.pose],
            "angle": _r(s.percepts.get("angle")),
            "dist": _r(s.percepts.get("dist")),
            "loc": None if s.loc is None else [round(v, 4) for v in s.loc],
        }

    def _decide_step(self, choice: Choice, s: Situation) -> int:
        step = self.trace.add(
            "decide",
            choice.difference or str(choice.goal),
            parent=self.root,
            t_start=s.t,
            data=self._percepts(s),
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
                    f"{c.what}: observed {_fmt(c.value)}",
                    parent=node,
                    data={"holds": c.holds, "value": c.value},
                )
        elif choice.failure:
            self.trace.add("fail", choice.failure, parent=parent)
        for sub in choice.subgoals:
            node = self.trace.add(
                "subgoal",
                f"{sub.goal} (now {_fmt(sub.value)})",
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

    # --- acting -----------------------------------------------------------------------------

    def _act(self, leaf: Choice, parent: int) -> tuple[str, int]:
        """Run the leaf's action until its aim, a broken context, no effect, or the segment bound."""
        action, goal = leaf.action, leaf.goal
        assert action is not None
        aim = leaf.aim or aim_of(goal, action.description.epsilon)
        s = self._now()
        start = s.t
        before = self._percepts(s)
        step = self.trace.add("segment", f"run '{action.description}'", parent=parent, t_start=s.t)
        history: deque[tuple[float, float | Point | None, float]] = deque(
            maxlen=int(STALL_WINDOW / TICK) + 1
        )
        failing: dict[str, int] = {}
        start_loc = s.loc
        headings: list[float] = []
        last_seen = s.t
        best = math.inf
        end, why = "timeout", f"the segment bound {self.budget.segment:g} s"
        target = goal.target if isinstance(goal.target, tuple) else None
        previous: float | Point | None = None
        scale_sum, ticks = 0.0, 0
        while s.t - start < self.budget.segment:
            if s.t - self.t0 > self.budget.seconds:
                end, why = "timeout", f"the goal's bound {self.budget.seconds:g} s"
                break
            value = s.value(goal.percept)
            if not s.in_view:
                if s.t - last_seen > LOST:
                    end, why = "lost", f"tau{s.tracker} out of view for {LOST:g} s"
                    break
            else:
                last_seen = s.t
                ahead = self._predict(value, previous)
                if aim.done(goal, value) or (aim.bound is None and aim.done(goal, ahead)):
                    # A within-goal is done when the percept one latency ahead is in its band:
                    # the command now would only carry it past the centre.
                    end, why = "done", f"{goal.percept} = {_fmt(value)}: {goal} holds"
                    break
                broken = self._broken(action, s, target, aim, failing)
                if broken:
                    end, why = "broke", broken
                    break
                remaining = self._remaining(action, aim, s, value)
                if remaining <= 0.0:
                    end, why = (
                        "passed",
                        f"{goal.percept} = {_fmt(value)} passed the aim {_fmt(aim.target)}",
                    )
                    break
                if goal.percept == "loc" and value is not None:
                    error = goal.error(value) + (
                        aim.remaining(value) if goal.satisfied(value) else 0.0
                    )
                    if goal.satisfied(value) and error > best + 0.01:
                        end, why = (
                            "closest",
                            f"loc = {_fmt(value)}: past its closest approach to {_fmt(aim.target)}",
                        )
                        break
                    best = min(best, error)
                stalled = self._stalled(action, history, s, value)
                if stalled:
                    end, why = "stalled", stalled
                    break
            predicted = self._predict(value, previous)
            remaining = self._remaining(action, aim, s, predicted) if s.in_view else 0.0
            scale = _s(remaining, action.description.epsilon) if s.in_view else 0.0
            tick = self.tick.percepts  # type: ignore[union-attr]
            history.append((s.t, value, scale, tick.ranges, tick.dynamic))
            previous = value
            m = action.control_law
            headings.append(s.pose.theta)
            scale_sum += scale
            ticks += 1
            s = self.step(
                MotorCommand(scale * m.drive, scale * m.turn + self._steer(action, s, target))
            )
        bias = self._learn_bias(action, start_loc, s, headings)
        self.trace.update(
            step, summary=f"run '{action.description}': {end}", t_end=s.t, end=end, why=why,
            **({"bias_deg": round(math.degrees(bias), 2)} if bias is not None else {}),
            before=before, after=self._percepts(s), mean_scale=round(scale_sum / max(ticks, 1), 3),
        )  # fmt: skip
        self.trace.add(end, why, parent=step, t_start=s.t) if end in (
            "broke",
            "stalled",
            "lost",
        ) else None
        return end, step

    def _learn_bias(
        self, action: Action, start: Point | None, s: Situation, headings: Sequence[float]
    ) -> float | None:
        """After a push that moved the object, how far off the heading it went (rad), averaged
        with what was seen before and kept within the description's cone (epsilon')."""
        if (
            action.description.behaviour is not Behaviour.DIR
            or start is None
            or s.loc is None
            or not headings
        ):
            return None
        dx, dy = s.loc[0] - start[0], s.loc[1] - start[1]
        if math.hypot(dx, dy) < BIAS_TRAVEL:
            return None
        heading = math.atan2(sum(math.sin(h) for h in headings), sum(math.cos(h) for h in headings))
        seen = math.remainder(math.atan2(dy, dx) - heading, 2 * math.pi)
        cone = math.acos(1.0 - (action.description.epsilon_prime or 0.0))
        old = self.observer.bias
        bias = seen if old == 0.0 else 0.5 * (old + seen)
        self.observer.bias = max(-cone, min(cone, bias))
        return self.observer.bias

    def _steer(self, action: Action, s: Situation, target: Point | None) -> float:
        """While pushing, the turn law scaled (Eq 21) by the object's angle off straight ahead,
        added to the push law: turning towards the object keeps it on the bumper, pushed stably
        (without it a box slides off within a second). The line to the goal is monitored, not
        steered: a box pushed on a face slides along it, so the robot repositions instead."""
        if action.description.behaviour is not Behaviour.DIR or target is None:
            return 0.0
        assert self.laws is not None
        error = centring_error(s)
        if error is None:
            return 0.0
        error *= CENTRE_GAIN
        return math.copysign(self.laws.turn * min(1.0, abs(error) / self.laws.turn_epsilon), error)

    def _predict(
        self, value: float | Point | None, previous: float | Point | None
    ) -> float | Point | None:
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

    def _remaining(
        self, action: Action, aim: Aim, s: Situation, value: float | Point | None
    ) -> float:
        """How much of the action's effect is still wanted (<= 0: past the aim)."""
        if value is None:
            return 0.0
        if isinstance(value, tuple):
            hx, hy = math.cos(s.pose.theta), math.sin(s.pose.theta)
            return (aim.target[0] - value[0]) * hx + (aim.target[1] - value[1]) * hy  # type: ignore[index]
        r = aim.remaining(value)
        return r if action.description.behaviour is Behaviour.UP else -r

    def _broken(
        self, action: Action, s: Situation, target: Point | None, aim: Aim, failing: dict[str, int]
    ) -> str:
        """The first constraint of the context that failed ``DEBOUNCE`` ticks running, or ''."""
        for c in checks_of(action, s, None, aim.band):
            if c.holds:
                failing.pop(c.what, None)
                continue
            failing[c.what] = failing.get(c.what, 0) + 1
            if failing[c.what] >= DEBOUNCE:
                return f"context broke: {c.what} (observed {_fmt(c.value)})"
        if target is not None and s.loc is not None:
            miss, _ = push_line((s.pose.x, s.pose.y, _way(s)), s.loc, target)
            far = math.dist(s.loc, target)
            if (
                miss > max(LINE_MISS * aim.band, far * math.sin(math.radians(BREAK_DEGREES)))
                and far > aim.band
            ):
                failing["line"] = failing.get("line", 0) + 1
                if failing["line"] >= DEBOUNCE:
                    return f"the line along the heading passes {miss:.3f} m from {_fmt(target)}, {far:.2f} m ahead"
            else:
                failing.pop("line", None)
        return ""

    def _stalled(
        self, action: Action, history: deque, s: Situation, value: float | Point | None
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
            now = self.tick.percepts  # type: ignore[union-attr]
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


def _way(s: Situation) -> float:
    """rad: where a push moves the object now: along the line from the robot's centre through
    loc(tau) (the bumper is a disc, so its contact normal passes through the centre)."""
    assert s.loc is not None
    return math.atan2(s.loc[1] - s.pose.y, s.loc[0] - s.pose.x)


def _subject(goal: PerceptGoal) -> str:
    return {
        "label": f"'{goal.subject}'",
        "tracker": f"tracker {goal.subject}",
        "concept": f"concept {goal.subject}",
    }[goal.subject_kind]


def _r(value: float | None) -> float | None:
    return None if value is None else round(float(value), 4)


def _fmt(value: object) -> str:
    if value is None:
        return "not perceived"
    if isinstance(value, tuple | list):
        return "(" + ", ".join(f"{float(v):.3g}" for v in value) + ")"
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


def checks_summary(checks: Sequence[Check]) -> str:
    """Preconditions in one line: ``dist <= 0.22 ✓ (0.2), angle >= 77 ✗ (70)``."""
    return ", ".join(f"{c.what} {'✓' if c.holds else '✗'} ({_fmt(c.value)})" for c in checks)
