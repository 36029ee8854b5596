"""Binding: a goal's subject (a label, a concept, a tracker id) -> a live tracker the robot sees.

A goal's label names a concept (``kb.ontology.Label``); the right tracker is one whose shape is a
member of that concept (issue 9). Until shapes and concept membership are learned online, the
``NearestInView`` stand-in binds a label or concept to the nearest tracker in view (the only one,
in the paper's tasks) and says so in the trace; a goal on ``tracker N`` binds to tracker N when it
is alive. A ``Binder`` is any object with ``candidates``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from kb.ontology import PerceptGoal


class TickLike(Protocol):
    """The part of ``grounding.pipeline.Percepts`` binding reads."""

    trackers: Sequence[object]

    def of(self, tracker: int | None) -> dict[str, object]: ...


class Binder(Protocol):
    """Which live trackers may be a goal's subject, best first."""

    how: str
    """How it binds, for the trace (``nearest tracker in view (stand-in for shape membership)``)."""

    def candidates(self, goal: PerceptGoal, percepts: TickLike) -> tuple[int, ...]: ...


def in_view(percepts: TickLike) -> list[tuple[float, int]]:
    """(dist, id) of the trackers perceived this tick, nearest first."""
    seen = []
    for tracker in percepts.trackers:
        tid = int(tracker.id)  # type: ignore[attr-defined]
        values = percepts.of(tid)
        if "dist" in values:
            seen.append((float(values["dist"]), tid))  # type: ignore[arg-type]
    return sorted(seen)


@dataclass(frozen=True)
class NearestInView:
    """The stand-in binder: a tracker id binds to itself; a label or concept to the nearest tracker
    in view, since no shape of a live tracker can be matched with a concept yet.

    Args:
        min_dist: trackers nearer than this (m) are ignored (parts of the robot's own shadow).
    """

    min_dist: float = 0.0
    how: str = "the nearest tracker in view (a stand-in: shape membership of the concept is not yet checked online)"

    def candidates(self, goal: PerceptGoal, percepts: TickLike) -> tuple[int, ...]:
        seen = [(d, t) for d, t in in_view(percepts) if d >= self.min_dist]
        if goal.subject_kind == "tracker":
            return tuple(t for _, t in seen if t == int(goal.subject))
        return tuple(t for _, t in seen)
