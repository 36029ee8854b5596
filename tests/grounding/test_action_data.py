"""Babble steps from tick records: segmentation, z_t / z_{t+1} / delta, and a stored run = live."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from grounding.actions.action_data import (
    LOC_SOURCE,
    ActionDataError,
    TickLog,
    TickRecorder,
    step_bounds,
    steps_from_log,
    tick_log_from_kb,
)
from kb.ontology import Run
from kb.store import KnowledgeBase
from ontogeny.experience import Experience
from ontogeny.learning import learn_run


def _log(
    commands: list[tuple[float, float]], obs: list[tuple[int, int, float, float, float, float]]
) -> TickLog:
    k = len(commands)
    o = np.array(obs, dtype=np.float64).reshape(-1, 6)
    u = np.array(commands, dtype=np.float64)
    return TickLog(
        t=np.round(np.arange(k) * 0.1, 9),
        drive=u[:, 0],
        turn=u[:, 1],
        pose=np.column_stack((np.arange(k) * 0.01, np.zeros(k), np.full(k, 0.5))),
        obs_tick=o[:, 0].astype(np.int64),
        obs_tracker=o[:, 1].astype(np.int64),
        obs_angle=o[:, 2],
        obs_dist=o[:, 3],
        obs_loc=o[:, 4:6],
    )


A, B, C = (0.2, 0.0), (0.0, -0.4), (-0.2, 0.4)


def test_steps_hold_one_command_for_the_hold_and_start_where_it_started():
    # tick 0 has no command; A for 20 ticks (two babble periods), B for 5 (cut short), C for 10.
    commands = [(0.0, 0.0)] + [A] * 20 + [B] * 5 + [C] * 10
    log = _log(commands, [(0, 1, 90.0, 1.0, 2.0, 2.0)])
    assert step_bounds(log, 1.0) == [(0, 10), (10, 20), (25, 35)]


def test_a_sample_pairs_the_percepts_at_a_steps_two_ends():
    commands = [(0.0, 0.0)] + [B] * 10 + [A] * 10
    obs = [
        (0, 1, 80.0, 1.0, 2.0, 2.0),
        (10, 1, 100.0, 1.0, 2.0, 2.0),
        (0, 2, 30.0, 0.5, 1.0, 1.0),  # tracker 2 is gone by tick 10: not perceived
        (10, 3, 60.0, 0.4, 3.0, 3.0),
        (20, 3, 60.0, 0.2, 3.1, 3.0),
    ]
    steps = steps_from_log(_log(commands, obs))
    # tracker 1 starts both steps (it is not seen at the second's end), 2 the first, 3 the second
    assert steps.steps == 2 and len(steps) == 4
    by = {
        (float(t), int(tr)): i
        for i, (t, tr) in enumerate(zip(steps.t0, steps.tracker, strict=True))
    }
    first = by[(0.0, 1)]
    assert steps.delta("angle")[first] == pytest.approx(20.0)
    assert (steps.drive[first], steps.turn[first]) == B
    gone = by[(0.0, 2)]
    assert np.isnan(steps.angle1[gone]) and np.isnan(steps.loc1[gone]).all()
    pushed = by[(1.0, 3)]
    assert steps.delta("dist")[pushed] == pytest.approx(-0.2)
    assert steps.delta("loc")[pushed] == pytest.approx([0.1, 0.0])
    assert steps.pose1[pushed, 0] - steps.pose0[pushed, 0] == pytest.approx(0.1)
    assert steps.loc_source == LOC_SOURCE


def test_no_babbling_gives_no_steps():
    log = TickRecorder().log()
    assert step_bounds(log) == []
    assert len(steps_from_log(log)) == 0


def test_a_stored_run_gives_the_same_samples_as_the_live_loop(tmp_path: Path):
    """The KB keeps what learning needs: the commands, rho's pose, each tracker's percepts."""
    live = TickRecorder()
    experience = Experience.in_world("push", seed=2)
    for frame, percepts, _ in experience.run(12.0):
        live.add(frame.t, frame.command, percepts)
    with KnowledgeBase.open(f"sqlite:///{tmp_path / 'kb.db'}") as kb:
        run = learn_run(kb, Experience.in_world("push", seed=2), 12.0)["run"]
        stored = tick_log_from_kb(kb, run)
    a, b = steps_from_log(live.log()), steps_from_log(stored)
    assert len(a) >= 3, "the bin placed at 3 s is tracked at the starts of several steps"
    for name in (
        "t0",
        "drive",
        "turn",
        "angle0",
        "angle1",
        "dist0",
        "dist1",
        "loc0",
        "loc1",
        "pose0",
    ):
        assert np.allclose(getattr(a, name), getattr(b, name), equal_nan=True, atol=1e-9), name


def test_a_stored_run_without_frames_is_refused(tmp_path: Path):
    with KnowledgeBase.open(f"sqlite:///{tmp_path / 'kb.db'}") as kb:
        run = kb.begin_run(Run("nothing", 0))
        with pytest.raises(ActionDataError, match=f"run {run} has no frames"):
            tick_log_from_kb(kb, run)


def test_loc_of_tau_is_the_eq14_pose_where_perception_gives_one():
    """A tracker matched to a concept has its own loc percept (Eq 14): it replaces the snapshot
    centre, and the record says which loc(tau) it holds."""
    from types import SimpleNamespace

    from kb.ontology import Percept
    from sim.sensors import MotorCommand, Pose

    def tick(t: float, eq14: bool) -> SimpleNamespace:
        snaps = (
            SimpleNamespace(tracker=1, center=(1.0, 1.0)),
            SimpleNamespace(tracker=2, center=(3.0, 3.0)),
        )
        percepts = [
            Percept(tr, t, n, v) for tr in (1, 2) for n, v in (("angle", 90.0), ("dist", 0.5))
        ]
        if eq14:
            percepts.append(Percept(1, t, "loc", (1.2, 0.9)))
        return SimpleNamespace(pose=Pose(0.0, 0.0, 0.0), snapshots=snaps, percepts=tuple(percepts))

    plain = TickRecorder()
    plain.add(0.0, MotorCommand(), tick(0.0, eq14=False))
    assert plain.log().loc_source == LOC_SOURCE
    both = TickRecorder()
    both.add(0.0, MotorCommand(), tick(0.0, eq14=True))
    log = both.log()
    assert log.loc_source == "eq14+snapshot-centre"
    by_tracker = dict(zip(log.obs_tracker.tolist(), log.obs_loc.tolist(), strict=True))
    assert by_tracker == {1: [1.2, 0.9], 2: [3.0, 3.0]}


def test_a_step_never_takes_its_loc_delta_across_two_sources():
    """loc(tau) by Eq 14 at a step's start and the snapshot centre at its end (or the other way)
    is no delta: the end's loc is not perceived; the samples say which source they had."""
    commands = [(0.0, 0.0)] + [A] * 10 + [B] * 10 + [C] * 10
    obs = [
        (0, 1, 90.0, 1.0, 2.0, 2.0),  # Eq 14
        (10, 1, 90.0, 0.8, 2.1, 2.0),  # Eq 14
        (20, 1, 90.0, 0.8, 2.3, 2.0),  # the centre: the view touched the scan's end
        (30, 1, 90.0, 0.8, 2.3, 2.0),  # the centre
    ]
    log = _log(commands, obs)
    log = TickLog(**{**log.__dict__, "obs_eq14": np.array([True, True, False, False])})
    steps = steps_from_log(log)
    assert len(steps) == 3
    assert steps.delta("loc")[0] == pytest.approx([0.1, 0.0])
    assert np.isnan(steps.loc1[1]).all() and np.isfinite(steps.dist1[1])
    assert steps.delta("loc")[2] == pytest.approx([0.0, 0.0])
    assert steps.eq14().tolist() == [True, True, False]
    assert steps.loc_source == "eq14+snapshot-centre"
    assert steps.take(np.array([True, True, False])).loc_source == "eq14+snapshot-centre"
    assert steps.take(np.array([True, False, True])).eq14().tolist() == [True, False]
