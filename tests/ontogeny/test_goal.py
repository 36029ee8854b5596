"""``ontogeny goal`` and ``ontogeny trace`` in the simulator, scored against its truth; goals that cannot be met."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from ontogeny.cli import main
from ontogeny.experiments.tasks import outline_distance
from sim.sensors import Pose

CRATE = """
description = "a heavy crate put 1.4 m ahead of the robot at t = 3 s"
[room]
width = 6.0
height = 4.0
[robot]
x = 1.0
y = 2.0
theta = 0.0
[[objects]]
name = "crate"
kind = "crate"
x = 2.4
y = 2.0
present = false
[[events]]
t = 3.0
action = "place"
object = "crate"
"""


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def goal_json(capsys: pytest.CaptureFixture[str], tmp_path: Path, *argv: str) -> dict:
    code, out, err = run(
        capsys,
        "goal",
        *argv,
        "--db",
        f"sqlite:///{tmp_path / 'kb.db'}",
        "--json",
        "--out",
        str(tmp_path),
    )
    assert (code, err) == (0, "")
    return json.loads(out)


def test_face_turns_to_the_bin_as_the_truth_confirms(capsys, tmp_path):
    summary = goal_json(
        capsys, tmp_path, "face recycle-bin", "--scenario", "push", "--actions", "paper"
    )
    assert {"status", "reason", "plan_id", "steps", "sim_s", "truth"} <= set(summary)
    assert summary["status"] == "succeeded" and summary["plan_id"] == 1
    assert (
        summary["actions"].startswith("paper: Figure 5's actions")
        and "hand-made" in summary["actions"]
    )
    assert summary["sim_s"] < 4.0
    robot = Pose(*summary["truth"]["robot_pose"])
    seen = robot.relative(Pose(*summary["truth"]["object_xy"], 0.0))
    assert (
        abs(math.degrees(math.atan2(seen.y, seen.x))) < 5.0
    )  # the bin's centre within 5 deg of ahead
    kinds = [s["kind"] for s in summary["steps"]]
    assert (
        kinds[0] == "goal"
        and kinds[-1] == "outcome"
        and {"bind", "decide", "action", "segment"} <= set(kinds)
    )
    # Figure 5's actions are hand-made: no U was measured, and none is shown
    actions = [s for s in summary["steps"] if s["kind"] == "action"]
    assert all(s["summary"].endswith("U = n/a") for s in actions), actions[0]["summary"]
    assert all(s["data"]["utility"] is None for s in actions)
    assert Path(summary["pictures"][0]).is_file()


def test_the_trace_prints_from_the_kb_as_a_tree_as_json_and_as_a_picture(capsys, tmp_path):
    goal_json(
        capsys,
        tmp_path,
        "face recycle-bin",
        "--scenario",
        "push",
        "--actions",
        "paper",
        "--no-picture",
    )
    db = f"sqlite:///{tmp_path / 'kb.db'}"
    code, out, err = run(capsys, "trace", "1", "--db", db, "--out", str(tmp_path))
    assert (code, err) == (0, "")
    assert "goal: angle(tau_recycle-bin) within 10 of 90" in out
    assert "bind: 'recycle-bin' -> tau" in out and "outcome: succeeded" in out
    assert (tmp_path / "trace-1.png").is_file()
    code, out, _ = run(capsys, "trace", "1", "--db", db, "--json")
    data = json.loads(out)
    assert (
        data["plan_id"] == 1 and data["status"] == "solved" and data["steps"][0]["kind"] == "goal"
    )
    code, _, err = run(capsys, "trace", "9", "--db", db)
    assert code == 2 and err.strip() == "error: no plan 9 in the knowledge base"


def test_approach_stops_within_a_metre_as_the_truth_confirms(capsys, tmp_path):
    summary = goal_json(
        capsys,
        tmp_path,
        "approach recycle-bin",
        "--scenario",
        "recycle-bin",
        "--actions",
        "paper",
        "--no-picture",
    )
    assert summary["status"] == "succeeded"
    truth = summary["truth"]
    dist = outline_distance(
        "recycle-bin",
        Pose(*truth["object_xy"], truth["object_theta"]),
        tuple(truth["robot_pose"][:2]),
    )
    assert (
        0.95 <= dist <= 1.02
    )  # dist is within 2 cm of the truth on 98% of ticks (grounding.objects.percepts)


def test_a_kb_without_actions_names_the_command_that_learns_them(capsys, tmp_path):
    code, out, err = run(
        capsys, "goal", "face recycle-bin", "--db", f"sqlite:///{tmp_path / 'kb.db'}"
    )
    assert code == 2 and out == ""
    assert err.startswith(
        "error: the knowledge base holds no learned actions, which planning needs: run "
        "`ontogeny eval actions --db URL` to learn them"
    )


def test_a_goal_outside_the_room_is_refused_at_once(capsys, tmp_path):
    code, _, err = run(
        capsys,
        "goal",
        "place recycle-bin at (9, 9)",
        "--actions",
        "paper",
        "--db",
        f"sqlite:///{tmp_path / 'kb.db'}",
    )
    assert code == 2 and "point (9, 9) is outside the room" in err
    # With --json a script reads the refusal as JSON too, its cause named.
    code, out, err = run(
        capsys, "goal", "place recycle-bin at (9, 9)", "--actions", "paper",
        "--db", f"sqlite:///{tmp_path / 'kb.db'}", "--json",
    )  # fmt: skip
    refused = json.loads(out)
    assert code == 2 and refused["status"] == "refused" and refused["plan_id"] is None
    assert "point (9, 9) is outside the room" in refused["reason"] and refused["error"]


def test_no_object_in_view_ends_unbound_after_looking_around(capsys, tmp_path):
    summary = goal_json(
        capsys,
        tmp_path,
        "face recycle-bin",
        "--scenario",
        "empty-room",
        "--actions",
        "paper",
        "--no-picture",
    )
    assert summary["status"] == "unbound" and summary["plan_status"] == "unsolvable"
    assert "no tracker could be bound to 'recycle-bin': looked at" in summary["reason"]
    assert "the room covered" in summary["reason"]
    assert summary["sim_s"] <= 60.0
    assert [s["kind"] for s in summary["steps"]][:2] == ["goal", "look"]


def test_an_unpushable_crate_fails_within_30_s_with_the_reason(capsys, tmp_path):
    scenario = tmp_path / "crate.toml"
    scenario.write_text(CRATE)
    summary = goal_json(
        capsys,
        tmp_path,
        "place crate at (4.5, 2)",
        "--scenario",
        str(scenario),
        "--actions",
        "paper",
        "--no-picture",
    )
    assert summary["status"] == "failed"
    assert "the robot is blocked, the object does not move" in summary["reason"]
    assert summary["sim_s"] <= 30.0
    assert summary["truth"]["object_xy"] == pytest.approx([2.4, 2.0], abs=0.01)  # it did not move


def _crate_concept_kb(kb, *records):
    """A KB whose one shape concept is labelled ``crate`` (its id returned), with ``records``."""
    from kb.ontology import Concept, Label, Run, Shape, Tracker

    run = kb.begin_run(Run("test", 0))
    kb.assert_trackers(run, [Tracker(1, 0.0)])
    (shape,) = kb.assert_shapes(run, [Shape(1, (), 0.0)])
    (concept,) = kb.assert_concepts([Concept("shape", shape)])
    kb.assert_labels([Label("crate", concept, "truth")])
    kb.assert_pushability([r(concept) for r in records])
    return concept


def test_the_planner_refuses_place_crate_at_center_from_the_robots_own_record_alone(tmp_path):
    from kb.pushability import Pushability
    from kb.store import KnowledgeBase
    from ontogeny.planning import run_goal
    from sim.scenario import load_scenario

    scenario = tmp_path / "crate.toml"
    scenario.write_text(CRATE)
    with KnowledgeBase.open(f"sqlite:///{tmp_path / 'kb.db'}") as kb:
        # only the robot's record, keyed by its own concept: the crate's concept did not move
        _crate_concept_kb(kb, lambda c: Pushability(c, pushes=10, moved=0, source="robot"))
        assert {r.source for r in kb.pushability()} == {"robot"}
        run = run_goal(
            "place crate at center",
            scenario=load_scenario(str(scenario)),
            kb=kb,
            actions="paper",
            nearest=True,
        )
    assert str(run.last.outcome) == "failed"
    assert run.last.reason.startswith(Pushability("crate", 10, 0).refusal())
    assert "the robot's own pushes, by its concept" in run.last.reason
    assert run.last.reason.startswith(
        "'crate' is not pushable: the push action moved it in 0 of 10"
    )
    assert run.last.seconds < 1.0


def test_a_place_goal_on_an_unpushable_concept_is_refused_before_binding(tmp_path):
    """The crate is nowhere in this room: without the up-front refusal the goal would end
    unbound after searching; with it, the robot's own record refuses it at once."""
    from kb.pushability import Pushability
    from kb.store import KnowledgeBase
    from ontogeny.planning import run_goal
    from sim.scenario import load_scenario

    with KnowledgeBase.open(f"sqlite:///{tmp_path / 'kb.db'}") as kb:
        _crate_concept_kb(kb, lambda c: Pushability(c, pushes=12, moved=1, source="robot"))
        run = run_goal(
            "place crate at center", scenario=load_scenario("empty-room"), kb=kb,
            actions="paper", nearest=True,
        )  # fmt: skip
    assert str(run.last.outcome) == "failed"
    assert run.last.reason.startswith(
        "'crate' is not pushable: the push action moved it in 1 of 12"
    )
    assert run.last.reason.endswith("refused before binding")
    assert run.last.seconds == 0.0


def test_the_experimenters_kind_keyed_record_is_never_read_by_the_planner(tmp_path):
    from kb.ontology import PerceptGoal
    from kb.pushability import Pushability
    from kb.store import KnowledgeBase
    from ontogeny.planning import pushability_of

    goal = PerceptGoal("crate", "label", "loc", "within", (3.0, 2.0), 0.15)
    with KnowledgeBase.open(f"sqlite:///{tmp_path / 'truth.db'}") as kb:
        kb.assert_pushability([Pushability("crate", pushes=31, moved=2, source="truth")])
        assert pushability_of(kb)(goal) == ""  # evaluation only: the planner does not refuse
    with KnowledgeBase.open(f"sqlite:///{tmp_path / 'both.db'}") as kb:
        _crate_concept_kb(
            kb,
            lambda c: Pushability(c, pushes=10, moved=5, source="robot"),
            lambda c: Pushability("crate", pushes=31, moved=0, source="truth"),
        )
        assert pushability_of(kb)(goal) == ""  # the robot's own record: it moved 5 of 10 times
    with KnowledgeBase.open(f"sqlite:///{tmp_path / 'label.db'}") as kb:
        # the robot's concept known by its label (eval actions keys its concepts so)
        kb.assert_pushability([Pushability("crate", pushes=12, moved=1, source="robot")])
        assert pushability_of(kb)(goal).startswith("'crate' is not pushable")


@pytest.mark.slow
def test_face_with_actions_learned_by_babbling(capsys, tmp_path):
    db = f"sqlite:///{tmp_path / 'kb.db'}"
    code, _, _ = run(
        capsys,
        "eval",
        "actions",
        "--seeds",
        "1",
        "--minutes",
        "10",
        "--db",
        db,
        "--out",
        str(tmp_path),
        "--json",
    )
    assert code == 0
    code, out, err = run(
        capsys,
        "goal",
        "face recycle-bin",
        "--scenario",
        "push",
        "--db",
        db,
        "--nearest",
        "--no-picture",
        "--json",
    )
    assert (code, err) == (0, "")
    summary = json.loads(out)
    assert summary["actions"].startswith("learned (")
    assert summary["status"] == "succeeded" and summary["sim_s"] < 4.0
    turn = next(s for s in summary["steps"] if s["kind"] == "action")
    assert turn["summary"].startswith("angle(tau) down")  # the learned turn, not Figure 5's
    assert "0.4 rad/s" in turn["summary"] and "-delta > 12 " not in turn["summary"]


BIN_AND_CRATE = """
description = "Figure 7's start with a recycle bin and, nearer the robot, a heavy crate (both at t = 3 s)"
[room]
width = 6.0
height = 4.0
[robot]
x = 3.5
y = 1.2
theta = 1.5707963
[[objects]]
name = "recycle-bin"
kind = "recycle-bin"
x = 1.4
y = 3.2
theta = 2.0
present = false
[[objects]]
name = "crate"
kind = "crate"
x = 3.9
y = 2.7
theta = 0.3
present = false
[[events]]
t = 3.0
action = "place"
object = "recycle-bin"
[[events]]
t = 3.0
action = "place"
object = "crate"
"""


def _kb_with_a_bin_concept(tmp_path: Path) -> str:
    """A KB holding the recycle bin's shape (20 cast views) as a concept labelled recycle-bin."""
    from dataclasses import replace

    from grounding.shapes.shape import consistent_shape
    from kb.ontology import Concept, Label, Run, Tracker
    from kb.store import KnowledgeBase
    from ontogeny.experiments.synthetic_views import circle_views

    shape = consistent_shape(circle_views("recycle-bin", Pose(0.0, 0.0, 0.4), rng=3))
    url = f"sqlite:///{tmp_path / 'kb.db'}"
    with KnowledgeBase.open(url) as kb:
        run_id = kb.begin_run(Run("test"))
        kb.assert_trackers(run_id, [Tracker(1, 0.0, 1.0)])
        [shape_id] = kb.assert_shapes(run_id, [replace(shape, tracker=1).to_shape()])
        [concept] = kb.assert_concepts([Concept("shape", shape_id, 0.02)])
        kb.assert_labels([Label("recycle-bin", concept, "truth")])
        kb.end_run(run_id)
    return url


def test_goal_binds_by_the_kbs_labelled_concept_and_nearest_is_the_stand_in(capsys, tmp_path):
    """On a KB with a labelled concept, the bin (not the nearer crate) is bound; --nearest takes
    the crate."""
    _kb_with_a_bin_concept(tmp_path)
    path = tmp_path / "both.toml"
    path.write_text(BIN_AND_CRATE)
    summary = goal_json(
        capsys, tmp_path, "face recycle-bin", "--scenario", str(path), "--actions", "paper"
    )
    assert summary["status"] == "succeeded" and summary["truth"]["object"] == "recycle-bin"
    bind = next(s for s in summary["steps"] if s["kind"] == "bind")
    assert "matches the labelled concept's shape" in bind["summary"]
    nearest = goal_json(
        capsys, tmp_path, "face recycle-bin", "--scenario", str(path), "--actions", "paper",
        "--nearest",
    )  # fmt: skip
    assert nearest["truth"]["object"] == "crate"
    bind = next(s for s in nearest["steps"] if s["kind"] == "bind")
    assert "stand-in" in bind["summary"]


def test_goal_on_a_label_nobody_gave_is_refused_with_the_labels(capsys, tmp_path):
    url = _kb_with_a_bin_concept(tmp_path)
    code, out, err = run(capsys, "goal", "face chair", "--db", url, "--actions", "paper", "--json")
    assert code == 2 and "chair" in err and "Traceback" not in err
