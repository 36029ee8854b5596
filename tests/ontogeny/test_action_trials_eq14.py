"""The babbling trials' loc(tau) by Eq 14: trackers matched to learned shapes, loc from the match."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.actions.action_data import EQ14, LOC_SOURCE, ActionDataError, steps_from_log
from ontogeny.experiments import action_trials
from ontogeny.experiments.action_trials import TrialSpec, run_trial, trial_scenario
from sim.sensors import TICK

KINDS = ("box-medium", "crate")


@pytest.fixture(scope="module")
def two_shapes():
    """The shapes of two kinds only (learning all twelve takes 20 s), from their occasions."""
    from ontogeny.experiments.occasions import run_occasion
    from planner.binding import centred

    out = {}
    for kind in KINDS:
        occasion = run_occasion(kind, 0, action_trials.SHAPE_SEED, pose_seconds=0.0)
        out[kind] = centred(occasion.shape.in_object_frame())
    return out


@pytest.mark.slow
def test_a_trials_tracker_is_matched_to_its_kind_and_loc_comes_from_eq14(
    two_shapes, monkeypatch: pytest.MonkeyPatch
):
    monkeypatch.setattr(action_trials, "learn_kind_shapes", lambda: two_shapes)
    for index in (0, 7):  # a box-medium, a crate (trial_scenario of seed 0)
        spec = TrialSpec(0, index, 6.0)
        kind = trial_scenario(spec).objects[0].kind
        assert kind in KINDS
        result = run_trial(spec)
        on_object = [t for t, k in result.tracker_kind.items() if k == kind]
        assert on_object and all(result.tracker_concept.get(t) == kind for t in on_object)
        log = result.log
        eq14 = log.eq14()
        assert log.loc_source == EQ14 and eq14.any()
        # every loc is Eq 14's or not perceived (no snapshot-centre stand-in)
        assert np.isnan(log.obs_loc[~eq14]).all()
        # Eq 14's loc is on the object: within 3 cm of its true centre (a box: centre = centroid)
        truth = result.object_xy[log.obs_tick[eq14]]
        error = np.hypot(*(log.obs_loc[eq14] - truth).T)
        assert np.median(error) < 0.03, kind
        # only the steps' ticks (multiples of the hold) have Eq 14 poses
        t = log.t[log.obs_tick[eq14]]
        assert np.allclose(t, np.round(t)), "Eq 14 runs on the steps' ticks"
        steps = steps_from_log(log)
        assert steps.loc_source == EQ14 and steps.eq14().any()
        assert math.isclose(TICK, 0.1)


def test_the_stand_in_has_no_eq14_and_a_bad_source_is_a_clear_error():
    result = run_trial(TrialSpec(0, 1, 3.0, loc_source=LOC_SOURCE))
    assert result.log.loc_source == LOC_SOURCE and not result.log.eq14().any()
    assert result.tracker_concept == {}
    with pytest.raises(ActionDataError, match="loc\\(tau\\) comes from one of"):
        run_trial(TrialSpec(0, 1, 3.0, loc_source="centroid"))


def test_push_trials_bring_every_kind_against_the_robot_which_drives_ahead():
    from ontogeny.experiments.action_trials import (
        BABBLE_FROM,
        HEAVY_KINDS,
        PUSH_COMMAND,
        PUSHABLE_KINDS,
        push_specs,
    )

    specs = push_specs(3, 2, loc_source=LOC_SOURCE)
    assert [s.kind for s in specs] == [k for k in PUSHABLE_KINDS + HEAVY_KINDS for _ in range(2)]
    assert all(s.push and s.seed == 3 for s in specs)
    assert len({s.index for s in specs}) == len(specs)
    for spec in specs[:4]:
        assert trial_scenario(spec).objects[0].kind == spec.kind
    # a babbling trial is drawn as before: its kind and placement do not depend on the new fields
    plain = trial_scenario(TrialSpec(0, 5, 8.0))
    assert trial_scenario(TrialSpec(0, 5, 8.0, kind=None, push=False)) == plain
    result = run_trial(specs[0])
    log = result.log
    ahead = log.t > BABBLE_FROM + 1e-6
    assert np.all(log.drive[ahead] == PUSH_COMMAND.drive) and np.all(log.turn[ahead] == 0.0)
    assert np.all(log.drive[~ahead][1:] == 0.0)
    # the recycle bin was against the robot's front: driving ahead pushed it (truth: evaluation)
    xy = result.object_xy
    start = int(round(BABBLE_FROM / TICK))
    assert specs[0].kind == "recycle-bin"
    assert math.dist(xy[start], xy[-1]) > 0.3
