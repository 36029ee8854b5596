"""``ontogeny demo``, end to end on a short development: the user's path, command by command."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from rich.console import Console

from kb.store import KnowledgeBase
from ontogeny.cli import main
from ontogeny.commands.demo import run_demo

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, str, Path, str]:
    folder = tmp_path_factory.mktemp("demo")
    url = f"sqlite:///{folder / 'kb.db'}"
    assert main(["learn", "--scenario", "empty-room", "--seconds", "1", "--db", url]) == 0
    text = io.StringIO()
    found = run_demo(
        folder / "out", 0, Console(file=text, width=200), url, minutes=2.5, goal_seconds=30.0
    )
    return found, url, folder / "out", text.getvalue()


def test_the_demo_prints_the_commands_it_stands_for(demo) -> None:
    found, url, out, text = demo
    learn, label, goal = found["commands"]
    assert learn.startswith("ontogeny learn --scenario recycle-bin --minutes 2.5")
    assert label == f"ontogeny label --from-truth --db {url}"
    assert goal.startswith('ontogeny goal "place recycle-bin at center" --scenario recycle-bin')
    for command in found["commands"]:
        assert f"$ {command}" in text
    assert list(found["stage_s"])[:3] == ["1", "2", "3"]


def test_the_demo_learns_a_concept_and_labels_it_from_the_truth(demo) -> None:
    found, url, out, text = demo
    learned = found["learned"]
    assert learned["new_concepts"], learned
    assert (out / "learn-concepts.png").exists()
    with KnowledgeBase.open(url, create=False) as kb:
        labels = {label.name: label for label in kb.labels()}
        assert labels["recycle-bin"].source == "truth"
        assert labels["recycle-bin"].concept in learned["new_concepts"]
        _, runs = kb.query("SELECT source FROM runs ORDER BY id")
        assert kb.place("center").x == pytest.approx(3.0, abs=0.15)
    assert runs[0][0] == "empty-room", "the run learned before the demo is still there"
    assert "ontogeny label" in text and "ontogeny goal" in text, "it says what to do next"


def test_the_demo_gives_the_goal_to_what_it_learned(demo) -> None:
    found, url, out, text = demo
    goal = found["goal"]
    with KnowledgeBase.open(url, create=False) as kb:
        if not kb.actions():  # a development this short may learn no action: said so
            assert goal["status"] == "not planned" and "no learned actions" in goal["reason"]
            return
        plan = kb.plan(goal["plan_id"])
        assert str(plan.status) == goal["plan_status"]
        assert any(s.kind == "bind" for s in plan.steps)
    assert goal["status"] == "succeeded" or goal["reason"], goal
    assert Path(goal["pictures"][-1]).exists()
