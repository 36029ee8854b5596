"""The wheelchair bag's replica (``sim.replica``): its laser, its mount, its path and its people."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.errors import ScenarioError
from sim.replica import LoopConfig, _walls, corridor_loop
from sim.sensors import Pose


@pytest.fixture(scope="module")
def run():
    return corridor_loop(8.0, seed=3, start=17.0)


def test_the_laser_is_the_wheelchairs(run) -> None:
    c = run.config
    scan = run.frames[0].scan
    assert scan.n == 768 and scan.range_max == 11.0
    assert math.degrees(scan.angle_max - scan.angle_min) == pytest.approx(270.0)
    assert len(run.frames) == 61  # 7.5 Hz for 8 s
    assert run.frames[1].t == pytest.approx(1 / 7.5)
    r = np.stack([np.asarray(f.scan.ranges) for f in run.frames])
    assert (r[:, : c.self_beams] == 0).all()  # the chair's own frame
    assert 0.01 < np.isnan(r).mean() < 0.04
    assert np.isposinf(r).any()  # beyond range: +inf
    finite = r[np.isfinite(r) & (r > 0)]
    assert finite.max() < 11.0


def test_the_laser_sits_on_the_base_as_mounted_and_the_base_drives_the_loop(run) -> None:
    c = run.config
    for base, laser in zip(run.base, run.laser, strict=True):
        assert tuple(Pose(*base).compose(c.mount)) == pytest.approx(tuple(laser))
    steps = np.hypot(*np.diff(run.base[:, :2], axis=0).T)
    assert steps == pytest.approx(c.speed / c.rate, rel=0.01)  # 1 m/s (the arc's chords)
    assert np.ptp(np.unwrap(run.base[:, 2])) > math.radians(80)  # it turned a corner
    # the odometry drifts from the truth, but not by much
    odo = np.array([tuple(f.odometry.pose) for f in run.frames])
    gap = np.hypot(*(odo[:, :2] - run.base[:, :2]).T)
    assert gap[0] == 0.0 and 0.0 < gap[-1] < 0.5


def test_returns_lie_on_the_walls_or_on_people(run) -> None:
    walls = _walls(run.config)
    k = 30
    scan = run.frames[k].scan
    x, y, th = run.laser[k]
    r = np.asarray(scan.ranges, dtype=np.float64)
    ok = np.isfinite(r) & (r > 0)
    a = th + scan.bearings()[ok]
    pts = np.column_stack([x + r[ok] * np.cos(a), y + r[ok] * np.sin(a)])
    p, q = walls[:, :2], walls[:, 2:]
    d = q - p
    t = np.clip(((pts[:, None, :] - p) * d).sum(-1) / (d * d).sum(-1), 0, 1)
    to_wall = np.hypot(*(pts[:, None, :] - (p + t[..., None] * d)).transpose(2, 0, 1)).min(1)
    to_people = (
        np.hypot(*(pts[:, None, :] - run.people[k][None]).transpose(2, 0, 1)).min(1)
        - run.config.person_radius
    )
    assert (np.minimum(to_wall, np.abs(to_people)) < 0.05).mean() > 0.999


def test_a_bad_building_is_one_error() -> None:
    with pytest.raises(ScenarioError, match="length, depth > 2 \\* width, actual values"):
        LoopConfig(width=13.0)
    with pytest.raises(ScenarioError, match="seconds must be positive, actual value: 0"):
        corridor_loop(0.0)
