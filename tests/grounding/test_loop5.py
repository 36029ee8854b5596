"""The whole perception pipeline on real data: the DP-SLAM loop5 log, through sim.replay."""

from __future__ import annotations

import numpy as np
import pytest

from grounding.map.consistency import ConsistencyMeter
from grounding.pipeline import Perception
from sim.replay import Replay


@pytest.fixture(scope="module")
def loop5_run(loop5_path):
    replay = Replay(loop5_path)
    frame = replay.reset()
    perception = Perception(frame.odometry.pose)  # the map frame is the log's first pose
    meter = ConsistencyMeter(perception.grid)
    poses, odometry = [], []
    while True:
        poses.append(perception.update(frame).pose)
        odometry.append(frame.odometry.pose)
        try:
            frame = replay.step()
        except EOFError:
            break
    perception.finish()
    return len(replay), perception, meter, np.array(poses), np.array(odometry)


def test_the_pipeline_runs_through_the_whole_log(loop5_run):
    frames, perception, meter, poses, _ = loop5_run
    assert frames == 551 and perception.frames == frames == meter.scans
    assert np.isfinite(poses).all()
    # the robot drives ~56 m around the loop, about 0.11 m between scans
    steps = np.hypot(*np.diff(poses[:, :2], axis=0).T)
    assert 45.0 < steps.sum() < 70.0


def test_the_map_is_consistent_and_almost_nothing_is_dynamic(loop5_run):
    _, _, meter, _, _ = loop5_run
    assert meter.counted > 0.8 * 550 * 100
    assert meter.consistency >= 0.95
    assert meter.dynamic_share < 0.01


def test_scan_matching_is_what_keeps_the_map_consistent(loop5_run, loop5_path):
    # the same log with the pose from odometry alone: the map smears, its scans disagree, and
    # walls seen again land in space once seen clear (dynamic)
    from grounding.localization.localizer import LocalizerConfig
    from grounding.pipeline import PerceptionConfig

    _, _, matched, _, _ = loop5_run
    odometry_only = LocalizerConfig(iterations=0, refine_iterations=0, search_steps=0)
    replay = Replay(loop5_path)
    frame = replay.reset()
    perception = Perception(frame.odometry.pose, PerceptionConfig(localizer=odometry_only))
    meter = ConsistencyMeter(perception.grid)
    for _ in range(len(replay) - 1):
        perception.update(frame)
        frame = replay.step()
    assert meter.consistency < matched.consistency - 0.02
    assert meter.dynamic_share > 0.05 > 10 * matched.dynamic_share
