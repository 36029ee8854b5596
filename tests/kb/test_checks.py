"""The schema's CHECK constraints are generated from the ontology's enums."""

from __future__ import annotations

from enum import StrEnum

import pytest
from sqlalchemy import Column, MetaData, String, Table, create_engine, insert
from sqlalchemy.exc import IntegrityError

from kb.errors import KnowledgeBaseError
from kb.ontology import OPERATORS, Behaviour, EndReason, PlanStatus
from kb.schema import ActionRow, PlanRow, TrackerRow, one_of


def _check(table: object, name: str) -> str:
    (found,) = [c for c in table.__table__.constraints if c.name == name]  # type: ignore[attr-defined]
    return str(found.sqltext)


def test_check_constraints_list_the_enums_values() -> None:
    assert _check(PlanRow, "ck_plans_status") == (
        "status IN (" + ", ".join(f"'{s.value}'" for s in PlanStatus) + ")"
    )
    assert _check(TrackerRow, "ck_trackers_end_reason") == (
        "end_reason IS NULL OR end_reason IN (" + ", ".join(f"'{r.value}'" for r in EndReason) + ")"
    )
    assert _check(ActionRow, "ck_actions_behaviour") == (
        "behaviour IN (" + ", ".join(f"'{b.value}'" for b in Behaviour) + ")"
    )
    assert str(one_of("op", OPERATORS, name="x").sqltext) == "op IN ('<=', '>=')"


def test_a_new_enum_value_is_accepted_by_the_database() -> None:
    wider = StrEnum("Wider", {s.name: s.value for s in PlanStatus} | {"PAUSED": "paused"})
    metadata = MetaData()
    plans = Table(
        "plans", metadata, Column("status", String(16)), one_of("status", wider, name="ck_status")
    )
    engine = create_engine("sqlite://")
    metadata.create_all(engine)
    with engine.begin() as conn:
        conn.execute(insert(plans), [{"status": "paused"}, {"status": "solved"}])
    with pytest.raises(IntegrityError), engine.begin() as conn:
        conn.execute(insert(plans), {"status": "bogus"})
    with pytest.raises(KnowledgeBaseError, match="must not hold a quote"):
        one_of("status", ["it's"], name="bad")
