"""Shapes, concepts, memberships, labels and places."""

from __future__ import annotations

from collections.abc import Iterable
from contextlib import suppress
from typing import Any, TypeVar

import numpy as np
from sqlalchemy import Connection, delete, insert, select

from kb.errors import KnowledgeBaseError, UnknownNameError
from kb.ontology import Concept, Label, Membership, Place, Shape, SituatedView, ref_id
from kb.schema import (
    ConceptRow,
    LabelRow,
    MembershipRow,
    PlaceRow,
    ShapeRow,
    SituatedViewRow,
    TrackerRow,
)
from kb.store.codecs import _Beams, _blob, _did_you_mean, _indices
from kb.store.runs import Runs


class Concepts(Runs):
    """Shapes with their views, the concepts over them, and the names given to them."""

    def assert_shapes(self, run_id: int, shapes: Iterable[Shape]) -> tuple[int, ...]:
        """Insert shapes with their situated views; return their ids. ``tracker`` is the run's number.

        The store checks what only it knows: the tracker exists in the run, and each view's
        support indexes its scan (or the run's beams). Concepts and memberships asserted later
        may name these shapes as objects: the store remembers the id it gave each one.
        """
        keys = self._tracker_keys(run_id)
        ids = []
        stored: dict[Shape, int] = {}
        with self._writing("the shapes") as conn:
            for index, shape in enumerate(shapes):
                record = f"shape {index} of the batch (tracker {shape.tracker!r})"
                number = int(shape.tracker)
                key = keys.get(number)
                if key is None:
                    raise self._unknown_tracker(run_id, index, record, number)
                shape_id = int(
                    conn.execute(
                        insert(ShapeRow.__table__),
                        {"tracker_id": key, "inconsistency": float(shape.inconsistency)},
                    ).inserted_primary_key[0]
                )
                views = []
                for view in shape.views:
                    ranges = np.asarray(view.ranges, dtype=np.float64)
                    # A view's support indexes its own scan.
                    view_beams = (
                        _Beams(len(ranges), f"the view's scan has {len(ranges)} beams")
                        if len(ranges)
                        else self._beam_bound(run_id)
                    )
                    views.append(
                        {
                            "shape_id": shape_id,
                            "tracker_id": key,
                            "t": float(view.t),
                            "x": float(view.loc[0]),
                            "y": float(view.loc[1]),
                            "head": float(view.head),
                            "support": _indices(
                                view.support, "a view's support", record, view_beams
                            ),
                            "ranges": _blob(ranges),
                        }
                    )
                if views:
                    conn.execute(insert(SituatedViewRow.__table__), views)
                ids.append(shape_id)
                _remember(stored, shape, shape_id)
        self._shape_ids.update(stored)
        return tuple(ids)

    def shapes(self, run_id: int | None = None) -> tuple[Shape, ...]:
        """Stored shapes with their views (``tracker`` as the run's number), by id."""
        query = (
            select(ShapeRow.id, ShapeRow.inconsistency, TrackerRow.number)
            .join(TrackerRow)
            .order_by(ShapeRow.id)
        )
        if run_id is not None:
            query = query.where(TrackerRow.run_id == run_id)
        v = SituatedViewRow
        with self._engine.connect() as conn:
            shapes = conn.execute(query).all()
            views: dict[int, list[SituatedView]] = {shape_id: [] for shape_id, _, _ in shapes}
            numbers = {shape_id: number for shape_id, _, number in shapes}
            view_query = select(v.shape_id, v.t, v.x, v.y, v.head, v.support, v.ranges).order_by(
                v.shape_id, v.t, v.id
            )
            if run_id is not None:
                view_query = view_query.where(v.shape_id.in_(list(views)))
            for shape_id, t, x, y, head, support, ranges in conn.execute(view_query):
                if shape_id in views:
                    views[shape_id].append(
                        SituatedView(
                            numbers[shape_id], t, (x, y), head, tuple(support),
                            tuple(np.frombuffer(ranges, dtype="<f4").astype(np.float64).tolist()),
                        )
                    )  # fmt: skip
        return tuple(
            Shape(number, tuple(views[shape_id]), mu, id=shape_id)
            for shape_id, mu, number in shapes
        )

    def assert_concepts(self, concepts: Iterable[Concept]) -> tuple[int, ...]:
        """Insert concepts; return their ids.

        A prototype may be a ``Shape`` (one this knowledge base stored, or one with its ``id``)
        or a stored shape's id.
        """
        ids = []
        stored: dict[Concept, int] = {}
        with self._writing("the concepts") as conn:
            for index, concept in enumerate(concepts):
                record = f"concept {index} of the batch ({concept.percept}, prototype {_ref(concept.prototype)})"
                prototype = self._shape_id(
                    conn, concept.prototype, "a concept's prototype must be a stored shape", record
                )
                row = {
                    "percept": concept.percept,
                    "prototype_id": prototype,
                    "eta": float(concept.eta),
                    "rho": None if concept.rho is None else float(concept.rho),
                }
                if concept.id is not None:
                    row["id"] = concept.id
                concept_id = int(
                    conn.execute(insert(ConceptRow.__table__), row).inserted_primary_key[0]
                )
                ids.append(concept_id)
                _remember(stored, concept, concept_id)
        self._concept_ids.update(stored)
        return tuple(ids)

    def concepts(self) -> tuple[Concept, ...]:
        """Every concept, by id."""
        c = ConceptRow
        with self._engine.connect() as conn:
            rows = conn.execute(
                select(c.percept, c.prototype_id, c.eta, c.id, c.rho).order_by(c.id)
            )
            return tuple(
                Concept(p, proto, eta, id=cid, rho=rho) for p, proto, eta, cid, rho in rows
            )

    def assert_memberships(self, memberships: Iterable[Membership]) -> None:
        """Insert memberships (or update the distance of a known shape-concept pair).

        Shapes and concepts may be records (stored by this knowledge base, or with their ``id``)
        or ids.
        """
        m = MembershipRow.__table__
        with self._writing("the memberships") as conn:
            for index, ms in enumerate(memberships):
                record = f"membership {index} of the batch (shape {_ref(ms.shape)} in concept {_ref(ms.concept)})"
                shape = self._shape_id(
                    conn, ms.shape, "a membership's shape must be stored", record
                )
                concept = self._concept_id(
                    conn, ms.concept, "a membership's concept must be stored", record
                )
                conn.execute(delete(m).where(m.c.shape_id == shape, m.c.concept_id == concept))
                conn.execute(
                    insert(m),
                    {"shape_id": shape, "concept_id": concept, "distance": float(ms.distance)},
                )

    def memberships(self, concept: int | None = None) -> tuple[Membership, ...]:
        """Memberships by concept and distance, or one concept's."""
        m = MembershipRow
        query = select(m.shape_id, m.concept_id, m.distance).order_by(
            m.concept_id, m.distance, m.shape_id
        )
        if concept is not None:
            query = query.where(m.concept_id == concept)
        with self._engine.connect() as conn:
            return tuple(Membership(s, c, d) for s, c, d in conn.execute(query))

    def assert_labels(self, labels: Iterable[Label]) -> None:
        """Give concepts (records or ids) names; naming a name again moves it to the new concept."""
        table = LabelRow.__table__
        with self._writing("the labels") as conn:
            for label in labels:
                concept = self._concept_id(
                    conn,
                    label.concept,
                    "a label must name a stored concept",
                    f"label {label.name!r}",
                )
                conn.execute(delete(table).where(table.c.name == label.name))
                conn.execute(
                    insert(table),
                    {"name": label.name, "concept_id": concept, "source": label.source},
                )

    def labels(self) -> tuple[Label, ...]:
        """Every label, by name."""
        with self._engine.connect() as conn:
            rows = conn.execute(
                select(LabelRow.name, LabelRow.concept_id, LabelRow.source).order_by(LabelRow.name)
            )
            return tuple(Label(name, concept, source) for name, concept, source in rows)

    def label(self, name: str) -> Label:
        """The label ``name``; ``UnknownNameError`` (with a suggestion) if there is none."""
        return _named(self.labels(), name, "no concept is labelled")

    def assert_places(self, places: Iterable[Place]) -> None:
        """Name points of the room; naming a name again moves it."""
        table = PlaceRow.__table__
        with self._writing("the places") as conn:
            for place in places:
                conn.execute(delete(table).where(table.c.name == place.name))
                conn.execute(
                    insert(table), {"name": place.name, "x": float(place.x), "y": float(place.y)}
                )

    def places(self) -> tuple[Place, ...]:
        """Every place, by name."""
        with self._engine.connect() as conn:
            rows = conn.execute(
                select(PlaceRow.name, PlaceRow.x, PlaceRow.y).order_by(PlaceRow.name)
            )
            return tuple(Place(name, x, y) for name, x, y in rows)

    def place(self, name: str) -> Place:
        """The place ``name``; ``UnknownNameError`` (with a suggestion) if there is none."""
        return _named(self.places(), name, "no place is called")

    # -- references ---------------------------------------------------------------------------

    def _shape_id(self, conn: Connection, ref: int | Shape, rule: str, record: str) -> int:
        """The id of the stored shape that ``ref`` (an id or a ``Shape``) names."""
        return self._stored_id(conn, ref, self._shape_ids, ShapeRow.id, rule, record)

    def _concept_id(self, conn: Connection, ref: int | Concept, rule: str, record: str) -> int:
        """The id of the stored concept that ``ref`` (an id or a ``Concept``) names."""
        return self._stored_id(conn, ref, self._concept_ids, ConceptRow.id, rule, record)

    @staticmethod
    def _stored_id(
        conn: Connection,
        ref: object,
        memo: dict[Any, int],
        column: Any,
        rule: str,
        record: str,
    ) -> int:
        """An id as is, a record's own ``id``, or the id this knowledge base stored it with."""
        found = ref_id(ref)
        if found is None:
            found = _recall(memo, ref)
        if found is None:
            raise KnowledgeBaseError(
                f"{rule} (assert it first), actual value: {_ref(ref)} in {record}"
            )
        if conn.scalar(select(column).where(column == found)) is None:
            raise KnowledgeBaseError(f"{rule}, actual value: {found} in {record}")
        return found


_N = TypeVar("_N", Label, Place)


def _named(items: Iterable[_N], name: str, missing: str) -> _N:
    """The item called ``name``; else ``UnknownNameError``: ``missing``, the name, a suggestion."""
    by_name = {item.name: item for item in items}
    if name not in by_name:
        raise UnknownNameError(f"{missing} {name}{_did_you_mean(name, by_name)}")
    return by_name[name]


def _ref(ref: object) -> str:
    """A reference as a message names it: the id, or the record in memory."""
    if isinstance(ref, Shape):
        return f"{ref.id}" if ref.id is not None else f"an unstored shape of tracker {ref.tracker}"
    if isinstance(ref, Concept):
        return f"{ref.id}" if ref.id is not None else f"an unstored {ref.percept} concept"
    return repr(ref)


def _remember(memo: dict[Any, int], record: object, record_id: int) -> None:
    """Remember the id a record was stored with (records that cannot be hashed are not)."""
    with suppress(TypeError):
        memo[record] = record_id


def _recall(memo: dict[Any, int], record: object) -> int | None:
    try:
        return memo.get(record)
    except TypeError:
        return None
