"""``ontogeny eval tasks``: Table 1's tasks over trials in worker processes, scored against the truth."""

from __future__ import annotations

import json
import math

import pytest

from ontogeny.cli import main
from ontogeny.experiments.tasks import PAPER, run_trial, scenario_for


def test_each_trial_puts_the_bin_at_its_own_heading_from_figure_7s_start():
    headings = {scenario_for("push", i, 0).objects[0].pose.theta for i in range(5)}
    assert len(headings) == 5
    push = scenario_for("push", 0, 0)
    assert math.dist((push.objects[0].pose.x, push.objects[0].pose.y), (3.0, 2.0)) == pytest.approx(
        2.0, abs=1e-9
    )
    approach = scenario_for("approach", 0, 0)
    robot = approach.robot
    assert math.dist((robot.x, robot.y), (1.4, 3.2)) > 2.8


@pytest.mark.slow
def test_two_trials_of_face_and_approach_succeed_and_report_table_1s_shape(capsys, tmp_path):
    code = main(
        [
            "eval",
            "tasks",
            "--trials",
            "2",
            "--task",
            "face",
            "--task",
            "approach",
            "--workers",
            "2",
            "--nearest",
            "--split",
            "dev",
            "--json",
            "--out",
            str(tmp_path),
        ]
    )
    out, err = capsys.readouterr()
    assert code == 0
    data = json.loads(out)
    assert set(data["tasks"]) == {"face", "approach"} and data["paper"]["face"] == PAPER["face"]
    keys = {"trials", "successes", "error_mean", "error_sd", "time_mean", "time_sd", "time_median"}
    for task in ("face", "approach"):
        s = data["tasks"][task]
        assert keys <= set(s) and keys <= set(data["paper"][task])
        assert s["trials"] == 2 and s["successes"] + s["false_successes"] <= 2
    assert data["tasks"]["face"]["successes"] == 2
    assert data["split"] == "dev" and data["seeds"] == [0, 1] and "false_successes" in data
    assert data["tasks"]["face"]["error_mean"] < 7.4 / 2  # degrees, against the truth
    # approach: the goal is dist <= 1.0 by the truth, so the planner stops a margin inside the
    # bound (planner.backchain.MARGIN): both trials hold by the truth, the robot within 5 cm of 1.0
    assert data["tasks"]["approach"]["successes"] == 2
    assert data["tasks"]["approach"]["false_successes"] == 0
    assert data["tasks"]["approach"]["error_mean"] < 0.05  # m
    assert (tmp_path / "eval-tasks.png").is_file()
    assert data["binding"] == "nearest" and "stand-in" in data["actions"]


@pytest.mark.slow
def test_a_push_trial_ends_with_a_typed_outcome_and_the_bin_nearer_the_goal():
    row = run_trial("push", 0, binding="nearest")
    assert row["outcome"] in {"succeeded", "failed", "timed-out", "unreachable", "unbound"}
    assert row["reason"]
    assert row["error"] < 2.0 - 1.0  # the bin started 2.0 m from (3, 2)
    assert row["time"] <= 300.0 + 1.0


@pytest.mark.slow
def test_a_trial_binds_the_bin_by_the_concept_learned_from_an_inspection_occasion():
    """The worker learns the bin's concept once (one inspection occasion), then binds by it."""
    from ontogeny.experiments.tasks import bin_concept

    shapes, labels = bin_concept(0, "dev")  # as run_trial asks for it on the dev split
    assert list(labels) == ["recycle-bin"] and set(labels.values()) == set(shapes)
    (shape,) = shapes.values()
    assert shape.n_views >= 10  # the robot's own views, around the bin
    row = run_trial("face", 1, split="dev")
    assert row["success"] and row["error"] < 7.4 / 2, row["reason"]
    assert "matches the labelled concept's shape" in row["bind"]
    assert bin_concept.cache_info().hits >= 1  # learned once in this process


def test_a_traces_time_is_split_by_segment_kind():
    from kb.ontology import PlanStep
    from ontogeny.experiments.tasks import segment_seconds

    steps = [
        PlanStep("goal", "place it", t_start=4.0, t_end=44.0),
        PlanStep("segment", "navigate with the turn and drive laws", 0, t_start=4.0, t_end=30.0),
        PlanStep("segment", "dock: drive until the context's dist holds: holds", 0, t_start=30.0, t_end=32.0),
        PlanStep("segment", "run 'loc(tau) dir[head(rho)]': broke", 0, t_start=32.0, t_end=35.0),
        PlanStep("segment", "back away from the object", 0, t_start=35.0, t_end=36.0),
        PlanStep("segment", "run 'loc(tau) dir[head(rho)]': done", 0, t_start=36.0, t_end=43.0),
    ]  # fmt: skip
    assert segment_seconds(steps) == {
        "act": 10.0, "navigate": 26.0, "dock": 2.0, "back away": 1.0, "other": 1.0,
    }  # fmt: skip


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (["--actions", "learnt"], "--actions"),
        (["--actions", "learned", "--learn-minutes", "0.1"], "--learn-minutes"),
    ],
)
def test_a_bad_actions_option_is_one_clear_error_before_any_trial(capsys, tmp_path, args, named):
    code = main(["eval", "tasks", "--trials", "1", *args, "--out", str(tmp_path)])
    _, err = capsys.readouterr()
    assert code == 2 and named in err and "Traceback" not in err
    assert not (tmp_path / "eval-tasks.png").exists()


def test_the_planner_takes_learned_actions_given_directly_and_refuses_none():
    from ontogeny.planning import NothingLearnedError, choose_actions
    from planner import PAPER_ACTIONS

    chosen, described = choose_actions(None, list(PAPER_ACTIONS))
    assert tuple(chosen) == tuple(PAPER_ACTIONS) and "given" in described
    with pytest.raises(NothingLearnedError, match="no actions were given"):
        choose_actions(None, [])


@pytest.mark.slow
def test_a_face_trial_plans_with_the_actions_it_is_given():
    from planner import PAPER_ACTIONS

    row = run_trial("face", 0, binding="nearest", actions=list(PAPER_ACTIONS))
    assert row["success"] and row["error"] < 7.4 / 2
    # without the turn actions the face goal cannot be planned: the actions given are the ones used
    drives = [a for a in PAPER_ACTIONS if a.description.percept != "angle"]
    row = run_trial("face", 0, binding="nearest", actions=drives)
    assert not row["success"] and "turn-in-place" in row["reason"]


def test_a_trial_at_1_01_m_for_within_1_0_is_a_failure_and_a_false_success():
    from ontogeny.experiments.tasks import judge, summarise

    verdict = judge("approach", 1.01, "succeeded")
    assert verdict == {"holds": False, "success": False, "false_success": True}
    assert judge("approach", 1.0, "succeeded")["success"]
    assert judge("approach", 1.01, "succeeded", approach_slack=0.02)["success"]  # named slack only
    assert not judge("face", 90.0 + 10.2, "succeeded")["success"]  # outside the stated band
    assert judge("face", 90.0 - 9.9, "succeeded")["success"]
    assert not judge("push", 0.151, "succeeded")["success"]
    assert judge("push", 0.149, "succeeded")["success"]
    assert judge("approach", 0.9, "failed") == {
        "holds": True,
        "success": False,
        "false_success": False,
    }
    rows = [
        {"task": "approach", "trial": 0, "outcome": "succeeded", "reason": "", "error": 0.01,
         "percept_error": 0.0, "time": 9.0, **judge("approach", 1.01, "succeeded")},
        {"task": "approach", "trial": 1, "outcome": "succeeded", "reason": "", "error": 0.01,
         "percept_error": 0.0, "time": 9.0, **judge("approach", 0.99, "succeeded")},
    ]  # fmt: skip
    s = summarise(rows)["approach"]
    assert (s["successes"], s["false_successes"]) == (1, 1)
    assert [f["trial"] for f in s["failures"]] == [0]


def test_the_test_split_places_bin_and_robot_anew_from_its_own_generator():
    from ontogeny.experiments.tasks import (
        TASKS,
        outline_distance,
        split_scenario,
        test_scenario_for,
        world_seed,
    )

    for task in TASKS:
        starts = set()
        for i in range(6):
            dev, test = split_scenario("dev", task, i, 0), split_scenario("test", task, i, 0)
            assert test == test_scenario_for(task, i, 0)
            r, b = test.robot, test.objects[0].pose
            assert (r.x, r.y) != (dev.robot.x, dev.robot.y)
            assert (
                0.8 <= r.x <= 5.2 and 0.8 <= r.y <= 3.2 and 0.8 <= b.x <= 5.2 and 0.8 <= b.y <= 3.2
            )
            bearing = math.atan2(b.y - r.y, b.x - r.x) - r.theta
            assert abs(math.remainder(bearing, math.tau)) < math.radians(80.0 + 1e-6)  # in view
            assert outline_distance("recycle-bin", b, (r.x, r.y)) >= 1.5
            starts.add((round(r.x, 3), round(b.x, 3)))
        assert len(starts) == 6
    dev_seeds = {world_seed("dev", i, s) for i in range(100) for s in range(100)}
    test_seeds = {world_seed("test", i, s) for i in range(100) for s in range(100)}
    assert not dev_seeds & test_seeds


def test_an_unknown_split_is_one_clear_error(capsys, tmp_path):
    code = main(["eval", "tasks", "--trials", "1", "--split", "train", "--out", str(tmp_path)])
    _, err = capsys.readouterr()
    assert code == 2 and "--split must be one of dev, test, actual value: 'train'" in err
