"""Pushability in the knowledge base: how often the push action moved the objects of a concept.

Beyond the paper (its future work: "predict which objects are not pushable"): each record counts
the tries of the push action (its context held and its command was given) on objects of one
concept, and how many of them moved the object as the action describes. A record names its
subject by concept id, or by a label when concepts are not there yet (the experimenter's name for
the object's kind, in the evaluation: ``source`` says who told it). The planner asks
``pushable(concept)`` and can refuse "place crate at center" with the reason.

The functions take a SQLAlchemy connection; ``kb.store.KnowledgeBase`` exposes them as
``assert_pushability``, ``pushability`` and ``pushable``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from sqlalchemy import Connection, insert, or_, select

from kb.errors import KnowledgeBaseError
from kb.schema import LabelRow, PushabilityRow

MIN_PUSHES = 10
"""Fewer tries than this say nothing about a concept's pushability."""
MIN_SHARE = 0.3
"""A concept the push action moves in fewer of its tries than this is not pushable: in the
evaluation (push episodes, 5 seeds of 30 minutes) the heavy kinds measure 6 and 12 %, the
pushable ones 33 to 79 % (the push action's context still admits off-axis pushes that slide the
object off, which the simulator's truth counts as not moved too)."""


@dataclass(frozen=True)
class Pushability:
    """The push action's record on one subject: a concept id (int) or a label (str).

    >>> Pushability("crate", pushes=20, moved=1).moved_share
    0.05
    """

    subject: int | str
    pushes: int
    moved: int
    source: str = "robot"
    """Who keyed the record: ``robot`` (its own concept), ``truth`` (the experimenter's kind)."""

    @property
    def moved_share(self) -> float | None:
        """moved / pushes (None when there was no push)."""
        return self.moved / self.pushes if self.pushes else None

    def refusal(self, min_pushes: int = MIN_PUSHES, min_share: float = MIN_SHARE) -> str | None:
        """Why a planner should not try to push this subject, or None (unknown counts as pushable).

        >>> Pushability("crate", pushes=31, moved=2).refusal()
        "'crate' is not pushable: the push action moved it in 2 of 31 tries (6 %, below 30 %)"
        >>> Pushability("recycle-bin", pushes=26, moved=20).refusal() is None
        True
        """
        share = self.moved_share
        if share is None or self.pushes < min_pushes or share >= min_share:
            return None
        return (
            f"{self.subject!r} is not pushable: the push action moved it in {self.moved} of "
            f"{self.pushes} tries ({100 * share:.0f} %, below {100 * min_share:.0f} %)"
        )


def _row(index: int, record: Pushability, run_id: int | None, action_id: int | None) -> dict:
    where = f"pushability record {index} of the batch ({record.subject!r})"
    subject = record.subject
    if isinstance(subject, bool) or not isinstance(subject, (int, str)) or subject == "":
        raise KnowledgeBaseError(
            f"a pushability record's subject must be a concept id or a non-empty label, "
            f"actual value: {subject!r} in {where}"
        )
    for name in ("pushes", "moved"):
        value = getattr(record, name)
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise KnowledgeBaseError(
                f"a pushability record's {name} must be a whole number >= 0, actual value: "
                f"{value!r} in {where}"
            )
    if record.moved > record.pushes:
        raise KnowledgeBaseError(
            f"a pushability record cannot have moved more often than it pushed, actual values: "
            f"moved={record.moved}, pushes={record.pushes} in {where}"
        )
    return {
        "run_id": run_id,
        "action_id": action_id,
        "concept_id": subject if isinstance(subject, int) else None,
        "label": subject if isinstance(subject, str) else None,
        "source": str(record.source),
        "pushes": record.pushes,
        "moved": record.moved,
    }


def insert_pushability(
    conn: Connection,
    records: Iterable[Pushability],
    *,
    run_id: int | None = None,
    action_id: int | None = None,
) -> int:
    """Insert the records (all checked first: a bad one inserts none); return how many."""
    rows = [_row(i, r, run_id, action_id) for i, r in enumerate(records)]
    if rows:
        conn.execute(insert(PushabilityRow.__table__), rows)
    return len(rows)


def select_pushability(conn: Connection) -> tuple[Pushability, ...]:
    """Every record, summed per subject and source, by subject."""
    p = PushabilityRow
    totals: dict[tuple[int | str, str], list[int]] = {}
    for concept, name, source, pushes, moved in conn.execute(
        select(p.concept_id, p.label, p.source, p.pushes, p.moved).order_by(p.id)
    ):
        key = (concept if concept is not None else name, source)
        total = totals.setdefault(key, [0, 0])
        total[0] += pushes
        total[1] += moved
    return tuple(
        Pushability(subject, pushes, moved, source)
        for (subject, source), (pushes, moved) in sorted(
            totals.items(), key=lambda item: (str(type(item[0][0])), str(item[0][0]), item[0][1])
        )
    )


def pushable(
    conn: Connection, concept: int | str, source: str | None = None
) -> tuple[int, float | None]:
    """(pushes, moved_share) of a concept (its id, or a label: the label's own records and
    those of the concepts it names); (0, None) when it was never pushed. ``source``: only the
    records of that source (``robot``: the robot's own pushes, keyed by its own recognition;
    ``truth``: keyed by the experimenter's kinds, for evaluation); None: every source."""
    p = PushabilityRow
    if isinstance(concept, bool) or not isinstance(concept, (int, str)):
        raise KnowledgeBaseError(
            f"pushable() takes a concept id or a label, actual value: {concept!r}"
        )
    if source is not None and (not isinstance(source, str) or not source):
        raise KnowledgeBaseError(
            f"pushable()'s source must be a non-empty name or None, actual value: {source!r}"
        )
    if isinstance(concept, int):
        names = list(conn.scalars(select(LabelRow.name).where(LabelRow.concept_id == concept)))
        ids = [concept]
    else:
        names = [concept]
        ids = list(conn.scalars(select(LabelRow.concept_id).where(LabelRow.name == concept)))
    query = select(p.pushes, p.moved).where(or_(p.concept_id.in_(ids), p.label.in_(names)))
    if source is not None:
        query = query.where(p.source == source)
    pushes = moved = 0
    for n, m in conn.execute(query):
        pushes += n
        moved += m
    return pushes, (moved / pushes if pushes else None)
