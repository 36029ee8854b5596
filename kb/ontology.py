"""The ontology's vocabulary <Tra, Per, Con, Act>, goals and plans, as plain frozen dataclasses.

The little behaviour that belongs to the data lives here: a constraint holds or not, a context
lists what it lacks, a goal measures how far a percept is from it, and each prints in the paper's
notation. Everything is in the room frame: metres, radians; percept ``angle`` is in beam-index
degrees (90 = straight ahead), as the paper uses it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Literal

Point = tuple[float, float]
PerceptValue = float | tuple[float, ...]

ROBOT = None
"""The subject of the robot's own percepts (rho): ``Percept(subject=ROBOT, ...)``."""

SCALAR_PERCEPTS = ("angle", "dist", "head")
VECTOR_PERCEPTS = ("loc",)
PERCEPT_NAMES = ("supp", "angle", "dist", "loc", "head")
"""The perceptual functions Per: support, angle and dist of a tracker (Eq 6, 7), loc and head."""


def _num(value: float) -> str:
    """A number as printed in a description or context: the shortest form that reads back."""
    return f"{value:g}"


# --- Trackers and percepts ------------------------------------------------------------------


class EndReason(StrEnum):
    """Why a tracker ended: the paper's "no clear successor", made specific."""

    NO_SUCCESSOR = "no-successor"  # nothing in the next scan matches its circle
    SPLIT = "split"  # several snapshots claim it: ambiguous
    MERGE = "merge"  # it and another tracker claim one snapshot: ambiguous
    END_OF_RUN = "end-of-run"  # the stream stopped while it was alive


@dataclass(frozen=True)
class Snapshot:
    """A cluster of dynamic readings at one time, with its minimum enclosing circle.

    Args:
        t: time of the scan, s.
        support: the beam indices of its readings, ascending (Supp).
        center: centre of the enclosing circle in the room frame, m.
        radius: its radius, m.
        points: the readings' endpoints in the room frame, m, in support order.
        tracker: the tracker it was associated with, once known.
    """

    t: float
    support: tuple[int, ...]
    center: Point
    radius: float
    points: tuple[Point, ...] = ()
    tracker: int | None = None


@dataclass(frozen=True)
class Tracker:
    """A tracker tau: the process that follows one cluster over time, and the symbol for it."""

    id: int
    started: float
    ended: float | None = None
    end_reason: EndReason | None = None

    @property
    def alive(self) -> bool:
        return self.ended is None

    def __str__(self) -> str:
        life = f"{_num(self.started)}..{'' if self.ended is None else _num(self.ended)}"
        why = f", {self.end_reason}" if self.end_reason else ""
        return f"tau{self.id} [{life}{why}]"


@dataclass(frozen=True)
class Percept:
    """One value f_t(tau) of a perceptual function.

    Args:
        subject: the tracker id, or ``ROBOT`` (None) for the robot's own loc and head.
        t: time, s.
        name: the perceptual function, one of ``PERCEPT_NAMES``.
        value: a float for scalar percepts; a tuple for ``loc`` (x, y) and ``supp`` (indices).
    """

    subject: int | None
    t: float
    name: str
    value: PerceptValue

    @property
    def is_vector(self) -> bool:
        return isinstance(self.value, tuple)

    def __str__(self) -> str:
        who = "rho" if self.subject is None else f"tau{self.subject}"
        shown = (
            "(" + ", ".join(_num(v) for v in self.value) + ")"
            if isinstance(self.value, tuple)
            else _num(self.value)
        )
        return f"{self.name}_{_num(self.t)}({who}) = {shown}"


# --- Shapes and concepts --------------------------------------------------------------------


@dataclass(frozen=True)
class SituatedView:
    """One view of an object (Eq 8): the robot's loc and head, the support and the whole scan."""

    tracker: int
    t: float
    loc: Point
    head: float
    support: tuple[int, ...]
    ranges: tuple[float, ...]


@dataclass(frozen=True)
class Shape:
    """A shape percept: a set of situated views of one tracker, made consistent (Eq 11).

    ``inconsistency`` is mu(A) after optimisation; ``id`` is None until stored.
    """

    tracker: int
    views: tuple[SituatedView, ...]
    inconsistency: float
    id: int | None = None


@dataclass(frozen=True)
class Concept:
    """A concept sigma_f[q'] (Eq 10): the percepts within ``eta`` of a prototype percept."""

    percept: str
    prototype: int  # the prototype shape's id, for shape concepts
    eta: float = 0.02
    id: int | None = None


@dataclass(frozen=True)
class Membership:
    """A shape's membership of a concept, with the distance d(shape, prototype) (Eq 13)."""

    shape: int
    concept: int
    distance: float


@dataclass(frozen=True)
class Label:
    """A name the experimenter gives a concept (``recycle-bin``)."""

    name: str
    concept: int


@dataclass(frozen=True)
class Place:
    """A named point of the room frame (``center``)."""

    name: str
    x: float
    y: float

    @property
    def point(self) -> Point:
        return (self.x, self.y)


# --- Actions (Eq 15-22) ---------------------------------------------------------------------

Operator = Literal["<=", ">="]
OPERATORS: tuple[str, ...] = ("<=", ">=")


class Behaviour(StrEnum):
    """The qualitative behaviour b of a description (Eq 17)."""

    UP = "up"
    DOWN = "down"
    DIR = "dir"  # dir[f_k]: a vector percept moves along another percept f_k


@dataclass(frozen=True)
class Description:
    """D = <j, b, q_b>: the percept j, its behaviour b, and the thresholds of the effect q_b.

    ``direction`` names f_k for ``dir[f_k]``; ``epsilon_prime`` bounds its cosine (Eq 17).
    """

    percept: str
    behaviour: Behaviour
    epsilon: float
    direction: str | None = None
    epsilon_prime: float | None = None

    def __post_init__(self) -> None:
        if (self.behaviour is Behaviour.DIR) != (self.direction is not None):
            raise ValueError(
                f"a description has a direction exactly when its behaviour is dir, "
                f"actual values: behaviour={self.behaviour}, direction={self.direction!r}"
            )

    def effect(self, delta: PerceptValue, direction: tuple[float, ...] | None = None) -> bool:
        """q_b(delta): did a change delta of the percept show this behaviour?"""
        if self.behaviour is Behaviour.UP:
            return float(delta) > self.epsilon  # type: ignore[arg-type]
        if self.behaviour is Behaviour.DOWN:
            return -float(delta) > self.epsilon  # type: ignore[arg-type]
        d = tuple(delta)  # type: ignore[arg-type]
        if direction is None:
            raise ValueError(f"dir[{self.direction}] needs the value of {self.direction}")
        norm_d = math.hypot(*d)
        norm_k = math.hypot(*direction)
        if norm_d <= self.epsilon or norm_k == 0.0:
            return False
        cosine = sum(a * b for a, b in zip(d, direction, strict=True)) / (norm_d * norm_k)
        return cosine > 1.0 - (self.epsilon_prime or 0.0)

    def __str__(self) -> str:
        if self.behaviour is Behaviour.UP:
            return f"{self.percept}(tau) up, delta > {_num(self.epsilon)}"
        if self.behaviour is Behaviour.DOWN:
            return f"{self.percept}(tau) down, -delta > {_num(self.epsilon)}"
        return (
            f"{self.percept}(tau) dir[{self.direction}(rho)], ||delta|| > {_num(self.epsilon)}, "
            f"epsilon' = {_num(self.epsilon_prime or 0.0)}"
        )


@dataclass(frozen=True)
class Constraint:
    """An inequality x R c on a scalar percept (Eq 18): ``Constraint("dist", ">=", 0.43)``."""

    percept: str
    op: Operator
    value: float

    def __post_init__(self) -> None:
        if self.op not in OPERATORS:
            raise ValueError(
                f"a constraint's operator must be one of {OPERATORS}, actual value: {self.op!r}"
            )
        if not math.isfinite(self.value):
            raise ValueError(f"a constraint's value must be finite, actual value: {self.value!r}")

    def holds(self, value: float) -> bool:
        return value <= self.value if self.op == "<=" else value >= self.value

    def gap(self, value: float) -> float:
        """How far ``value`` is from satisfying the constraint (0 when it holds)."""
        return max(0.0, value - self.value) if self.op == "<=" else max(0.0, self.value - value)

    def __str__(self) -> str:
        return f"{self.percept} {self.op} {_num(self.value)}"


@dataclass(frozen=True)
class Context:
    """C: a conjunction of constraints; the empty context always holds."""

    constraints: tuple[Constraint, ...] = ()

    def holds(self, percepts: Mapping[str, float]) -> bool:
        return not self.unsatisfied(percepts)

    def unsatisfied(self, percepts: Mapping[str, float]) -> tuple[Constraint, ...]:
        """The constraints that fail (or whose percept is not perceived) for these percepts."""
        return tuple(
            c
            for c in self.constraints
            if c.percept not in percepts or not c.holds(percepts[c.percept])
        )

    def __str__(self) -> str:
        return ", ".join(str(c) for c in self.constraints) if self.constraints else "(empty)"


@dataclass(frozen=True)
class ControlLaw:
    """H: a constant motor output m (Eq 20), scaled near the goal by s(g, tau) (Eq 21-22)."""

    drive: float
    turn: float

    def scaled(self, remaining: float, epsilon: float) -> tuple[float, float]:
        """s(g, tau) * m with s = min(1, remaining / epsilon)."""
        s = 1.0 if epsilon <= 0 else min(1.0, abs(remaining) / epsilon)
        return (s * self.drive, s * self.turn)

    def __str__(self) -> str:
        return f"drive = {_num(self.drive)} m/s, turn = {_num(self.turn)} rad/s"


@dataclass(frozen=True)
class Action:
    """alpha = <D, C, H> with the utility figures it was learned with (Eq 19)."""

    description: Description
    context: Context
    control_law: ControlLaw
    precision: float = 0.0
    recall: float = 0.0
    repeatability: float = 0.0
    id: int | None = None

    @property
    def utility(self) -> float:
        """U = (precision * recall * repeatability) ** (1/3)."""
        return (self.precision * self.recall * self.repeatability) ** (1.0 / 3.0)

    def __str__(self) -> str:
        return f"Description: {self.description}\nContext: {self.context}\nControl law: {self.control_law}"


# --- Goals and plans ------------------------------------------------------------------------

SubjectKind = Literal["label", "tracker", "concept"]
Relation = Literal["within", "<=", ">="]


@dataclass(frozen=True)
class PerceptGoal:
    """A goal on one percept of one object: ``loc(tau_recycle-bin) within 0.15 of (3, 2)``.

    The subject stays symbolic (a label, a tracker id or a concept id as written); the planner
    binds it to a live tracker. ``within`` means ||value - target|| <= tolerance; ``<=`` and
    ``>=`` compare the value with target (tolerance unused, 0).
    """

    subject: str | int
    subject_kind: SubjectKind
    percept: str
    relation: Relation
    target: float | Point
    tolerance: float = 0.0

    def error(self, value: PerceptValue) -> float:
        """How far a percept value is from satisfying the goal (0 when it is satisfied)."""
        if self.relation == "within":
            if isinstance(self.target, tuple):
                distance = math.dist(tuple(value), self.target)  # type: ignore[arg-type]
            else:
                distance = abs(float(value) - self.target)  # type: ignore[arg-type]
            return max(0.0, distance - self.tolerance)
        if self.relation == "<=":
            return max(0.0, float(value) - float(self.target))  # type: ignore[arg-type]
        return max(0.0, float(self.target) - float(value))  # type: ignore[arg-type]

    def satisfied(self, value: PerceptValue) -> bool:
        return self.error(value) == 0.0

    def __str__(self) -> str:
        who = (
            f"tau_{self.subject}"
            if self.subject_kind == "label"
            else f"tau_{self.subject_kind}{self.subject}"
        )
        target = (
            f"({_num(self.target[0])}, {_num(self.target[1])})"
            if isinstance(self.target, tuple)
            else _num(self.target)
        )
        if self.relation == "within":
            return f"{self.percept}({who}) within {_num(self.tolerance)} of {target}"
        return f"{self.percept}({who}) {self.relation} {target}"


class PlanStatus(StrEnum):
    """How a plan ended; a plan always has one, never None (unified-planning's habit)."""

    SOLVED = "solved"
    UNSOLVABLE = "unsolvable"  # no learned action can reduce the difference
    FAILED = "failed"  # execution did not reach the goal
    TIMEOUT = "timeout"
    RUNNING = "running"


@dataclass(frozen=True)
class PlanStep:
    """One node of an explanation trace: what the planner did or decided, and why.

    Steps form a tree by ``parent`` (the index of the parent step in the plan, None for roots),
    ordered by ``order`` among siblings.
    """

    kind: str  # e.g. "goal", "subgoal", "action", "simulate", "observe", "fail"
    summary: str
    parent: int | None = None
    order: int = 0
    data: Mapping[str, object] = field(default_factory=dict)
    t_start: float | None = None
    t_end: float | None = None


@dataclass(frozen=True)
class Plan:
    """A plan for a goal, with its explanation trace and how it ended."""

    goal: str
    status: PlanStatus
    steps: tuple[PlanStep, ...] = ()
    reason: str = ""
    id: int | None = None


# --- Runs and the raw trace -----------------------------------------------------------------


@dataclass(frozen=True)
class Run:
    """One session of experience: a scenario (or log) run with a seed for a duration."""

    source: str  # scenario name or log path
    seed: int | None = None
    params: Mapping[str, object] = field(default_factory=dict)
    id: int | None = None


@dataclass(frozen=True)
class FrameRecord:
    """One tick of the raw sensorimotor trace <z_t, u_t> (Eq 2), as stored on request.

    ``estimate`` is the robot's own pose estimate, ``odometry`` the wheels' reading, both
    (x, y, theta); ``drive`` and ``turn`` the motor command in force while the frame was sensed;
    ``ranges`` the scan as float32 bytes, empty when the run did not store its scans.
    """

    t: float
    estimate: tuple[float, float, float]
    odometry: tuple[float, float, float]
    drive: float
    turn: float
    ranges: bytes
