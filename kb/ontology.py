"""The ontology's vocabulary <Tra, Per, Con, Act>, goals and plans, as plain frozen dataclasses.

The little behaviour that belongs to the data lives here: a constraint holds or not, a context
lists what it lacks, a goal measures how far a percept is from it, and each prints in the paper's
notation. Everything is in the room frame: metres, radians; percept ``angle`` is a bearing in
degrees (90 = straight ahead; on the default laser, the beam index), as the paper uses it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from types import MappingProxyType
from typing import Literal

from kb import rules
from kb.errors import RecordError
from kb.rules import ref_id

Point = tuple[float, float]
PerceptValue = float | tuple[float, ...]

ROBOT = None
"""The subject of the robot's own percepts (rho): ``Percept(subject=ROBOT, ...)``."""

Subject = Literal["robot", "tracker"]
"""Whose percept it is: the robot rho's own, or a tracker tau's."""


@dataclass(frozen=True)
class PerceptKind:
    """One perceptual function f of Per: its name, the form of its value, its unit and subjects.

    A scalar kind's value is a float; a vector kind's a tuple: of beam indices when ``indices``
    (``supp``), else a point (x, y) of the room frame. The store lays out and reads back each
    kind by these fields alone, so adding a percept is one entry of ``PERCEPT_KINDS``.
    """

    name: str
    vector: bool
    unit: str
    subjects: frozenset[Subject]
    indices: bool = False

    def __post_init__(self) -> None:
        if not self.subjects or not self.subjects <= {"robot", "tracker"}:
            raise RecordError(
                f"a percept kind's subjects must be 'robot' and/or 'tracker', actual value: "
                f"{sorted(self.subjects)!r} for {self.name!r}"
            )
        if self.indices and not self.vector:
            raise RecordError(
                f"a percept kind of beam indices must be a vector, actual value: {self.name!r}"
            )

    def of(self, subject: int | None) -> bool:
        """Whether the subject (a tracker id, or ``ROBOT``) is one this percept is of."""
        return ("robot" if subject is None else "tracker") in self.subjects


_ROBOT_AND_TRACKER: frozenset[Subject] = frozenset(("robot", "tracker"))
_TRACKER: frozenset[Subject] = frozenset(("tracker",))

PERCEPT_KINDS: Mapping[str, PerceptKind] = MappingProxyType(
    {
        kind.name: kind
        for kind in (
            PerceptKind("supp", vector=True, unit="beam index", subjects=_TRACKER, indices=True),
            PerceptKind("angle", vector=False, unit="deg", subjects=_TRACKER),
            PerceptKind("dist", vector=False, unit="m", subjects=_TRACKER),
            PerceptKind("loc", vector=True, unit="m", subjects=_ROBOT_AND_TRACKER),
            PerceptKind("head", vector=False, unit="rad", subjects=_ROBOT_AND_TRACKER),
        )
    }
)
"""The perceptual functions Per, by name: support, angle and dist of a tracker (Eq 6, 7), and loc
and head of the robot and of an object (Eq 14). ``angle`` is in beam-index degrees."""

PERCEPT_NAMES: tuple[str, ...] = tuple(PERCEPT_KINDS)
SCALAR_PERCEPTS: tuple[str, ...] = tuple(k.name for k in PERCEPT_KINDS.values() if not k.vector)
VECTOR_PERCEPTS: tuple[str, ...] = tuple(k.name for k in PERCEPT_KINDS.values() if k.vector)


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

    def __post_init__(self) -> None:
        # The support's bound (the run's beam count) and the tracker (a foreign id) are the
        # store's to check.
        # Built on the per-tick path: one test of the common case (plain finite floats), the
        # checks that name the culprit only when it fails.
        t, center, r = self.t, self.center, self.radius
        if (
            t.__class__ is float
            and r.__class__ is float
            and len(center) == 2
            and center[0].__class__ is float
            and center[1].__class__ is float
            and t - t + center[0] - center[0] + center[1] - center[1] == 0.0
            and 0.0 <= r < math.inf
        ):
            rules.all_finite(self.points, "a snapshot's points")
            return
        rules.finite(t, "a snapshot's time")
        for c in center:
            rules.finite(c, "a snapshot's center")
        rules.non_negative(r, "a snapshot's radius")
        rules.all_finite(self.points, "a snapshot's points")


@dataclass(frozen=True)
class Tracker:
    """A tracker tau: the process that follows one cluster over time, and the symbol for it."""

    id: int
    started: float
    ended: float | None = None
    end_reason: EndReason | None = None

    def __post_init__(self) -> None:
        rules.integer(self.id, "a tracker's id")
        rules.finite(self.started, "a tracker's start")
        if self.ended is not None:
            rules.finite(self.ended, "a tracker's end")
            if self.ended < self.started:
                raise RecordError(
                    f"a tracker cannot end before it starts, actual values: "
                    f"started={self.started}, ended={self.ended}"
                )
        if self.end_reason is not None:
            if str(self.end_reason) not in set(EndReason):
                raise RecordError(
                    f"a tracker's end reason must be one of {[str(r) for r in EndReason]}, "
                    f"actual value: {self.end_reason!r}"
                )
            if self.ended is None:
                raise RecordError(
                    f"a tracker has an end reason only once it has ended, actual value: "
                    f"{str(self.end_reason)!r}"
                )
            object.__setattr__(self, "end_reason", EndReason(self.end_reason))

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

    def __post_init__(self) -> None:
        # The support indexes the view's own scan; the store checks it with the record's name.
        rules.finite(self.t, "a view's time")
        for c in self.loc:
            rules.finite(c, "a view's loc")
        rules.finite(self.head, "a view's head")
        rules.all_finite(self.ranges, "a situated view's ranges")


@dataclass(frozen=True)
class Shape:
    """A shape percept: a set of situated views of one tracker, made consistent (Eq 11).

    ``inconsistency`` is mu(A) after optimisation; ``id`` is None until stored.
    """

    tracker: int
    views: tuple[SituatedView, ...]
    inconsistency: float
    id: int | None = None

    def __post_init__(self) -> None:
        rules.integer(self.tracker, "a tracker's id")
        rules.non_negative(self.inconsistency, "a shape's inconsistency")
        for view in self.views:
            if view.tracker != self.tracker:
                raise RecordError(
                    f"a shape's views must be of its own tracker {self.tracker}, actual value: "
                    f"tracker {view.tracker} at t={view.t}"
                )


@dataclass(frozen=True)
class Concept:
    """A concept sigma_f[q'] (Eq 10): the percepts within ``eta`` of a prototype percept.

    ``prototype`` is the prototype shape, in memory, or its database id once stored; the store
    resolves a ``Shape`` to its id when the concept is asserted.
    """

    percept: str
    prototype: int | Shape
    eta: float = 0.02
    id: int | None = None
    rho: float | None = None
    """The bound on the inconsistency ratio of a member to the prototype (the cross part of d
    over the two shapes' own inconsistency, ``grounding.shapes.concepts.inconsistency_ratio``);
    None: Eq 10's eta alone."""

    def __post_init__(self) -> None:
        rules.name(self.percept, "a concept's percept")
        rules.reference(self.prototype, Shape, "a concept's prototype")
        rules.finite(self.eta, "a concept's eta")
        if self.eta <= 0:
            raise RecordError(f"a concept's eta must be positive, actual value: {self.eta}")
        if self.rho is not None:
            rules.finite(self.rho, "a concept's rho")
            if self.rho <= 0:
                raise RecordError(f"a concept's rho must be positive, actual value: {self.rho}")

    @property
    def prototype_id(self) -> int | None:
        """The prototype's database id; None for a prototype shape not stored yet."""
        return ref_id(self.prototype)


@dataclass(frozen=True)
class Membership:
    """A shape's membership of a concept, with the distance d(shape, prototype) (Eq 13).

    ``shape`` and ``concept`` are records in memory or their database ids.
    """

    shape: int | Shape
    concept: int | Concept
    distance: float

    def __post_init__(self) -> None:
        rules.reference(self.shape, Shape, "a membership's shape")
        rules.reference(self.concept, Concept, "a membership's concept")
        rules.non_negative(self.distance, "a membership's distance")


@dataclass(frozen=True)
class Label:
    """A name the experimenter gives a concept (``recycle-bin``): the concept or its id.

    ``source`` says who named it: ``experimenter`` (a person, ``ontogeny label``) or ``truth``
    (an experiment naming concepts from the simulator's truth, as the paper's experimenter does).
    """

    name: str
    concept: int | Concept
    source: str = "experimenter"

    def __post_init__(self) -> None:
        rules.name(self.name, "a label's name")
        rules.reference(self.concept, Concept, "a label's concept")
        if self.source not in LABEL_SOURCES:
            raise RecordError(
                f"a label's source must be one of {', '.join(LABEL_SOURCES)}, actual value: "
                f"{self.source!r} for label {self.name!r}"
            )


LABEL_SOURCES = ("experimenter", "truth")
"""Who names a concept: a person (``ontogeny label``), or an experiment from the simulator's truth."""


@dataclass(frozen=True)
class Place:
    """A named point of the room frame (``center``)."""

    name: str
    x: float
    y: float

    def __post_init__(self) -> None:
        rules.name(self.name, "a place's name")
        rules.finite(self.x, "a place's x")
        rules.finite(self.y, "a place's y")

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
        if str(self.behaviour) not in set(Behaviour):
            raise RecordError(
                f"a description's behaviour must be one of {[str(b) for b in Behaviour]}, "
                f"actual value: {self.behaviour!r}"
            )
        object.__setattr__(self, "behaviour", Behaviour(self.behaviour))
        kind = PERCEPT_KINDS.get(self.percept)
        if kind is None or "tracker" not in kind.subjects:  # D is on a percept of tau
            raise RecordError(
                f"a description's percept must be a percept of a tracker, one of "
                f"{tuple(n for n, k in PERCEPT_KINDS.items() if 'tracker' in k.subjects)}, "
                f"actual value: {self.percept!r}"
            )
        if (self.behaviour is Behaviour.DIR) != (self.direction is not None):
            raise RecordError(
                f"a description has a direction exactly when its behaviour is dir, "
                f"actual values: behaviour={self.behaviour}, direction={self.direction!r}"
            )
        if self.direction is not None:
            along = PERCEPT_KINDS.get(self.direction)
            if along is None or "robot" not in along.subjects:  # dir[f_k(rho)]
                raise RecordError(
                    f"a description's direction must be a percept of the robot, one of "
                    f"{tuple(n for n, k in PERCEPT_KINDS.items() if 'robot' in k.subjects)}, "
                    f"actual value: {self.direction!r}"
                )
        rules.finite(self.epsilon, "a description's epsilon")
        if self.epsilon_prime is not None:
            rules.finite(self.epsilon_prime, "a description's epsilon'")

    def effect(self, delta: PerceptValue, direction: tuple[float, ...] | None = None) -> bool:
        """q_b(delta): did a change delta of the percept show this behaviour?"""
        if self.behaviour is Behaviour.UP:
            return float(delta) > self.epsilon  # type: ignore[arg-type]
        if self.behaviour is Behaviour.DOWN:
            return -float(delta) > self.epsilon  # type: ignore[arg-type]
        d = tuple(delta)  # type: ignore[arg-type]
        if direction is None:
            raise RecordError(
                f"dir[{self.direction}] needs the value of {self.direction}, actual value: None"
            )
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
            raise RecordError(
                f"a constraint's operator must be one of {OPERATORS}, actual value: {self.op!r}"
            )
        rules.finite(self.value, "a constraint's value")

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

    def __post_init__(self) -> None:
        rules.finite(self.drive, "a control law's drive")
        rules.finite(self.turn, "a control law's turn")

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
    hand_made: bool = False
    """Written by hand, not learned: its figures were never measured and U prints as ``n/a``."""

    def __post_init__(self) -> None:
        for name in ("precision", "recall", "repeatability"):
            rules.finite(getattr(self, name), f"an action's {name}")

    @property
    def utility(self) -> float:
        """U = (precision * recall * repeatability) ** (1/3)."""
        return (self.precision * self.recall * self.repeatability) ** (1.0 / 3.0)

    @property
    def utility_text(self) -> str:
        """U as printed: ``n/a`` for a hand-made action (nothing was measured), else two decimals.

        >>> Action(Description("angle", Behaviour.UP, 12.0), Context(), ControlLaw(0.0, -0.4),
        ...        hand_made=True).utility_text
        'n/a'
        """
        return "n/a" if self.hand_made else f"{self.utility:.2f}"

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

    def __post_init__(self) -> None:
        # Its parent and order are checked by the store, which names the plan they are in.
        rules.name(self.kind, "a step's kind")
        for when, what in ((self.t_start, "a step's start"), (self.t_end, "a step's end")):
            if when is not None:
                rules.finite(when, what)


@dataclass(frozen=True)
class Plan:
    """A plan for a goal, with its explanation trace and how it ended."""

    goal: str
    status: PlanStatus
    steps: tuple[PlanStep, ...] = ()
    reason: str = ""
    id: int | None = None

    def __post_init__(self) -> None:
        if str(self.status) not in set(PlanStatus):
            raise RecordError(
                f"a plan's status must be one of {[str(s) for s in PlanStatus]}, "
                f"actual value: {self.status!r}"
            )
        object.__setattr__(self, "status", PlanStatus(self.status))


# --- Runs and the raw trace -----------------------------------------------------------------


@dataclass(frozen=True)
class Run:
    """One session of experience: a scenario (or log) run with a seed for a duration."""

    source: str  # scenario name or log path
    seed: int | None = None
    params: Mapping[str, object] = field(default_factory=dict)
    id: int | None = None

    def __post_init__(self) -> None:
        # The params' JSON form (no NaN) is the store's codec to check.
        if not self.source:
            raise RecordError(f"a run's source must not be empty, actual value: {self.source!r}")
        beams = self.params.get("n_beams")
        if beams is not None and (
            isinstance(beams, bool) or not isinstance(beams, int) or beams < 1
        ):
            raise RecordError(
                f"a run's n_beams must be a positive integer, actual value: {beams!r}"
            )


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

    def __post_init__(self) -> None:
        rules.finite(self.t, "a frame's time")
        for v in self.estimate:
            rules.finite(v, "a frame's estimate")
        for v in self.odometry:
            rules.finite(v, "a frame's odometry")
        rules.finite(self.drive, "a frame's drive")
        rules.finite(self.turn, "a frame's turn")
        if isinstance(self.ranges, bytes | bytearray | memoryview) and len(self.ranges) % 4:
            raise RecordError(
                f"a frame's ranges must be float32 bytes, actual length: {len(self.ranges)}"
            )
