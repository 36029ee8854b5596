"""The beam model's test of dynamic readings, on hand-made maps: short readings, the pose's
uncertainty, unknown floor, and the switch in ``find_snapshots``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.map.beam_model import (
    BeamModelConfig,
    expected_known_range,
    short_posterior,
    short_readings,
    sigma_poses,
)
from grounding.map.static_map import ClearView
from grounding.objects.snapshots import SnapshotConfig, find_snapshots
from kb.errors import ConfigurationError
from sim.sensors import Pose

RES = 0.05
BEARINGS = np.radians(np.arange(181) - 90.0)
ON = BeamModelConfig(on=True)


def room(wall_x: float = 3.0, clear_x: float | None = None) -> ClearView:
    """A 10 x 10 m map from (-5, -5): every cell west of ``clear_x`` (default: the wall) seen
    clear, the cell column at ``wall_x`` occupied, the rest unknown."""
    n = int(10 / RES)
    ever_clear = np.zeros((n, n), dtype=np.bool_)
    log_odds = np.zeros((n, n), dtype=np.float32)
    wall = int(math.floor((wall_x + 5) / RES))
    clear = int(math.floor(((wall_x if clear_x is None else clear_x) + 5) / RES))
    ever_clear[:clear, :] = True
    log_odds[:clear, :] = -5.0
    log_odds[wall, :] = 3.0
    ever_clear[wall, :] = False
    return ClearView(ever_clear, log_odds, 0.0, -5.0, -5.0, RES)


def wall_ranges(pose: Pose, wall_x: float) -> np.ndarray:
    c = np.cos(pose.theta + BEARINGS)
    with np.errstate(divide="ignore"):
        r = (wall_x - pose.x) / c
    return np.where((c > 1e-9) & (r < 8.0), r, 8.0)


def test_the_posterior_is_high_well_short_of_the_map_and_low_near_it() -> None:
    assert short_posterior(1.0, 3.0, 8.0, ON) > 0.95
    assert short_posterior(2.98, 3.0, 8.0, ON) < 0.05  # within the hit's spread
    assert short_posterior(3.2, 3.0, 8.0, ON) == 0.0  # longer than expected is never short
    # the margin grows with the hit's spread
    wide = BeamModelConfig(on=True, sigma_hit=0.1)
    assert short_posterior(2.8, 3.0, 8.0, ON) > 0.9 > short_posterior(2.8, 3.0, 8.0, wide)


def test_readings_on_the_wall_are_static_and_an_object_in_front_is_dynamic() -> None:
    view = room()
    pose = Pose(0.0, 0.0, 0.0)
    ranges = wall_ranges(Pose(0.0, 0.0, 0.0), 3.01)
    assert not short_readings(view, pose, ranges, BEARINGS, 8.0, None, ON).any()
    ranges[85:96] = 1.5  # a person 1.5 m ahead
    ranges[100] = 3.0 / math.cos(math.radians(10)) - 0.03  # 3 cm short of the wall: noise
    dyn = short_readings(view, pose, ranges, BEARINGS, 8.0, np.diag([1e-4, 1e-4, 1e-5]), ON)
    assert np.flatnonzero(dyn).tolist() == list(range(85, 96))


def test_a_reading_past_an_occupied_cell_is_judged_where_it_ends() -> None:
    # the beam grazed a pillar's cell at 1 m (its cells a little wider than the pillar) and went
    # on: an object at 2 m in clear floor is short of the wall; one on the wall is not
    view = room()
    view.log_odds[int(math.floor((1.0 + 5) / RES)), int(math.floor(5 / RES))] = 3.0
    pose = Pose(0.0, 0.0, 0.0)
    b = np.array([0.0, 0.01])
    assert short_readings(view, pose, np.array([2.0, 3.0]), b, 8.0, None, ON).tolist() == [
        True,
        False,
    ]


def test_the_pose_uncertainty_explains_a_reading_past_a_wall_end() -> None:
    # a wall from y = 0.5 up at x = 3; the ray at bearing 9.3 deg from (0, 0) passes 1 cm below
    # its end, and the reading ends just by it, as it does when the heading is a little off:
    # certain of the pose, it is short of the far wall; uncertain, it is not
    view = room(wall_x=4.5)
    end = int(math.floor((3.0 + 5) / RES))
    j0 = int(math.floor((0.5 + 5) / RES))
    view.log_odds[end, j0:] = 3.0
    view.ever_clear[end, j0:] = False
    pose = Pose(0.0, 0.0, 0.0)
    bearing = math.atan2(0.49, 3.0)
    b = np.array([bearing - math.radians(1), bearing, bearing + math.radians(1)])
    ranges = np.array([8.0, math.hypot(3.0, 0.49) + 0.01, 8.0])
    assert short_readings(view, pose, ranges, b, 8.0, None, ON)[1]
    cov = np.diag([1e-4, 1e-4, math.radians(1.0) ** 2])
    assert not short_readings(view, pose, ranges, b, 8.0, cov, ON)[1]
    # the beam's width (its rays half a degree each side: ``beam_width``) explains it too
    wide = BeamModelConfig(on=True, beam_width=True)
    assert not short_readings(view, pose, ranges, b, 8.0, None, wide)[1]


def test_unknown_floor_at_the_end_explains_a_reading_but_not_before_it() -> None:
    # seen clear up to x = 1.0, then unknown, then seen clear again from 2.0 (a band the robot
    # never saw well): a reading ending at 2.5 passed the band, so it is short of the wall; a
    # reading ending in the band may be an unmapped surface
    view = room(wall_x=4.0)
    band = slice(int(math.floor((1.0 + 5) / RES)), int(math.floor((2.0 + 5) / RES)))
    view.ever_clear[band, :] = False
    view.log_odds[band, :] = 0.0
    pose = Pose(0.0, 0.0, 0.0)
    b = np.array([0.0, 0.01])
    r = np.array([2.5, 1.5])
    dyn = short_readings(view, pose, r, b, 8.0, None, ON)
    assert dyn.tolist() == [True, False]
    # the band counts from 0.1 m short of the reading on, not from where it begins (1.0)
    assert expected_known_range(view, pose, 0.0, 1.5, 0.1, 8.0) == pytest.approx(1.4, abs=0.051)


def test_a_lost_pose_finds_nothing_dynamic() -> None:
    view = room()
    pose = Pose(0.0, 0.0, 0.0)
    r = np.full(181, 8.0)
    r[90] = 1.0
    assert short_readings(view, pose, r, BEARINGS, 8.0, np.diag([1e-4, 1e-4, 1e-4]), ON)[90]
    lost = np.diag([0.3, 0.3, 1e-4])  # 0.77 m deviation
    assert not short_readings(view, pose, r, BEARINGS, 8.0, lost, ON).any()


def test_sigma_poses_spread_along_the_covariance() -> None:
    poses = sigma_poses(Pose(1.0, 2.0, 0.5), np.diag([0.04, 0.0, 0.01]))
    assert poses.shape == (7, 3)
    assert poses.mean(axis=0) == pytest.approx([1.0, 2.0, 0.5])
    assert np.ptp(poses[:, 0]) == pytest.approx(2 * math.sqrt(3.5) * 0.2)
    assert np.ptp(poses[:, 1]) == pytest.approx(0.0)
    assert sigma_poses(Pose(1.0, 2.0, 0.5), None).shape == (1, 3)


class ViewGrid:
    """A map offering only ``clear_view`` and the two point queries."""

    def __init__(self, view: ClearView) -> None:
        self.view = view

    def clear_view(self) -> ClearView:
        return self.view

    def _cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ij = np.floor((np.asarray(xy) - (-5.0)) / RES).astype(int)
        return ij[:, 0], ij[:, 1]

    def ever_clear_at(self, xy: np.ndarray) -> np.ndarray:
        return self.view.ever_clear[self._cells(xy)]

    def occupied_at(self, xy: np.ndarray) -> np.ndarray:
        return self.view.log_odds[self._cells(xy)] > 0.0


def test_find_snapshots_takes_the_beam_model_when_switched_on() -> None:
    # an object 4 cm in front of the wall at 2.5 m: the ever-clear test's one-cell margin calls
    # it static; the beam model sees it 4 cm short, within its hit's spread, and agrees; one
    # 30 cm in front is dynamic for both
    grid = ViewGrid(room())
    pose = Pose(0.0, 0.0, 0.0)
    ranges = wall_ranges(pose, 3.01)
    ranges[60:66] = 2.7 / np.cos(BEARINGS[60:66])
    for config in (SnapshotConfig(), SnapshotConfig(beam=ON)):
        snaps, dyn = find_snapshots(0.0, pose, ranges, BEARINGS, 8.0, grid, config)
        assert np.flatnonzero(dyn).tolist() == list(range(60, 66))
        assert len(snaps) == 1


def test_config_errors_name_the_rule_and_value() -> None:
    with pytest.raises(ConfigurationError, match="sigma_hit must be positive, actual value: 0"):
        BeamModelConfig(sigma_hit=0.0)
    with pytest.raises(ConfigurationError, match=r"p_dynamic must be in \(0, 1\], actual value: 2"):
        BeamModelConfig(p_dynamic=2)


@pytest.mark.slow
def test_the_pipeline_with_the_beam_model_tracks_a_placed_bin() -> None:
    # recycle-bin: the bin is put on floor seen clear at 10 s. With the recent scans' witness
    # off, only the first test can find it: the beam model does (and finds nothing else)
    from dataclasses import replace

    from grounding.objects.motion import MotionConfig
    from grounding.pipeline import PerceptionConfig
    from ontogeny.experiments.perception import run_perception

    base = PerceptionConfig(motion=MotionConfig(scans=0))
    beam = replace(base, snapshots=SnapshotConfig(beam=ON))
    run = run_perception("recycle-bin", 20.0, seed=0, config=beam)
    assert run.score.detection_recall > 0.95
    assert run.score.spurious_trackers == 0
    # a model whose hit spreads over metres calls nothing short: the bin goes unseen
    blind = replace(base, snapshots=SnapshotConfig(beam=BeamModelConfig(on=True, sigma_hit=2.0)))
    assert run_perception("recycle-bin", 20.0, seed=0, config=blind).score.detection_recall < 0.5
