"""``ontogeny demo``, end to end (its default development): the user's path, command by command."""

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
    found = run_demo(folder / "out", 0, Console(file=text, width=200), url)
    return found, url, folder / "out", text.getvalue()


def test_the_demo_prints_the_commands_it_stands_for(demo) -> None:
    found, url, out, text = demo
    learn, label, goal = found["commands"]
    assert learn.startswith("ontogeny learn --scenario recycle-bin --minutes 15")
    assert label == f"ontogeny label --from-truth --db {url}"
    assert goal.startswith('ontogeny goal "place recycle-bin at center" --scenario push')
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


def test_the_demo_learns_the_five_actions_with_the_experimenters_trials(demo) -> None:
    found, url, out, text = demo
    learned = found["learned"]
    described = sorted(a.splitlines()[0].split(",")[0] for a in learned["actions"])
    assert described == [
        "Description: angle(tau) down",
        "Description: angle(tau) up",
        "Description: dist(tau) down",
        "Description: dist(tau) up",
        "Description: loc(tau) dir[head(rho)]",
    ], learned["actions"]
    assert learned["trial_runs"] and set(learned["trial_runs"]) <= set(learned["action_runs"])
    assert "the experimenter (not the robot) puts an object" in text
    (row,) = learned["pushability"]  # the bin: the robot's own pushes, judged
    assert row["pushes"] >= 10 and row["moved"] > row["pushes"] / 2, row


def test_the_demo_places_the_bin_at_center_by_truth(demo) -> None:
    found, url, out, text = demo
    goal = found["goal"]
    assert goal["status"] == "succeeded", goal
    with KnowledgeBase.open(url, create=False) as kb:
        center = kb.place("center")
        plan = kb.plan(goal["plan_id"])
        assert any(s.kind == "bind" for s in plan.steps)
        assert "newest learning" in plan.steps[0].data["actions"]
    x, y = goal["truth"]["object_xy"]
    assert ((x - center.x) ** 2 + (y - center.y) ** 2) ** 0.5 <= 0.15, (x, y)
    assert Path(goal["pictures"][-1]).exists()
