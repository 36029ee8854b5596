"""``ontogeny eval actions``: the experiment end to end on a small budget, and its bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from grounding.loop import Hold
from kb.store import KnowledgeBase
from ontogeny.cli import main
from ontogeny.experience import Experience
from ontogeny.learning import learn_run
from sim.sensors import STOP

KEYS = {
    "actions",
    "seeds",
    "stable_share",
    "simulated_minutes",
    "learn_s",
    "collect_realtime_factor",
    "pushability",
}
ACTION_KEYS = {
    "percept",
    "behaviour",
    "epsilon",
    "epsilon_prime",
    "context",
    "control",
    "utility",
    "precision",
    "recall",
    "repeatability",
}


@pytest.mark.slow
def test_a_small_experiment_learns_the_turning_actions_and_stores_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    url = f"sqlite:///{tmp_path / 'kb.db'}"
    code = main(
        [
            "eval",
            "actions",
            "--seeds",
            "1",
            "--split",
            "dev",
            "--minutes",
            "4",
            "--workers",
            "1",
            "--json",
            "--db",
            url,
            "--out",
            str(tmp_path / "out"),
            "--loc-source",
            "snapshot-centre",  # Eq 14's loc needs 20 s of shape learning first
        ]  # fmt: skip
    )
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    assert set(result) >= KEYS
    assert result["seeds"] == [0] and result["split"] == "dev"
    assert result["simulated_minutes"] == pytest.approx(4.0, abs=0.2)
    assert result["actions"] and all(set(a) >= ACTION_KEYS for a in result["actions"])
    assert all({"drive", "turn"} == set(a["control"]) for a in result["actions"])
    assert all(
        {"percept", "relation", "value"} == set(c) for a in result["actions"] for c in a["context"]
    )
    by = {(a["percept"], a["behaviour"]): a for a in result["actions"]}
    assert by[("angle", "up")]["control"] == {"drive": 0.0, "turn": -0.4}
    assert by[("angle", "down")]["control"] == {"drive": 0.0, "turn": 0.4}
    assert result["loc_source"] == "snapshot-centre"
    assert set(result["window_targets"]) == {
        "II_angle_window_containing_90",
        "III_angle_window_containing_90",
        "III_dist_bound_in_0.2_0.3",
    }
    assert "episodes" in result["pushability_unit"]
    # episodes whose answer hangs on motion only odometry saw are counted apart
    assert "unjudged" in result["pushability_unit"]
    assert result["pushability_rule"] == "with-robot"  # the stand-in's rule
    # 4 minutes with the stand-in learn no push, so no episode can be judged and the result says
    # so (the pooling itself: test_babbling_only_pushability_leaves_out_push_trials)
    assert result["push_trials_per_seed"] > 0
    assert not any(a["percept"] == "loc" for a in result["actions"])
    assert result["pushability"] == [] and result["pushability_babbling_only"] == []
    assert "no push action" in result["pushability_note"]
    assert "every seed" in result["pushability_note"]
    assert "snapshot circle" in result["loc_source_note"]
    assert Path(result["png"]).is_file()
    with KnowledgeBase.open(url, create=False) as kb:
        _, rows = kb.query("SELECT percept, behaviour, drive, turn FROM v_actions")
        assert ("angle", "up", 0.0, -0.4) in rows
        assert len(rows) == len(result["actions"])


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--seeds", "0"], "--seeds must be from 1"),
        (["--minutes", "-1"], "--minutes must be a positive number"),
        (["--trial-seconds", "1"], "--trial-seconds must be from 3"),
        (["--workers", "0"], "--workers must be a positive number"),
        (["--runs", "x,2"], "--runs must be run ids separated by commas"),
        (["--loc-source", "centroid"], "--loc-source must be one of eq14, snapshot-centre"),
        (["--split", "train"], "--split must be one of dev, test, actual value: 'train'"),
        (["--first-seed", "3"], "the test split's seeds are 1000 to"),
        (["--split", "dev", "--first-seed", "998"], "the dev split's seeds are 0 to 999"),
    ],
)
def test_bad_options_are_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
):
    code = main(["eval", "actions", "--db", f"sqlite:///{tmp_path / 'kb.db'}", *args])
    assert code == 2
    assert message in capsys.readouterr().err


def test_learning_from_stored_runs_says_why_when_there_is_nothing_to_learn(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    url = f"sqlite:///{tmp_path / 'kb.db'}"
    with KnowledgeBase.open(url) as kb:
        still = learn_run(kb, Experience.in_world("empty-room", seed=0, driver=Hold(STOP)), 3.0)
        pushed = learn_run(kb, Experience.in_world("push", seed=1), 12.0)
    # A run with no object: no babble step began with a tracked object.
    assert main(["eval", "actions", "--db", url, "--runs", str(still["run"])]) == 2
    assert "no babble step began with a tracked object" in capsys.readouterr().err
    # A run with a few steps on the bin: learned from the KB alone; too little to keep an action,
    # and each description says why.
    assert main(["eval", "actions", "--db", url, "--runs", str(pushed["run"]), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["samples"] > 0 and result["loc_source"] == "snapshot-centre"
    assert result["dropped"] and all(d["reason"] for d in result["dropped"])
    assert main(["eval", "actions", "--db", url, "--runs", "99"]) == 2
    assert "no run 99 in the knowledge base" in capsys.readouterr().err


def test_a_trackers_concept_is_its_shapes_nearest_membership(tmp_path: Path):
    """Where concepts exist (issue 9), push records of stored runs are keyed by concept id."""
    from kb.ontology import Concept, Membership, Shape, SituatedView
    from ontogeny.experiments.actions import tracker_concepts

    with KnowledgeBase.open(f"sqlite:///{tmp_path / 'kb.db'}") as kb:
        run = learn_run(kb, Experience.in_world("push", seed=1), 6.0)["run"]
        tracker = kb.trackers(run)[0].id
        assert tracker_concepts(kb, run) == {}
        view = SituatedView(tracker, 4.0, (1.0, 1.0), 0.0, (88, 89, 90), (1.0,) * 181)
        near, far = kb.assert_shapes(run, [Shape(tracker, (view,), 0.0)] * 2)
        c_near, c_far = kb.assert_concepts([Concept("shape", near), Concept("shape", far)])
        kb.assert_memberships([Membership(near, c_far, 0.05), Membership(far, c_near, 0.01)])
        assert tracker_concepts(kb, run) == {tracker: c_near}


def test_moved_share_interval_is_wilson_and_narrows_with_episodes() -> None:
    from ontogeny.experiments.actions import moved_share_ci95

    assert moved_share_ci95(0, 0) is None
    few, many = moved_share_ci95(1, 3), moved_share_ci95(100, 300)
    assert few == pytest.approx([0.0615, 0.7923], abs=1e-4)  # Wilson, z = 1.96
    assert many[0] > few[0] and many[1] < few[1]
    assert moved_share_ci95(0, 18)[0] == 0.0 and moved_share_ci95(0, 18)[1] < 0.2


def test_babbling_only_pushability_leaves_out_push_trials() -> None:
    from types import SimpleNamespace

    from kb.pushability import Pushability
    from ontogeny.experiments.actions import pooled_babbled

    seeds = [
        SimpleNamespace(  # pushability pools babbled and push-trial episodes; babbled is a part
            pushability=(Pushability("crate", 10, 1, "truth"), Pushability("bin", 8, 8, "truth")),
            babbled=(Pushability("crate", 2, 1, "truth"),),
        ),
        SimpleNamespace(pushability=(), babbled=(Pushability("crate", 3, 0, "truth"),)),
    ]
    rows = pooled_babbled(seeds)  # type: ignore[arg-type]
    assert [(r["label"], r["pushes"], r["moved"], r["pushable_truth"]) for r in rows] == [
        ("crate", 5, 1, False)
    ]
    assert rows[0]["moved_share"] == 0.2 and rows[0]["moved_share_ci95"][0] < 0.2


def test_pushability_note_names_the_seeds_that_learned_no_push() -> None:
    from types import SimpleNamespace

    from ontogeny.experiments.actions import pushability_note

    def seed(n: int, push: object | None) -> SimpleNamespace:
        return SimpleNamespace(seed=n, learning=SimpleNamespace(find=lambda *_: push))

    assert pushability_note([seed(0, object()), seed(1, object())]) == ""
    note = pushability_note([seed(0, object()), seed(3, None)])  # type: ignore[list-item]
    assert "seeds [3]" in note and "no push action" in note
    assert "every seed" in pushability_note([seed(2, None)])  # type: ignore[list-item]


def test_an_unjudged_episode_appears_in_the_pushability_report() -> None:
    """A crate push the robot could not judge (its advance seen by odometry alone, perceived as
    moved) is counted in the report: in the episodes, the all-episode share, the truth column and
    the kind's target, though the judged share leaves it out."""
    from types import SimpleNamespace

    import numpy as np

    from grounding.actions.action_data import Steps
    from grounding.actions.learning import LearningConfig
    from grounding.actions.pushability import push_records
    from ontogeny.experiments.actions import _true_moves, pooled_pushability, pushability_targets
    from tests.grounding.test_stalled_push import PUSH, _pushed

    blind = _pushed(0.2, 0.2, 0.2)  # perceived moving, only odometry saw it: unjudged
    stalled = _pushed(0.0, 0.0, 0.0)  # the scan saw the robot stall: judged, not moved
    stalled = Steps(**{**stalled.__dict__, "group": np.ones(3, dtype=np.int64)})
    steps = Steps.concat([blind, stalled])
    still = np.full((100, 2), 2.0)  # the crate's true centroid never moved
    trials = [SimpleNamespace(kind="crate", object_xy=still)] * 2
    kinds = ["crate"] * len(steps)
    seed = SimpleNamespace(
        pushability=push_records(steps, PUSH, kinds, source="truth"),
        true_moves=_true_moves(steps, PUSH, trials, LearningConfig(), kinds),
    )
    (row,) = pooled_pushability([seed])  # type: ignore[list-item]
    assert (row["label"], row["episodes"], row["judged"], row["unjudged"]) == ("crate", 2, 1, 1)
    assert row["unjudged_moved"] == 1 and row["moved_share"] == 0.0  # judged only: 0 of 1
    assert row["moved_share_all"] == 0.5  # with the unjudged one, as perceived
    assert row["true_moved_share"] == 0.0 and row["true_moved_share_unjudged"] == 0.0
    assert row["target_met"] is False  # heavy <= 10 %, over every episode
    assert pushability_targets([row])["failing"] == ["crate"]
