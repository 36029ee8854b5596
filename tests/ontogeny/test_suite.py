"""The scene suite: scenes x seeds fanned out over processes, min / median / max per figure."""

from __future__ import annotations

from ontogeny.experiments.suite import FIGURES, SUITE_SCENES, run_suite, summarise


def test_summaries_skip_what_was_not_measured():
    assert summarise([0.5, None, 0.9, 0.7]) == {"min": 0.5, "median": 0.7, "max": 0.9}
    assert summarise([1, 2, 3, 4]) == {"min": 1.0, "median": 2.5, "max": 4.0}
    assert summarise([None, float("nan")]) == {"min": None, "median": None, "max": None}


def test_the_suite_covers_the_issues_scenes():
    for scene in ("hall", "corridor", "walking", "empty-room", "recycle-bin", "clutter", "push"):
        assert scene in SUITE_SCENES
    assert sum(s.startswith("random(") for s in SUITE_SCENES) >= 3


def test_a_small_suite_over_two_processes():
    progress = []
    result = run_suite(
        ["recycle-bin", "walking"],
        seeds=[0, 1, 2],
        seconds=5.0,
        workers=2,
        on_done=lambda done, total, r: progress.append((done, total, r["scene"])),
    )
    assert [p[:2] for p in progress] == [(k, 6) for k in range(1, 7)]
    walking = result["scenes"]["walking"]
    assert [r["seed"] for r in walking["runs"]] == [0, 1, 2]
    assert set(walking["figures"]) == set(FIGURES)
    people = walking["figures"]["people_recall"]
    assert people["min"] <= people["median"] <= people["max"]
    assert result["scenes"]["recycle-bin"]["figures"]["people_recall"]["median"] is None
    assert set(result["targets_met"]) >= {"loc_err_max_m", "spurious_trackers_per_10k_scans"}


def test_the_test_split_is_seeds_100_to_109_of_every_built_in_scene_and_30_random_rooms():
    import pytest

    from ontogeny.experiments.suite import SuiteError, split_trials
    from sim.scenario import SCENARIO_NAMES

    test = split_trials("test")
    built_in = {(t.scene, t.seed) for t in test if t.scene in SCENARIO_NAMES}
    assert built_in == {(s, k) for s in SCENARIO_NAMES for k in range(100, 110)}
    randoms = [(t.scene, t.seed) for t in test if t.scene not in SCENARIO_NAMES]
    assert randoms == [(f"random({k})", 100) for k in range(100, 130)]
    dev = split_trials("dev")
    assert {(t.scene, t.seed) for t in dev} == {(s, k) for s in SUITE_SCENES for k in (0, 1, 2)}
    assert not {t.scene for t in dev if t.scene.startswith("random(")} & {s for s, _ in randoms}
    assert not {t.seed for t in dev} & {t.seed for t in test}
    with pytest.raises(SuiteError, match="the test split's seeds are 100-109, actual value: 2"):
        split_trials("test", [2])
    with pytest.raises(SuiteError, match="actual value: 'random\\(1\\)'"):
        split_trials("test", None, ["random(1)"])


def test_a_small_test_split_run_names_its_split_and_seeds():
    from ontogeny.experiments.suite import split_trials

    runs = split_trials("test", [100, 101], ["recycle-bin", "random(100)"])
    result = run_suite(seconds=3.0, workers=1, runs=runs, split="test")
    assert result["split"] == "test" and result["seeds"] == [100, 101]
    assert result["scenes"]["recycle-bin"]["seeds"] == [100, 101]
    assert result["scenes"]["random(100)"]["seeds"] == [100]


def test_a_suite_run_changes_the_settings_it_is_told_to():
    import pytest

    from ontogeny.experiments.suite import SuiteError, configured

    config = configured((("snapshots.beam.on", True), ("motion.scans", 0)))
    assert config.snapshots.beam.on is True and config.motion.scans == 0
    assert configured(()).snapshots.beam.on is False  # the default: the ever-clear test
    with pytest.raises(SuiteError, match="a setting is a field of PerceptionConfig, actual value"):
        configured((("motion.no_such_rule", 1),))
    # the runs take them: with the recent scans' test off, walking's people are missed more
    # often (they walk onto floor the map has not seen clear); the result names the change
    off = run_suite(
        ["walking"], seeds=[0], seconds=20.0, workers=1, overrides=[("motion.scans", 0)]
    )
    on = run_suite(["walking"], seeds=[0], seconds=20.0, workers=1)
    assert off["overrides"] == {"motion.scans": 0} and on["overrides"] == {}
    recall = [r["scenes"]["walking"]["runs"][0]["people_recall"] for r in (off, on)]
    assert recall[0] < recall[1]
