"""Explanation traces: built step by step, printed as a tree, as JSON, and stored in the KB."""

from __future__ import annotations

import io
from pathlib import Path

from rich.console import Console

from kb.ontology import PlanStatus
from kb.store import KnowledgeBase
from planner.outcome import Outcome
from planner.trace import Trace, as_json, tree


def sample() -> Trace:
    trace = Trace("approach bin")
    root = trace.add("goal", "dist(tau_bin) <= 1", t_start=4.0)
    decide = trace.add("decide", "dist(tau) 2.8 is above 1: down", parent=root, t_start=4.1)
    action = trace.add("action", "dist(tau) down; drive = 0.2 m/s; U = 0.90", parent=decide)
    trace.add(
        "check", "angle <= 132: observed 140", parent=action, data={"holds": False, "value": 140.0}
    )
    trace.add("subgoal", "angle(tau_bin) within 31.5 of 100.5 (now 140)", parent=decide)
    segment = trace.add("segment", "run 'angle(tau) down'", parent=decide, t_start=4.1)
    trace.update(segment, t_end=5.3, end="done", before={"angle": 140.0}, after={"angle": 101.0})
    trace.add("outcome", "succeeded: dist(tau1) = 0.99", parent=root, t_start=14.0)
    return trace


def printed(plan) -> str:  # noqa: ANN001
    console = Console(file=io.StringIO(), width=120, color_system=None)
    console.print(tree(plan))
    return console.file.getvalue()


def test_the_tree_prints_one_line_per_step_with_the_deciding_value():
    text = printed(sample().plan(PlanStatus.SOLVED, "succeeded: dist(tau1) = 0.99"))
    lines = text.splitlines()
    assert lines[0] == "approach bin -> solved: succeeded: dist(tau1) = 0.99"
    assert "goal: dist(tau_bin) <= 1 t=4.0" in lines[1]
    assert any("✗ check: angle <= 132: observed 140" in line for line in lines)
    assert any("segment: run 'angle(tau) down' t=4.1-5.3" in line for line in lines)
    assert lines[-1].strip().endswith("outcome: succeeded: dist(tau1) = 0.99 t=14.0")
    # children sit under their parents, in order
    assert [line.split(":")[0].strip(" │├└─✗✓") for line in lines[1:]] == [
        "goal", "decide", "action", "check", "subgoal", "segment", "outcome",
    ]  # fmt: skip


def test_json_keeps_every_step_and_its_data():
    data = as_json(sample().plan(PlanStatus.SOLVED))
    assert data["status"] == "solved" and len(data["steps"]) == 7
    segment = data["steps"][5]
    assert segment["kind"] == "segment" and segment["parent"] == 1 and segment["order"] == 2
    assert segment["data"] == {"end": "done", "before": {"angle": 140.0}, "after": {"angle": 101.0}}


def test_the_trace_round_trips_through_the_knowledge_base(tmp_path: Path):
    plan = sample().plan(Outcome.UNBOUND.plan_status, "unbound: no tracker in view")
    with KnowledgeBase.open(f"sqlite:///{tmp_path / 'kb.db'}") as kb:
        plan_id = kb.assert_plan(plan)
        stored = kb.plan(plan_id)
        _, rows = kb.query(
            "SELECT depth, kind FROM v_plan_trace WHERE plan_id = :id ORDER BY path",
            {"id": plan_id},
        )
    assert stored.status is PlanStatus.UNSOLVABLE
    assert stored.steps == plan.steps
    assert printed(stored).splitlines()[1:] == printed(plan).splitlines()[1:]
    # the view walks the tree depth first, siblings in order, as the tree prints
    assert [tuple(r) for r in rows] == [
        (0, "goal"), (1, "decide"), (2, "action"), (3, "check"), (2, "subgoal"), (2, "segment"),
        (1, "outcome"),
    ]  # fmt: skip


def test_every_outcome_maps_onto_a_stored_status():
    assert {o: o.plan_status for o in Outcome} == {
        Outcome.SUCCEEDED: PlanStatus.SOLVED,
        Outcome.FAILED: PlanStatus.FAILED,
        Outcome.TIMED_OUT: PlanStatus.TIMEOUT,
        Outcome.UNREACHABLE: PlanStatus.UNSOLVABLE,
        Outcome.UNBOUND: PlanStatus.UNSOLVABLE,
    }
