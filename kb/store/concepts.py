"""Shapes, concepts, memberships, labels and places."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from sqlalchemy import (
    delete,
    insert,
    select,
)

from kb.errors import KnowledgeBaseError, UnknownNameError
from kb.ontology import (
    Concept,
    Label,
    Membership,
    Place,
    Shape,
    SituatedView,
)
from kb.schema import (
    ConceptRow,
    LabelRow,
    MembershipRow,
    PlaceRow,
    ShapeRow,
    SituatedViewRow,
    TrackerRow,
)
from kb.store.codecs import (
    _Beams,
    _blob,
    _did_you_mean,
    _finite,
    _indices,
    _tracker_number,
)
from kb.store.runs import Runs


class Concepts(Runs):
    """Shapes with their views, the concepts over them, and the names given to them."""

    def assert_shapes(self, run_id: int, shapes: Iterable[Shape]) -> tuple[int, ...]:
        """Insert shapes with their situated views; return their ids. ``tracker`` is the run's number."""
        keys = self._tracker_keys(run_id)
        ids = []
        with self._writing("the shapes") as conn:
            for index, shape in enumerate(shapes):
                record = f"shape {index} of the batch (tracker {shape.tracker!r})"
                number = _tracker_number(shape.tracker, record)
                key = keys.get(number)
                if key is None:
                    raise self._unknown_tracker(run_id, index, record, number)
                mu = _finite(shape.inconsistency, "a shape's inconsistency", record)
                if mu < 0:
                    raise KnowledgeBaseError(
                        f"a shape's inconsistency must not be negative, actual value: {mu} in {record}"
                    )
                shape_id = int(
                    conn.execute(
                        insert(ShapeRow.__table__), {"tracker_id": key, "inconsistency": mu}
                    ).inserted_primary_key[0]
                )
                views = []
                for view in shape.views:
                    if _tracker_number(view.tracker, f"a view of {record}") != number:
                        raise KnowledgeBaseError(
                            f"a shape's views must be of its own tracker, actual value: tracker {view.tracker} in {record}"
                        )
                    ranges = np.asarray(view.ranges, dtype=np.float64)
                    # A view's support indexes its own scan.
                    view_beams = (
                        _Beams(len(ranges), f"the view's scan has {len(ranges)} beams")
                        if len(ranges)
                        else self._beam_bound(run_id)
                    )
                    if not np.isfinite(ranges).all():
                        raise KnowledgeBaseError(
                            f"a situated view's ranges must be finite, in {record} at t={view.t}"
                        )
                    views.append(
                        {
                            "shape_id": shape_id,
                            "tracker_id": key,
                            "t": _finite(view.t, "a view's time", record),
                            "x": _finite(view.loc[0], "a view's loc", record),
                            "y": _finite(view.loc[1], "a view's loc", record),
                            "head": _finite(view.head, "a view's head", record),
                            "support": _indices(
                                view.support, "a view's support", record, view_beams
                            ),
                            "ranges": _blob(ranges),
                        }
                    )
                if views:
                    conn.execute(insert(SituatedViewRow.__table__), views)
                ids.append(shape_id)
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
        """Insert concepts (their prototypes must be stored shapes); return their ids."""
        ids = []
        with self._writing("the concepts") as conn:
            for index, concept in enumerate(concepts):
                record = f"concept {index} of the batch ({concept.percept}, prototype {concept.prototype})"
                eta = _finite(concept.eta, "a concept's eta", record)
                if eta <= 0:
                    raise KnowledgeBaseError(
                        f"a concept's eta must be positive, actual value: {eta} in {record}"
                    )
                if conn.scalar(select(ShapeRow.id).where(ShapeRow.id == concept.prototype)) is None:
                    raise KnowledgeBaseError(
                        f"a concept's prototype must be a stored shape, actual value: {concept.prototype} in {record}"
                    )
                row = {"percept": concept.percept, "prototype_id": concept.prototype, "eta": eta}
                if concept.id is not None:
                    row["id"] = concept.id
                ids.append(
                    int(conn.execute(insert(ConceptRow.__table__), row).inserted_primary_key[0])
                )
        return tuple(ids)

    def concepts(self) -> tuple[Concept, ...]:
        """Every concept, by id."""
        c = ConceptRow
        with self._engine.connect() as conn:
            rows = conn.execute(select(c.percept, c.prototype_id, c.eta, c.id).order_by(c.id))
            return tuple(Concept(p, proto, eta, id=cid) for p, proto, eta, cid in rows)

    def assert_memberships(self, memberships: Iterable[Membership]) -> None:
        """Insert memberships (or update the distance of a known shape-concept pair)."""
        m = MembershipRow.__table__
        with self._writing("the memberships") as conn:
            for index, ms in enumerate(memberships):
                record = (
                    f"membership {index} of the batch (shape {ms.shape} in concept {ms.concept})"
                )
                distance = _finite(ms.distance, "a membership's distance", record)
                if distance < 0:
                    raise KnowledgeBaseError(
                        f"a membership's distance must not be negative, actual value: {distance} in {record}"
                    )
                if conn.scalar(select(ShapeRow.id).where(ShapeRow.id == ms.shape)) is None:
                    raise KnowledgeBaseError(
                        f"a membership's shape must be stored, actual value: {ms.shape} in {record}"
                    )
                if conn.scalar(select(ConceptRow.id).where(ConceptRow.id == ms.concept)) is None:
                    raise KnowledgeBaseError(
                        f"a membership's concept must be stored, actual value: {ms.concept} in {record}"
                    )
                conn.execute(
                    delete(m).where(m.c.shape_id == ms.shape, m.c.concept_id == ms.concept)
                )
                conn.execute(
                    insert(m),
                    {"shape_id": ms.shape, "concept_id": ms.concept, "distance": distance},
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
        """Give concepts names; naming a name again moves it to the new concept."""
        table = LabelRow.__table__
        with self._writing("the labels") as conn:
            for label in labels:
                if not label.name or not label.name.strip():
                    raise KnowledgeBaseError(
                        f"a label's name must not be empty, actual value: {label.name!r}"
                    )
                if conn.scalar(select(ConceptRow.id).where(ConceptRow.id == label.concept)) is None:
                    raise KnowledgeBaseError(
                        f"a label must name a stored concept, actual value: concept {label.concept} for label {label.name!r}"
                    )
                conn.execute(delete(table).where(table.c.name == label.name))
                conn.execute(insert(table), {"name": label.name, "concept_id": label.concept})

    def labels(self) -> tuple[Label, ...]:
        """Every label, by name."""
        with self._engine.connect() as conn:
            rows = conn.execute(select(LabelRow.name, LabelRow.concept_id).order_by(LabelRow.name))
            return tuple(Label(name, concept) for name, concept in rows)

    def label(self, name: str) -> Label:
        """The label ``name``; ``UnknownNameError`` (with a suggestion) if there is none."""
        labels = {label.name: label for label in self.labels()}
        if name not in labels:
            raise UnknownNameError(f"no concept is labelled {name}{_did_you_mean(name, labels)}")
        return labels[name]

    def assert_places(self, places: Iterable[Place]) -> None:
        """Name points of the room; naming a name again moves it."""
        table = PlaceRow.__table__
        with self._writing("the places") as conn:
            for place in places:
                record = f"place {place.name!r}"
                if not place.name or not place.name.strip():
                    raise KnowledgeBaseError(
                        f"a place's name must not be empty, actual value: {place.name!r}"
                    )
                x = _finite(place.x, "a place's x", record)
                y = _finite(place.y, "a place's y", record)
                conn.execute(delete(table).where(table.c.name == place.name))
                conn.execute(insert(table), {"name": place.name, "x": x, "y": y})

    def places(self) -> tuple[Place, ...]:
        """Every place, by name."""
        with self._engine.connect() as conn:
            rows = conn.execute(
                select(PlaceRow.name, PlaceRow.x, PlaceRow.y).order_by(PlaceRow.name)
            )
            return tuple(Place(name, x, y) for name, x, y in rows)

    def place(self, name: str) -> Place:
        """The place ``name``; ``UnknownNameError`` (with a suggestion) if there is none."""
        places = {place.name: place for place in self.places()}
        if name not in places:
            raise UnknownNameError(f"no place is called {name}{_did_you_mean(name, places)}")
        return places[name]
