"""``ontogeny eval goals``: the judge (success as stated), the suite files, a tiny run end to end."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from dsl import Names, compile_goals
from kb.ontology import PerceptGoal
from ontogeny.experiments.goals import (
    CATEGORIES,
    SPLITS,
    SuiteError,
    load_scene,
    load_suite,
    object_for,
    suite_path,
)
from ontogeny.experiments.judge import JudgeError, judge, outline_distance
from ontogeny.experiments.tasks import outline_distance as tasks_outline_distance
from sim.objects import CATALOGUE
from sim.sensors import Pose

APPROACH = PerceptGoal("recycle-bin", "label", "dist", "<=", 1.0)
FACE = PerceptGoal("recycle-bin", "label", "angle", "within", 90.0, 10.0)
PLACE = PerceptGoal("recycle-bin", "label", "loc", "within", (3.0, 2.0), 0.25)
ORIGIN = Pose(0.0, 0.0, 0.0)
CUBE = CATALOGUE["box-small"]  # 0.25 m square: its face 0.125 m from its centre


# --- the judge ---


def test_a_run_at_1_01_m_for_within_1_0_fails():
    verdict = judge(APPROACH, ORIGIN, CUBE, Pose(1.135, 0.0, 0.0))
    assert verdict.value == pytest.approx(1.01)
    assert not verdict.holds


def test_approach_exactly_at_the_bound_holds_and_a_hair_beyond_fails():
    assert judge(APPROACH, ORIGIN, CUBE, Pose(1.125, 0.0, 0.0)).value == 1.0
    assert judge(APPROACH, ORIGIN, CUBE, Pose(1.125, 0.0, 0.0)).holds
    assert not judge(APPROACH, ORIGIN, CUBE, Pose(1.125 + 1e-9, 0.0, 0.0)).holds


def test_slack_is_named_and_widens_the_bound_only_when_given():
    at = Pose(1.135, 0.0, 0.0)
    assert not judge(APPROACH, ORIGIN, CUBE, at).holds
    widened = judge(APPROACH, ORIGIN, CUBE, at, slack=0.02)
    assert widened.holds and widened.slack == 0.02 and widened.bound == pytest.approx(1.02)
    with pytest.raises(JudgeError, match="slack must be finite and >= 0, actual value: -0.1"):
        judge(APPROACH, ORIGIN, CUBE, at, slack=-0.1)


def test_place_exact_bounds():
    assert judge(PLACE, ORIGIN, CUBE, Pose(3.0, 2.25, 1.0)).holds  # 0.25 exactly
    assert not judge(PLACE, ORIGIN, CUBE, Pose(3.0, 2.2500001, 0.0)).holds
    assert judge(PLACE, ORIGIN, CUBE, Pose(3.1, 2.1, 0.0)).value == pytest.approx(
        math.hypot(0.1, 0.1)
    )


def test_face_is_the_true_bearing_of_the_centre_within_the_band():
    robot = Pose(1.0, 1.0, math.pi / 2)  # facing +y: ahead is (1, y)
    ahead = judge(FACE, robot, CUBE, Pose(1.0, 3.0, 0.0))
    assert ahead.value == pytest.approx(90.0) and ahead.holds
    left = math.radians(9.99)  # 9.99 degrees to the left: bearing 99.99
    inside = Pose(1.0 - 2.0 * math.sin(left), 1.0 + 2.0 * math.cos(left), 0.0)
    assert judge(FACE, robot, CUBE, inside).holds
    right = math.radians(10.01)
    outside = Pose(1.0 + 2.0 * math.sin(right), 1.0 + 2.0 * math.cos(right), 0.0)
    verdict = judge(FACE, robot, CUBE, outside)
    assert verdict.value == pytest.approx(90.0 - 10.01) and not verdict.holds


def test_the_outline_distance_agrees_with_table_1s_on_every_catalogue_kind():
    rng = __import__("numpy").random.default_rng(3)
    for name, kind in CATALOGUE.items():
        for _ in range(5):
            pose = Pose(*rng.uniform(-1, 1, 2), rng.uniform(-3, 3))
            point = tuple(rng.uniform(-2, 2, 2))
            assert outline_distance(kind, pose, point) == pytest.approx(
                tasks_outline_distance(name, pose, point)
            )


def test_a_goal_on_another_percept_is_a_clear_error():
    with pytest.raises(JudgeError, match="actual value: dist >="):
        judge(PerceptGoal("x", "label", "dist", ">=", 1.0), ORIGIN, CUBE, ORIGIN)


# --- the suite files ---


@pytest.fixture(scope="module")
def suites():
    return {split: load_suite(suite_path(split)) for split in SPLITS}


def test_the_suites_have_8_scenes_30_goals_every_category_and_disjoint_splits(suites):
    scenes = {split: set(s.scenes) for split, s in suites.items()}
    assert len(scenes["dev"] | scenes["test"]) >= 8
    assert not {p.resolve() for p in scenes["dev"]} & {p.resolve() for p in scenes["test"]}
    assert all(p.parent.name == split for split, ps in scenes.items() for p in ps)
    assert sum(len(s.goals) for s in suites.values()) >= 30
    for split, suite in suites.items():
        assert suite.split == split
        assert {g.category for g in suite.goals} == set(CATEGORIES), split
        assert len(suite.seeds) >= 3
    assert not set(suites["dev"].seeds) & set(suites["test"].seeds)


def test_every_scene_loads_and_every_sentence_compiles_against_its_kinds(suites):
    for suite in suites.values():
        for goal in suite.goals:
            scene = goal.scenario()  # the start pose validated with the scene
            kinds = {o.kind for o in load_scene(goal.scene).objects}
            names = Names(labels=kinds, room=(0.0, 0.0, scene.width, scene.height))
            if goal.expected == "succeed":
                compiled = compile_goals(goal.sentence, names)
                # the judge must find exactly one object each goal names
                assert all(object_for(g, scene) is not None for g in compiled), goal.sentence
            elif "outside the room" in goal.cause or "labelled" in goal.cause:
                with pytest.raises(Exception, match=goal.cause):
                    compile_goals(goal.sentence, names)
            else:
                compile_goals(goal.sentence, names)


def test_a_suite_with_an_unknown_category_is_refused_naming_it(tmp_path):
    (tmp_path / "dev").mkdir()
    (tmp_path / "dev" / "room.toml").write_text(
        (suite_path("dev").parent / "dev" / "square.toml").read_text()
    )
    bad = tmp_path / "suite.toml"
    bad.write_text(
        'split = "dev"\n[[goals]]\nscene = "room"\nsentence = "face cylinder"\n'
        'category = "dance"\nexpected = "succeed"\nstart = [1.0, 1.0, 0.0]\n'
    )
    with pytest.raises(SuiteError, match="category must be one of .* actual value: 'dance'"):
        load_suite(bad)


# --- a tiny run, end to end ---


def _tiny_kb(url: str) -> None:
    """A KB with one concept (the cylinder's, from views cast from the truth) labelled from the
    truth, and Figure 5's hand-made actions: enough to compile and plan, in well under a second."""
    from grounding.shapes.shape import consistent_shape
    from kb.store import KnowledgeBase
    from ontogeny.experiments.classify import store_concepts
    from ontogeny.experiments.occasions import Occasion
    from ontogeny.experiments.synthetic_views import circle_views
    from planner import PAPER_ACTIONS

    shape = consistent_shape(circle_views("cylinder", n_views=8, rng=0, tracker=1))
    occasions = [Occasion("cylinder", 0, 0, shape, 8, (1,), ORIGIN, 10.0, 0.0)]
    with KnowledgeBase.open(url) as kb:
        store_concepts(kb, occasions, 1e-3)
        kb.assert_actions(PAPER_ACTIONS)


@pytest.mark.slow
def test_a_tiny_suite_end_to_end_counts_a_refusal_as_correct(tmp_path, capsys):
    from ontogeny.cli import main

    (tmp_path / "dev").mkdir()
    (tmp_path / "dev" / "square.toml").write_text(
        (suite_path("dev").parent / "dev" / "square.toml").read_text()
    )
    (tmp_path / "suite.toml").write_text(
        'split = "dev"\nseeds = [0]\n'
        '[[goals]]\nscene = "square"\nsentence = "approach sofa"\ncategory = "refuse"\n'
        'expected = "refuse"\nstart = [1.0, 1.0, 0.3]\ncause = "no concept is labelled \'sofa\'"\n'
        '[[goals]]\nscene = "square"\nsentence = "face cylinder"\ncategory = "face"\n'
        'expected = "succeed"\nstart = [1.0, 1.0, 0.3]\n'
    )
    url = f"sqlite:///{tmp_path / 'kb.db'}"
    _tiny_kb(url)
    code = main(["eval", "goals", "--suite", str(tmp_path / "suite.toml"), "--split", "dev",
                 "--seeds", "1", "--workers", "1", "--db", url, "--json", "--time-scale", "0.3",
                 "--out", str(tmp_path / "out")])  # fmt: skip
    out, err = capsys.readouterr()
    assert code == 0, err
    figures = json.loads(out)
    for key in ("split", "goals", "runs", "by_category", "should_succeed", "succeeded",
                "false_successes", "correct_refusals", "unclear_refusals", "sim_s_median", "wall_s"):  # fmt: skip
        assert key in figures, key
    assert (figures["split"], figures["goals"], figures["runs"]) == ("dev", 2, 2)
    assert figures["correct_refusals"] == 1 and figures["unclear_refusals"] == 0
    assert figures["by_category"]["refuse"] == {"runs": 1, "correct": 1, "success_share": 1.0}
    assert figures["should_succeed"] == 1
    face = next(r for r in figures["results"] if r["category"] == "face")
    # judged by the truth, whatever the planner said: the verdict agrees with the truth's value
    (step,) = face["steps"]
    assert step["truth"] is not None
    assert step["truth"]["holds"] == (abs(step["truth"]["value"] - 90.0) <= 10.0)
    assert face["succeeded"] == (face["said"] == "succeeded" and step["truth"]["holds"])
    assert Path(figures["picture"]).is_file()


@pytest.mark.parametrize("command", (["eval", "goals"], ["eval", "tasks"]))
def test_an_ablation_naming_no_constant_is_refused_in_one_line(command, tmp_path, capsys):
    from ontogeny.cli import main

    out = tmp_path / "out"
    assert main([*command, "--ablate", "stop-margin,margin", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == (
        "error: an ablation must be one of binding-margin, stop-margin, furniture, tie-rule, "
        "settle, hidden, nav-stall, look-round, settle-unreachable, detour, dwell, breadth-first, "
        "split-heir, trim, actual value: 'margin'\n"
    )


def test_each_run_plans_on_a_copy_of_its_own_that_no_other_run_reads(tmp_path):
    # what a run writes (its plan, the robot's records) stays in its copy: the source KB and
    # the next run's copy do not hold it, and the copy is gone after the run
    import sqlite3

    from ontogeny.experiments.goals import _run_copy

    source = tmp_path / "kb.db"
    with sqlite3.connect(source) as db:
        db.execute("create table records (what text)")
    url = f"sqlite:///{source}"
    with _run_copy(url, str(tmp_path), "0-100") as first:
        path = Path(first.removeprefix("sqlite:///"))
        assert path != source and path.exists()
        with sqlite3.connect(path) as db:
            db.execute("insert into records values ('pushed the crate')")
    assert not path.exists()
    with (
        _run_copy(url, str(tmp_path), "1-100") as second,
        sqlite3.connect(second.removeprefix("sqlite:///")) as db,
    ):
        assert db.execute("select count(*) from records").fetchone() == (0,)
    with sqlite3.connect(source) as db:
        assert db.execute("select count(*) from records").fetchone() == (0,)
    with _run_copy("postgresql://host/kb", str(tmp_path), "0-100") as other:
        assert other == "postgresql://host/kb"
