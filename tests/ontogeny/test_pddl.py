"""``ontogeny export pddl``: the exported files read and solve with unified-planning, in the backchainer's order."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("unified_planning")
pytest.importorskip("up_pyperplan")

from unified_planning.io import PDDLReader  # noqa: E402

from kb.store import KnowledgeBase  # noqa: E402
from ontogeny import pddl  # noqa: E402
from ontogeny.cli import main  # noqa: E402
from ontogeny.experiments.tasks import TEXT, goal_of  # noqa: E402
from planner.backchain import Choice, backchain, constraint_goal  # noqa: E402
from planner.paper_actions import PAPER_ACTIONS  # noqa: E402
from planner.situation import Situation  # noqa: E402
from sim.sensors import Pose  # noqa: E402

GOALS = {
    "face": "face recycle-bin",
    "approach": "approach recycle-bin",
    "push": "place recycle-bin at center",
}


@pytest.fixture(scope="module")
def paper_kb(tmp_path_factory):
    """A KB file holding Figure 5's hand-made actions (asserted as learned actions are)."""
    path = tmp_path_factory.mktemp("kb") / "paper.db"
    with KnowledgeBase.open(f"sqlite:///{path}") as kb:
        kb.assert_actions(PAPER_ACTIONS)
    return f"sqlite:///{path}"


@pytest.fixture(scope="module")
def start(paper_kb):
    """What the robot perceives of the bin at the push scenario's start (Figure 7's)."""
    with KnowledgeBase.open(paper_kb) as kb:
        return pddl.observe_start(kb, [goal_of("face")], kb.actions(), "push", 0)


def _flatten(choice: Choice, s: Situation, actions) -> list:
    """The backchainer's choices in the order they are carried out: subgoals first. Where it asks
    for pose simulation, the chain it makes for each unmet context constraint, in context order."""
    order: list = []
    for sub in choice.subgoals:
        order += _flatten(sub, s, actions)
    if choice.simulate:
        for check in choice.unmet:
            if check.constraint is not None:
                sub_goal = constraint_goal(
                    check.constraint, choice.action.context.constraints,
                    choice.goal.subject, choice.goal.subject_kind,
                )  # fmt: skip
                order += _flatten(
                    backchain(sub_goal, s, actions, depth=choice.depth + 1), s, actions
                )
    if choice.action is not None and not choice.satisfied:
        order.append(choice.action)
    return list(dict.fromkeys(order))


@pytest.mark.parametrize("task", ["face", "approach", "push"])
def test_the_plan_matches_the_backchainers_order(paper_kb, start, tmp_path, task):
    assert TEXT[task] == GOALS[task] or task == "push"  # Table 1's goals (push: at (3, 2) = center)
    with KnowledgeBase.open(paper_kb) as kb:
        actions = kb.actions()
        written = pddl.export(kb, tmp_path, GOALS[task], start=start)
    # unified-planning's reader takes both files as they are written
    problem = PDDLReader().parse_problem(str(written.domain), str(written.problem))
    assert {a.name for a in problem.actions} == set(written.operators) and len(problem.actions) == 5
    steps = pddl.solve(written.domain, written.problem, written.operators)
    assert all(s.action is not None for s in steps)
    bin_ = start.percepts["recycle-bin"]
    s = Situation(
        t=4.0, pose=Pose(*start.pose), tracker=1, percepts=bin_, loc=start.loc["recycle-bin"]
    )
    expected = _flatten(backchain(written.goals[0], s, actions), s, actions)
    assert [step.action.id for step in steps] == [a.id for a in expected]
    names = {"face": ["a2-angle-down"], "approach": ["a2-angle-down", "a3-dist-down"],
             "push": ["a2-angle-down", "a3-dist-down", "a5-loc-dir-head"]}  # fmt: skip
    assert [step.operator for step in steps] == names[task]


def test_the_start_is_the_bins_bands(paper_kb, start, tmp_path):
    # the bin is 46 degrees to the robot's left, 2.7 m away: above every angle threshold, far
    assert 130 < start.percepts["recycle-bin"]["angle"] < 142
    with KnowledgeBase.open(paper_kb) as kb:
        written = pddl.export(kb, tmp_path, "face recycle-bin", start=start)
    text = written.problem.read_text()
    assert (
        "(angle recycle-bin angle-132-max)" in text and "(dist recycle-bin dist-0p43-max)" in text
    )
    assert "(:goal (and (angle recycle-bin angle-80-100)))" in text
    domain = written.domain.read_text()
    assert "Pose simulation does not exist in PDDL" in domain and "(dist-ge-0p43 ?from)" in domain


def test_an_unreachable_goal_is_reported_unsolved(start, tmp_path):
    # Figure 5 without its turning actions: nothing brings the bin ahead, which approach needs
    only = [a for a in PAPER_ACTIONS if a.description.percept != "angle"]
    with KnowledgeBase.open("sqlite://") as kb:
        kb.assert_actions(only)
        written = pddl.export(kb, tmp_path, "approach recycle-bin", start=start)
    with pytest.raises(pddl.UnsolvedError, match="pyperplan must find a plan"):
        pddl.solve(written.domain, written.problem, written.operators)


def test_cli_solves_and_maps_steps_back(paper_kb, tmp_path, capsys):
    code = main(["export", "pddl", "--db", paper_kb, "--goal", "face recycle-bin",
                 "--out", str(tmp_path), "--solve", "--json"])  # fmt: skip
    out, err = capsys.readouterr()
    assert (code, err) == (0, "")
    summary = json.loads(out)
    assert [s["operator"] for s in summary["plan"]] == ["a2-angle-down"]
    assert summary["plan"][0]["control_law"] == "drive = 0 m/s, turn = 0.4 rad/s"
    assert (tmp_path / "domain.pddl").is_file() and (tmp_path / "problem.pddl").is_file()


def test_a_kb_without_actions_is_one_clear_error(tmp_path, capsys):
    url = f"sqlite:///{tmp_path / 'empty.db'}"
    KnowledgeBase.open(url).close()
    code = main(["export", "pddl", "--db", url, "--out", str(tmp_path / "x")])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    assert err.startswith("error: a PDDL domain needs at least one learned action, actual value: 0")
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "x" / "domain.pddl").exists()
