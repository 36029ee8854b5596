"""The schema: ORM models that navigate, the indexes people's queries need, the readable views."""

from __future__ import annotations

from pathlib import Path

from sqlalchemy import inspect, select
from sqlalchemy.orm import Session, configure_mappers

from kb.ontology import (
    Action,
    Behaviour,
    Concept,
    Constraint,
    Context,
    ControlLaw,
    Description,
    Plan,
    PlanStatus,
    PlanStep,
    Run,
    Shape,
    SituatedView,
    Tracker,
)
from kb.schema import (
    TABLES,
    VIEWS,
    ActionRow,
    Base,
    PlanRow,
    RunRow,
    ShapeRow,
    view_ddl,
)
from kb.store import KnowledgeBase


def test_models_configure_and_print() -> None:
    configure_mappers()
    assert set(TABLES) == set(Base.metadata.tables)
    assert repr(RunRow(id=1, source="push", seed=2)) == "RunRow(id=1, source='push', seed=2)"
    assert set(VIEWS) == {
        "v_trackers",
        "v_percepts",
        "v_concepts",
        "v_actions",
        "v_pushability",
        "v_plan_trace",
    }
    assert set(view_ddl("postgresql")) == set(VIEWS)


def test_orm_navigates_what_the_store_wrote(tmp_path: Path) -> None:
    with KnowledgeBase.open(f"sqlite:///{tmp_path / 'kb.db'}") as kb:
        run = kb.begin_run(Run("recycle-bin"))
        kb.assert_trackers(run, [Tracker(1, 0.0), Tracker(2, 0.0)])
        view = SituatedView(2, 0.5, (1.0, 1.0), 0.0, (4, 5), (1.0,) * 4 + (1.0, 2.0))
        (shape_id,) = kb.assert_shapes(run, [Shape(2, (view,), 0.01)])
        kb.assert_concepts([Concept("shape", shape_id)])
        action = Action(
            Description("dist", Behaviour.UP, 0.2),
            Context((Constraint("angle", ">=", 40.0),)),
            ControlLaw(-0.2, 0.0),
        )
        kb.assert_actions([action], run_id=run)
        kb.assert_plan(
            Plan("g", PlanStatus.SOLVED, (PlanStep("goal", "g"), PlanStep("action", "a", parent=0)))
        )
        with Session(kb.engine) as session:
            stored = session.get(RunRow, run)
            assert [t.number for t in stored.trackers] == [1, 2]
            shape = session.scalars(select(ShapeRow)).one()
            assert (shape.tracker.number, [v.support for v in shape.views]) == (2, [[4, 5]])
            assert shape.memberships == []
            row = session.scalars(select(ActionRow)).one()
            assert [(c.percept, c.op, c.value) for c in row.constraints] == [("angle", ">=", 40.0)]
            assert row.description == "dist(tau) up, delta > 0.2"
            plan = session.scalars(select(PlanRow)).one()
            assert [(s.position, s.parent, s.kind) for s in plan.steps] == [
                (0, None, "goal"),
                (1, 0, "action"),
            ]


def test_indexes_serve_the_common_queries(tmp_path: Path) -> None:
    with KnowledgeBase.open(f"sqlite:///{tmp_path / 'kb.db'}") as kb:
        found = inspect(kb.engine)
        names = {
            t: {tuple(i["column_names"]) for i in found.get_indexes(t)}
            for t in ("percepts", "actions", "plan_steps")
        }
        assert ("run_id", "tracker_id", "name", "t") in names["percepts"]
        assert ("percept",) in names["actions"]
        assert ("plan_id", "parent", "order") in names["plan_steps"]
        with kb.engine.connect() as conn:
            plan = conn.exec_driver_sql(
                "EXPLAIN QUERY PLAN SELECT t, value FROM percepts "
                "WHERE run_id = 1 AND tracker_id = 3 AND name = 'dist' ORDER BY t"
            ).all()
        detail = " ".join(str(row[-1]) for row in plan)
        assert "USING INDEX ix_percepts_series" in detail and "TEMP B-TREE" not in detail
        assert set(VIEWS) <= set(found.get_view_names())
