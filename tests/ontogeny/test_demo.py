"""``ontogeny demo``, end to end on small settings: what it learned, bound, planned and stored."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from rich.console import Console

from grounding.loop import Hold
from kb.ontology import PerceptGoal
from kb.store import KnowledgeBase
from ontogeny.cli import main
from ontogeny.commands.demo import run_demo
from ontogeny.experience import Experience
from planner import ConceptBinder
from sim.sensors import STOP

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, str, Path, str]:
    folder = tmp_path_factory.mktemp("demo")
    url = f"sqlite:///{folder / 'kb.db'}"
    assert main(["learn", "--scenario", "empty-room", "--seconds", "1", "--db", url]) == 0
    text = io.StringIO()
    found = run_demo(
        folder / "out", 12.0, 0, Console(file=text, width=120), url,
        minutes=3.0, inspect_seconds=90.0, goal_seconds=60.0,
    )  # fmt: skip
    return found, url, folder / "out", text.getvalue()


def test_the_demo_labels_a_recycle_bin_concept_apart_from_the_crate(demo) -> None:
    found, url, out, text = demo
    with KnowledgeBase.open(url, create=False) as kb:
        labels = {label.name: label for label in kb.labels()}
        assert labels["recycle-bin"].source == "truth"
        assert labels["crate"].concept != labels["recycle-bin"].concept, (
            "the calibrated eta keeps the two kinds in two concepts"
        )
        members = {m.concept for m in kb.memberships()}
        assert labels["recycle-bin"].concept in members
    assert "source truth" in text and (out / "demo-shapes.png").exists()


def test_the_demo_learns_actions_into_the_kb(demo) -> None:
    found, url, out, text = demo
    actions = found["actions"]
    with KnowledgeBase.open(url, create=False) as kb:
        stored = kb.actions()
    assert len(stored) == len(actions["actions"]) >= 1
    assert {str(a) for a in stored} == set(actions["actions"])
    assert sum(actions["found"].values()) >= 1, actions["found"]
    assert (out / "demo-actions.png").exists()


def test_the_demo_binds_by_concept_plans_and_stores_the_trace(demo) -> None:
    found, url, out, text = demo
    goal = found["goal"]
    assert goal["status"] == "succeeded" or goal["reason"], goal
    assert "matches the labelled concept's shape" in goal["binding"]
    assert "ConceptBinder" in text, "the demo says which binder bound the goal"
    with KnowledgeBase.open(url, create=False) as kb:
        plan = kb.plan(goal["plan_id"])
        assert str(plan.status) == goal["plan_status"]
        assert any(s.kind == "bind" for s in plan.steps)
        _, rows = kb.query("SELECT count(*) FROM v_plan_trace WHERE plan_id = :p", {"p": plan.id})
        assert rows[0][0] == len(plan.steps) == found["trace_rows"]
        _, runs = kb.query("SELECT source FROM runs ORDER BY id")
    assert runs[0][0] == "empty-room", "the run learned before the demo is still there"
    assert Path(goal["pictures"][-1]).exists()
    assert f"ontogeny trace {goal['plan_id']}" in text
    assert list(found["stage_s"]) == ["1", "2", "3", "4", "5"]
    assert "center = (" in text and goal["goal_xy"] is not None


def test_the_concept_binder_refuses_a_label_whose_shape_is_not_in_view(demo) -> None:
    binder = demo[0]["binder"]
    assert isinstance(binder, ConceptBinder), "the demo binds with the planner's binder"
    assert set(binder.labels) == {"recycle-bin", "crate"}
    experience = Experience.in_world("push", seed=0, driver=Hold(STOP))
    _frame, percepts = list(experience.loop.run(Hold(STOP), 45))[-1]
    assert percepts.t > 4.0
    bin_goal = PerceptGoal("recycle-bin", "label", "loc", "within", (3.0, 2.0), 0.15)
    crate_goal = PerceptGoal("crate", "label", "loc", "within", (3.0, 2.0), 0.15)
    assert len(binder.candidates(bin_goal, percepts)) == 1, binder.why
    assert binder.candidates(crate_goal, percepts) == (), binder.last
    assert "matches concept" in binder.why and binder.last, "refused by the shape match"


def test_the_demos_default_babbling_learns_the_push(tmp_path: Path) -> None:
    # the goal stage plans with what this stage learned: on a fresh knowledge base, without a
    # learned push, "place recycle-bin at center" has nothing to move the bin with
    from ontogeny.demo_stages import ACTION_MINUTES, learn_actions

    url = f"sqlite:///{tmp_path / 'kb.db'}"
    with KnowledgeBase.open(url) as kb:
        found = learn_actions(
            kb, tmp_path, seed=0, minutes=ACTION_MINUTES, console=Console(file=io.StringIO())
        )
    assert found["push_found"], found["dropped"]
    assert all(found["found"].values()), found["found"]
