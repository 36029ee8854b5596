"""The record of an attempt at a goal: how it ended (``Outcome``), its bounds (``Budget``), the ``Result``."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from kb.ontology import PerceptGoal, Plan, PlanStatus, Point
from planner.situation import Situation


class Outcome(StrEnum):
    """How an attempt at a goal ended."""

    SUCCEEDED = "succeeded"
    FAILED = "failed"  # acting did not reach the goal (no effect, too many replans, no action)
    TIMED_OUT = "timed-out"
    UNREACHABLE = "unreachable"  # no pose where the context holds can be reached
    UNBOUND = "unbound"  # no tracker in view can be the goal's subject

    @property
    def plan_status(self) -> PlanStatus:
        """The stored status: the KB keeps its five (solved, unsolvable, failed, timeout, running)."""
        return {
            Outcome.SUCCEEDED: PlanStatus.SOLVED,
            Outcome.FAILED: PlanStatus.FAILED,
            Outcome.TIMED_OUT: PlanStatus.TIMEOUT,
            Outcome.UNREACHABLE: PlanStatus.UNSOLVABLE,
            Outcome.UNBOUND: PlanStatus.UNSOLVABLE,
        }[self]


@dataclass(frozen=True)
class Budget:
    """The bounds of one attempt.

    Args:
        seconds: simulated seconds from the goal's start before it times out.
        replans: decisions after a broken context or a failed segment before it fails.
        segment: the longest one segment may run, s.
        look: the longest the robot looks around for its object, s.
        stalls: segments without the action's effect before it fails.
        polish: s the planner keeps driving a goal that holds towards its centre (its done
            band) before it settles for the tolerance.
    """

    seconds: float = 300.0
    replans: int = 25
    segment: float = 60.0
    look: float = 20.0
    stalls: int = 2
    polish: float = 60.0


@dataclass(frozen=True)
class Result:
    """The record of one attempt: never None, whatever happened.

    Args:
        outcome: how it ended.
        reason: why, naming the constraint, action or value.
        failing_step: the trace step where it failed (None on success).
        plan: the explanation trace with its stored status.
        tracker: the tracker the goal was bound to.
        t_start: when the goal was given, s; t_end: when the attempt ended, s.
        situation: what the robot perceived last.
        replans: how many times it decided again after a broken context or failed segment.
        path: the robot's estimated poses and the object's estimated loc over the attempt,
            (t, x, y, theta, loc_x, loc_y) rows (loc None when unknown), every few ticks.
    """

    outcome: Outcome
    reason: str
    failing_step: int | None
    plan: Plan
    tracker: int | None
    t_start: float
    t_end: float
    situation: Situation
    replans: int = 0
    path: tuple[tuple[float | None, ...], ...] = ()

    @property
    def seconds(self) -> float:
        return self.t_end - self.t_start


class Stop(Exception):
    """Ends an attempt from inside a step: outcome, reason, failing trace step."""

    def __init__(self, outcome: Outcome, reason: str, step: int | None) -> None:
        super().__init__(reason)
        self.outcome, self.reason, self.step = outcome, reason, step


def confirm(step: Callable[[], Situation], goal: PerceptGoal, ticks: int) -> float | Point | None:
    """Before success is reported: the goal's percept over ``ticks`` ticks of standing still
    (``step`` holds the stop command a tick), the median of the views (each coordinate for loc),
    when the bound object is in view in most of them and the median satisfies the goal; None
    otherwise (the planner acts again)."""
    views = []
    for _ in range(ticks):
        s = step()
        value = s.value(goal.percept)
        if s.in_view and value is not None:
            views.append(value)
    if len(views) * 2 <= ticks:
        return None
    if isinstance(views[0], tuple):
        median: float | Point = (
            float(np.median([v[0] for v in views])),  # type: ignore[index]
            float(np.median([v[1] for v in views])),  # type: ignore[index]
        )
    else:
        median = float(np.median(views))
    return median if goal.satisfied(median) else None
