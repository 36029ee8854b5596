"""The knowledge base's tables, as SQLAlchemy 2.0 declarative models, and its readable views.

One table per part of the vocabulary of ``kb.ontology``. Times are seconds of the run, lengths
metres, angles radians except the percept ``angle`` (beam-index degrees, as the paper uses it).

Percepts are stored in long format, one row per value: ``tracker_id`` is the tracker's key (NULL
for the robot rho), ``value`` holds a scalar percept, ``x``/``y`` the point of a ``loc`` percept
and ``supp`` the beam indices of a support percept as a JSON array. Two plain columns for the point
keep ``loc`` queryable in portable SQL (``SELECT t, x, y ...`` on SQLite and PostgreSQL alike) and
cost nothing for the scalar rows; the support, a list of varying length that nobody filters on in
SQL, is JSON text.

Tracker ids in the perception stream are per run (1, 2, ...): a tracker row has its own key ``id``
and the run's number ``number``; every other table refers to the key.
"""

from __future__ import annotations

from collections.abc import Iterable
from datetime import UTC, datetime
from enum import StrEnum
from typing import Any

from sqlalchemy import (
    JSON,
    BigInteger,
    CheckConstraint,
    DateTime,
    Float,
    ForeignKey,
    ForeignKeyConstraint,
    Index,
    Integer,
    LargeBinary,
    String,
    Text,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship

from kb.errors import KnowledgeBaseError
from kb.ontology import OPERATORS, Behaviour, EndReason, PlanStatus

SCHEMA_VERSION = 5
"""The version of this schema; a knowledge base written with another one is refused, never migrated."""

# INTEGER PRIMARY KEY is SQLite's rowid (free); elsewhere a 64-bit key for the long tables.
BigKey = BigInteger().with_variant(Integer, "sqlite")


def one_of(
    column: str, values: type[StrEnum] | Iterable[str], *, name: str, nullable: bool = False
) -> CheckConstraint:
    """A CHECK that ``column`` holds one of ``values`` (an enum's values, in its order).

    The constraints of the enums' columns are generated here from ``kb.ontology``'s enums, so a
    value added to an enum is accepted by every knowledge base created afterwards.
    """
    allowed = [v.value if isinstance(v, StrEnum) else str(v) for v in values]
    for value in allowed:
        if "'" in value:
            raise KnowledgeBaseError(
                f"a CHECK value must not hold a quote, actual value: {value!r}"
            )
    sql = f"{column} IN ({', '.join(repr(v) for v in allowed)})"
    return CheckConstraint(f"{column} IS NULL OR {sql}" if nullable else sql, name=name)


def _now() -> datetime:
    return datetime.now(UTC)


class Base(DeclarativeBase):
    """The declarative base of every table of the knowledge base."""

    type_annotation_map = {dict[str, Any]: JSON, list[Any]: JSON}


class Meta(Base):
    """Facts about the knowledge base itself: ``schema_version`` above all."""

    __tablename__ = "meta"

    key: Mapped[str] = mapped_column(String(64), primary_key=True)
    value: Mapped[str] = mapped_column(Text)

    def __repr__(self) -> str:
        return f"Meta({self.key!r}={self.value!r})"


class RunRow(Base):
    """One session of experience: a scenario or log, run with a seed."""

    __tablename__ = "runs"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    source: Mapped[str] = mapped_column(String(500))
    seed: Mapped[int | None] = mapped_column(BigInteger)
    params: Mapped[dict[str, Any]] = mapped_column(default=dict)
    began: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=_now)
    ended: Mapped[datetime | None] = mapped_column(DateTime(timezone=True))

    trackers: Mapped[list[TrackerRow]] = relationship(
        back_populates="run", cascade="all, delete-orphan", passive_deletes=True
    )
    frames: Mapped[list[FrameRow]] = relationship(
        back_populates="run", cascade="all, delete-orphan", passive_deletes=True
    )

    def __repr__(self) -> str:
        return f"RunRow(id={self.id}, source={self.source!r}, seed={self.seed})"


class FrameRow(Base):
    """One tick of the raw sensorimotor trace (stored on request): pose estimate, odometry, command, scan."""

    __tablename__ = "frames"
    __table_args__ = (UniqueConstraint("run_id", "t"),)

    id: Mapped[int] = mapped_column(BigKey, primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"))
    t: Mapped[float] = mapped_column(Float)
    est_x: Mapped[float] = mapped_column(Float)
    est_y: Mapped[float] = mapped_column(Float)
    est_theta: Mapped[float] = mapped_column(Float)
    odo_x: Mapped[float] = mapped_column(Float)
    odo_y: Mapped[float] = mapped_column(Float)
    odo_theta: Mapped[float] = mapped_column(Float)
    drive: Mapped[float] = mapped_column(Float)
    turn: Mapped[float] = mapped_column(Float)
    ranges: Mapped[bytes] = mapped_column(LargeBinary)  # little-endian float32, one per beam

    run: Mapped[RunRow] = relationship(back_populates="frames")

    def __repr__(self) -> str:
        return f"FrameRow(run_id={self.run_id}, t={self.t}, beams={len(self.ranges) // 4})"


class TrackerRow(Base):
    """A tracker tau of one run: ``number`` is the perceiver's id, ``id`` the knowledge base's key."""

    __tablename__ = "trackers"
    __table_args__ = (
        UniqueConstraint("run_id", "number"),
        one_of("end_reason", EndReason, name="ck_trackers_end_reason", nullable=True),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"))
    number: Mapped[int] = mapped_column(Integer)
    started: Mapped[float] = mapped_column(Float)
    ended: Mapped[float | None] = mapped_column(Float)
    end_reason: Mapped[str | None] = mapped_column(String(16))

    run: Mapped[RunRow] = relationship(back_populates="trackers")
    shapes: Mapped[list[ShapeRow]] = relationship(back_populates="tracker")

    def __repr__(self) -> str:
        return (
            f"TrackerRow(id={self.id}, run_id={self.run_id}, number={self.number}, "
            f"started={self.started}, ended={self.ended}, end_reason={self.end_reason!r})"
        )


class SnapshotRow(Base):
    """A cluster of dynamic readings at one time with its enclosing circle."""

    __tablename__ = "snapshots"
    __table_args__ = (
        Index("ix_snapshots_tracker_t", "tracker_id", "t"),
        Index("ix_snapshots_run_t", "run_id", "t"),
    )

    id: Mapped[int] = mapped_column(BigKey, primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"))
    tracker_id: Mapped[int | None] = mapped_column(ForeignKey("trackers.id", ondelete="CASCADE"))
    t: Mapped[float] = mapped_column(Float)
    cx: Mapped[float] = mapped_column(Float)
    cy: Mapped[float] = mapped_column(Float)
    radius: Mapped[float] = mapped_column(Float)
    support: Mapped[list[Any]] = mapped_column()
    points: Mapped[list[Any]] = mapped_column()

    def __repr__(self) -> str:
        return (
            f"SnapshotRow(id={self.id}, tracker_id={self.tracker_id}, t={self.t}, "
            f"center=({self.cx}, {self.cy}), radius={self.radius})"
        )


class PerceptRow(Base):
    """One value f_t(tau) in long format; ``tracker_id`` NULL is the robot rho."""

    __tablename__ = "percepts"
    __table_args__ = (
        # A tracker's (or rho's) series of one percept, in time order, straight off the index.
        # No CHECK on name: the store validates every batch, and SQLite's per-row CHECK would
        # cost a third of the bulk insertion rate.
        Index("ix_percepts_series", "run_id", "tracker_id", "name", "t"),
    )

    id: Mapped[int] = mapped_column(BigKey, primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id", ondelete="CASCADE"))
    tracker_id: Mapped[int | None] = mapped_column(ForeignKey("trackers.id", ondelete="CASCADE"))
    t: Mapped[float] = mapped_column(Float)
    name: Mapped[str] = mapped_column(String(16))
    value: Mapped[float | None] = mapped_column(Float)
    x: Mapped[float | None] = mapped_column(Float)
    y: Mapped[float | None] = mapped_column(Float)
    supp: Mapped[str | None] = mapped_column(Text)  # JSON array of beam indices

    def __repr__(self) -> str:
        who = "rho" if self.tracker_id is None else f"tracker {self.tracker_id}"
        return (
            f"PerceptRow({self.name}_{self.t}({who}), value={self.value}, x={self.x}, y={self.y})"
        )


class ShapeRow(Base):
    """A shape percept of one tracker: its consistent situated views and their inconsistency mu."""

    __tablename__ = "shapes"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    tracker_id: Mapped[int] = mapped_column(ForeignKey("trackers.id", ondelete="CASCADE"))
    inconsistency: Mapped[float] = mapped_column(Float)

    tracker: Mapped[TrackerRow] = relationship(back_populates="shapes")
    views: Mapped[list[SituatedViewRow]] = relationship(
        back_populates="shape", cascade="all, delete-orphan", order_by="SituatedViewRow.t"
    )
    memberships: Mapped[list[MembershipRow]] = relationship(back_populates="shape")

    def __repr__(self) -> str:
        return f"ShapeRow(id={self.id}, tracker_id={self.tracker_id}, inconsistency={self.inconsistency})"


class SituatedViewRow(Base):
    """One view of an object (Eq 8): the robot's loc and head, the support and the scan."""

    __tablename__ = "situated_views"
    __table_args__ = (Index("ix_situated_views_shape", "shape_id", "t"),)

    id: Mapped[int] = mapped_column(BigKey, primary_key=True)
    shape_id: Mapped[int] = mapped_column(ForeignKey("shapes.id", ondelete="CASCADE"))
    tracker_id: Mapped[int] = mapped_column(ForeignKey("trackers.id", ondelete="CASCADE"))
    t: Mapped[float] = mapped_column(Float)
    x: Mapped[float] = mapped_column(Float)
    y: Mapped[float] = mapped_column(Float)
    head: Mapped[float] = mapped_column(Float)
    support: Mapped[list[Any]] = mapped_column()
    ranges: Mapped[bytes] = mapped_column(LargeBinary)  # little-endian float32

    shape: Mapped[ShapeRow] = relationship(back_populates="views")

    def __repr__(self) -> str:
        return f"SituatedViewRow(shape_id={self.shape_id}, t={self.t}, loc=({self.x}, {self.y}))"


class ConceptRow(Base):
    """A concept sigma_f[q']: the percepts within ``eta`` of a prototype (a shape, for shape concepts)."""

    __tablename__ = "concepts"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    percept: Mapped[str] = mapped_column(String(32))
    prototype_id: Mapped[int] = mapped_column(ForeignKey("shapes.id"))
    eta: Mapped[float] = mapped_column(Float)
    rho: Mapped[float | None] = mapped_column(Float, nullable=True)

    memberships: Mapped[list[MembershipRow]] = relationship(back_populates="concept")
    labels: Mapped[list[LabelRow]] = relationship(back_populates="concept")

    def __repr__(self) -> str:
        return f"ConceptRow(id={self.id}, percept={self.percept!r}, prototype_id={self.prototype_id}, eta={self.eta})"


class MembershipRow(Base):
    """A shape's membership of a concept, with its distance to the prototype (Eq 13)."""

    __tablename__ = "memberships"
    __table_args__ = (Index("ix_memberships_concept", "concept_id", "distance"),)

    shape_id: Mapped[int] = mapped_column(
        ForeignKey("shapes.id", ondelete="CASCADE"), primary_key=True
    )
    concept_id: Mapped[int] = mapped_column(
        ForeignKey("concepts.id", ondelete="CASCADE"), primary_key=True
    )
    distance: Mapped[float] = mapped_column(Float)

    shape: Mapped[ShapeRow] = relationship(back_populates="memberships")
    concept: Mapped[ConceptRow] = relationship(back_populates="memberships")

    def __repr__(self) -> str:
        return f"MembershipRow(shape_id={self.shape_id}, concept_id={self.concept_id}, distance={self.distance})"


class LabelRow(Base):
    """A name the experimenter gave a concept."""

    __tablename__ = "labels"

    name: Mapped[str] = mapped_column(String(200), primary_key=True)
    concept_id: Mapped[int] = mapped_column(ForeignKey("concepts.id", ondelete="CASCADE"))
    source: Mapped[str] = mapped_column(String(20), default="experimenter")
    """Who named it: ``experimenter`` or ``truth`` (``kb.ontology.LABEL_SOURCES``)."""

    concept: Mapped[ConceptRow] = relationship(back_populates="labels")

    def __repr__(self) -> str:
        return f"LabelRow({self.name!r} -> concept {self.concept_id})"


class PlaceRow(Base):
    """A named point of the room frame."""

    __tablename__ = "places"

    name: Mapped[str] = mapped_column(String(200), primary_key=True)
    x: Mapped[float] = mapped_column(Float)
    y: Mapped[float] = mapped_column(Float)

    def __repr__(self) -> str:
        return f"PlaceRow({self.name!r} at ({self.x}, {self.y}))"


class ActionRow(Base):
    """A learned action alpha = <D, C, H> with its utility figures.

    ``description``, ``context`` and ``control_law`` hold the action's parts as text in the
    paper's notation (``kb.ontology``'s ``__str__``), written with the structured columns so
    that ``v_actions`` reads exactly as the program prints.
    """

    __tablename__ = "actions"
    __table_args__ = (
        Index("ix_actions_percept", "percept"),
        one_of("behaviour", Behaviour, name="ck_actions_behaviour"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    run_id: Mapped[int | None] = mapped_column(ForeignKey("runs.id", ondelete="SET NULL"))
    percept: Mapped[str] = mapped_column(String(32))
    behaviour: Mapped[str] = mapped_column(String(8))
    epsilon: Mapped[float] = mapped_column(Float)
    direction: Mapped[str | None] = mapped_column(String(32))
    epsilon_prime: Mapped[float | None] = mapped_column(Float)
    drive: Mapped[float] = mapped_column(Float)
    turn: Mapped[float] = mapped_column(Float)
    precision: Mapped[float] = mapped_column(Float)
    recall: Mapped[float] = mapped_column(Float)
    repeatability: Mapped[float] = mapped_column(Float)
    utility: Mapped[float] = mapped_column(Float)
    description: Mapped[str] = mapped_column(Text)
    context: Mapped[str] = mapped_column(Text)
    control_law: Mapped[str] = mapped_column(Text)

    constraints: Mapped[list[ConstraintRow]] = relationship(
        back_populates="action", cascade="all, delete-orphan", order_by="ConstraintRow.position"
    )

    def __repr__(self) -> str:
        return f"ActionRow(id={self.id}, {self.description!r}, context={self.context!r})"


class ConstraintRow(Base):
    """One inequality x R c of an action's context."""

    __tablename__ = "constraints"
    __table_args__ = (
        UniqueConstraint("action_id", "position"),
        Index("ix_constraints_percept", "percept"),
        one_of("op", OPERATORS, name="ck_constraints_op"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    action_id: Mapped[int] = mapped_column(ForeignKey("actions.id", ondelete="CASCADE"))
    position: Mapped[int] = mapped_column(Integer)
    percept: Mapped[str] = mapped_column(String(32))
    op: Mapped[str] = mapped_column(String(2))
    value: Mapped[float] = mapped_column(Float)

    action: Mapped[ActionRow] = relationship(back_populates="constraints")

    def __repr__(self) -> str:
        return f"ConstraintRow(action_id={self.action_id}, {self.percept} {self.op} {self.value})"


class PushabilityRow(Base):
    """How reliably the push action moved the objects of one concept (or, until concepts exist,
    of one experimenter's label): ``pushes`` tries in the action's context with its command, of
    which ``moved`` showed its effect (``kb.pushability``). Exactly one of ``concept_id`` and
    ``label`` is set."""

    __tablename__ = "pushability"
    __table_args__ = (
        CheckConstraint("(concept_id IS NULL) <> (label IS NULL)", name="ck_pushability_subject"),
        CheckConstraint(
            "pushes >= 0 AND moved >= 0 AND moved <= pushes", name="ck_pushability_counts"
        ),
        Index("ix_pushability_concept", "concept_id"),
        Index("ix_pushability_label", "label"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    run_id: Mapped[int | None] = mapped_column(ForeignKey("runs.id", ondelete="SET NULL"))
    action_id: Mapped[int | None] = mapped_column(ForeignKey("actions.id", ondelete="SET NULL"))
    concept_id: Mapped[int | None] = mapped_column(ForeignKey("concepts.id", ondelete="CASCADE"))
    label: Mapped[str | None] = mapped_column(String(200))
    source: Mapped[str] = mapped_column(String(32), default="robot")
    pushes: Mapped[int] = mapped_column(Integer)
    moved: Mapped[int] = mapped_column(Integer)

    def __repr__(self) -> str:
        who = f"concept {self.concept_id}" if self.concept_id is not None else repr(self.label)
        return f"PushabilityRow({who}: {self.moved}/{self.pushes} moved)"


class GoalRow(Base):
    """A goal as the user wrote it and its compiled form (percept goals, as JSON)."""

    __tablename__ = "goals"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    text: Mapped[str] = mapped_column(Text)
    compiled: Mapped[list[Any]] = mapped_column()
    created: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=_now)

    plans: Mapped[list[PlanRow]] = relationship(back_populates="goal_row")

    def __repr__(self) -> str:
        return f"GoalRow(id={self.id}, text={self.text!r})"


class PlanRow(Base):
    """A plan for a goal and how it ended (a status, never NULL) with the reason."""

    __tablename__ = "plans"
    __table_args__ = (one_of("status", PlanStatus, name="ck_plans_status"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    goal_id: Mapped[int | None] = mapped_column(ForeignKey("goals.id", ondelete="SET NULL"))
    goal: Mapped[str] = mapped_column(Text)
    status: Mapped[str] = mapped_column(String(16))
    reason: Mapped[str] = mapped_column(Text, default="")
    created: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=_now)

    goal_row: Mapped[GoalRow | None] = relationship(back_populates="plans")
    steps: Mapped[list[PlanStepRow]] = relationship(
        back_populates="plan", cascade="all, delete-orphan", order_by="PlanStepRow.position"
    )

    def __repr__(self) -> str:
        return f"PlanRow(id={self.id}, goal={self.goal!r}, status={self.status!r})"


class PlanStepRow(Base):
    """A node of a plan's explanation trace: a tree by ``parent`` (a position in the same plan)."""

    __tablename__ = "plan_steps"
    __table_args__ = (
        UniqueConstraint("plan_id", "position"),
        ForeignKeyConstraint(
            ["plan_id", "parent"], ["plan_steps.plan_id", "plan_steps.position"], ondelete="CASCADE"
        ),
        # A plan's steps in order: the children of each node by their order among siblings.
        Index("ix_plan_steps_tree", "plan_id", "parent", "order"),
        CheckConstraint('"order" >= 0 AND position >= 0', name="ck_plan_steps_order"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    plan_id: Mapped[int] = mapped_column(ForeignKey("plans.id", ondelete="CASCADE"))
    position: Mapped[int] = mapped_column(Integer)
    parent: Mapped[int | None] = mapped_column(Integer)
    order: Mapped[int] = mapped_column(Integer, default=0)
    kind: Mapped[str] = mapped_column(String(32))
    summary: Mapped[str] = mapped_column(Text)
    data: Mapped[dict[str, Any]] = mapped_column(default=dict)
    t_start: Mapped[float | None] = mapped_column(Float)
    t_end: Mapped[float | None] = mapped_column(Float)

    plan: Mapped[PlanRow] = relationship(back_populates="steps")

    def __repr__(self) -> str:
        return (
            f"PlanStepRow(plan_id={self.plan_id}, position={self.position}, parent={self.parent}, "
            f"kind={self.kind!r}, summary={self.summary!r})"
        )


TABLES: tuple[str, ...] = tuple(Base.metadata.tables)
"""Every table's name, in creation order."""


def view_ddl(dialect: str) -> dict[str, str]:
    """The ``CREATE VIEW`` statements of the readable views, for a dialect name (``sqlite``, ...).

    Only the string aggregate and the zero-padding of the trace's sort path differ by dialect.

    ``v_trackers.lifetime`` is ``ended - started``: NULL while the tracker is alive (its end is
    not known yet; a live tracker's last percept is ``MAX(t)`` of ``v_percepts``).
    ``v_plan_trace.path`` sorts a plan's steps depth first, siblings by ``order``: each level is
    ``order.position``, both zero-padded to 10 digits, which holds every value the store accepts
    (0 <= order, position < 2**31).
    """
    if dialect == "sqlite":
        agg = "group_concat({col}, ', ')"
        pad = "printf('%010d', {col})"
    else:  # PostgreSQL and the standard
        agg = "string_agg({col}, ', ')"
        pad = "lpad(CAST({col} AS VARCHAR(12)), 10, '0')"
    labels = agg.format(col="l.name")
    sources = agg.format(col="l.source")
    return {
        "v_trackers": """
CREATE VIEW v_trackers AS
SELECT t.run_id, t.number AS tracker, t.id AS tracker_id, t.started, t.ended,
       t.end_reason, t.ended - t.started AS lifetime,
       (SELECT COUNT(*) FROM snapshots s WHERE s.tracker_id = t.id) AS snapshots,
       (SELECT COUNT(*) FROM shapes h WHERE h.tracker_id = t.id) AS shapes,
       (SELECT l.name FROM shapes h JOIN memberships m ON m.shape_id = h.id
               JOIN labels l ON l.concept_id = m.concept_id
         WHERE h.tracker_id = t.id ORDER BY m.distance, l.name LIMIT 1) AS label
FROM trackers t""",
        "v_percepts": """
CREATE VIEW v_percepts AS
SELECT p.run_id, tr.number AS tracker, CASE WHEN p.tracker_id IS NULL THEN 'rho'
       ELSE 'tau' || CAST(tr.number AS VARCHAR(12)) END AS subject,
       p.t, p.name, p.value, p.x, p.y, p.supp
FROM percepts p LEFT JOIN trackers tr ON tr.id = p.tracker_id""",
        "v_concepts": f"""
CREATE VIEW v_concepts AS
SELECT c.id AS concept_id, c.percept, c.prototype_id, h.tracker_id AS prototype_tracker_id,
       c.eta, c.rho,
       (SELECT {labels} FROM labels l WHERE l.concept_id = c.id) AS labels,
       (SELECT {sources} FROM labels l WHERE l.concept_id = c.id) AS label_sources,
       (SELECT COUNT(*) FROM memberships m WHERE m.concept_id = c.id) AS members,
       (SELECT MAX(m.distance) FROM memberships m WHERE m.concept_id = c.id) AS max_distance
FROM concepts c LEFT JOIN shapes h ON h.id = c.prototype_id""",
        "v_actions": """
CREATE VIEW v_actions AS
SELECT a.id AS action_id, a.description AS d, a.context AS c, a.control_law AS h,
       a.percept, a.behaviour, a.drive, a.turn, a.precision, a.recall, a.repeatability,
       a.utility, a.run_id
FROM actions a""",
        "v_pushability": """
CREATE VIEW v_pushability AS
SELECT COALESCE(p.label, (SELECT MIN(l.name) FROM labels l WHERE l.concept_id = p.concept_id))
           AS label,
       p.concept_id, SUM(p.pushes) AS pushes, SUM(p.moved) AS moved,
       CASE WHEN SUM(p.pushes) > 0
            THEN CAST(SUM(p.moved) AS DOUBLE PRECISION) / SUM(p.pushes) END AS moved_share,
       p.source
FROM pushability p GROUP BY p.concept_id, p.label, p.source""",
        "v_plan_trace": f"""
CREATE VIEW v_plan_trace AS
WITH RECURSIVE tree(plan_id, position, depth, path) AS (
    SELECT s.plan_id, s.position, 0, {pad.format(col="s." + '"order"')} || '.' || {pad.format(col="s.position")}
    FROM plan_steps s WHERE s.parent IS NULL
    UNION ALL
    SELECT s.plan_id, s.position, tree.depth + 1,
           tree.path || '/' || {pad.format(col="s." + '"order"')} || '.' || {pad.format(col="s.position")}
    FROM plan_steps s JOIN tree ON s.plan_id = tree.plan_id AND s.parent = tree.position
)
SELECT p.id AS plan_id, p.goal, p.status, p.reason, s.position AS step, s.parent,
       tree.depth, s."order", s.kind, s.summary, s.t_start, s.t_end, s.data, tree.path
FROM tree JOIN plan_steps s ON s.plan_id = tree.plan_id AND s.position = tree.position
JOIN plans p ON p.id = s.plan_id""",
    }


VIEWS: tuple[str, ...] = tuple(view_ddl("sqlite"))
"""Every view's name."""
