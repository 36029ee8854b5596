"""The skill interface: a named way of acting on the closed loop, run by the executor, traced by name.

A skill (Nav2's behaviours are the model: spin, back up, drive on heading, each a plugin of one
interface, reported by name) is a small frozen record of what to do, with a ``name`` and
``run(actor, parent) -> Segment``: it drives the loop through the ``Actor`` (the executor's face
to its skills: one tick at a time, the learned laws, the bounds, the trace) until it ends, writes
its trace step under ``parent`` with its name in the step's data (``skill``), and reports how it
ended. Goals, attempts and replanning stay with the executor (``planner.execute``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

from planner.binding import Binder
from planner.navigate import Laws
from planner.outcome import Budget
from planner.situation import Observer, Situation
from planner.trace import Trace
from sim.sensors import MotorCommand

LOST = 1.0
"""s out of view before a segment ends for it (and before the executor looks for it again)."""


class Actor(Protocol):
    """What a skill sees of the executor (``planner.execute.Executor``)."""

    trace: Trace
    laws: Laws | None
    budget: Budget
    t0: float
    """s: when the goal was given (the goal's bound counts from it)."""
    observer: Observer
    binder: Binder
    tick: Any
    """The last tick of the loop (``grounding.loop.Tick``): its percepts, its frame."""

    def step(self, command: MotorCommand = ...) -> Situation:
        """Hold ``command`` for a tick and observe."""
        ...

    def now(self) -> Situation:
        """The situation at the last tick."""
        ...


@dataclass(frozen=True)
class Segment:
    """How a skill's run ended.

    Args:
        skill: the skill's name.
        end: how it ended (``done``, ``broke``, ``stalled``, ``holds``, ``timeout``, ...;
            ``skipped`` when there was nothing to do, or no law to do it with).
        step: its trace step (None when skipped).
        why: the reason, in words ('' when it needs none).
        found: the trackers it found (a search).
    """

    skill: str
    end: str
    step: int | None
    why: str = ""
    found: tuple[int, ...] = ()

    @property
    def ran(self) -> bool:
        return self.step is not None


class Skill(Protocol):
    """A way of acting: ``name`` is what the trace calls it; ``run`` acts until it ends."""

    name: ClassVar[str]

    def run(self, actor: Actor, parent: int) -> Segment:
        """Act on the loop through ``actor``, tracing under step ``parent``; say how it ended."""
        ...


def begin(
    actor: Actor,
    skill: str,
    summary: str,
    parent: int,
    t: float,
    *,
    kind: str = "segment",
    data: Mapping[str, Any] | None = None,
) -> int:
    """Open a skill's trace step under ``parent``, starting at ``t`` (s), naming the skill."""
    return actor.trace.add(
        kind, summary, parent=parent, t_start=t, data={"skill": skill, **(data or {})}
    )
