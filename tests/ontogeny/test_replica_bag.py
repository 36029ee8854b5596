"""``ontogeny perceive --bag`` on the wheelchair bag's replica: a ROS 1 bag our writer makes of
``sim.replica``'s corridors, off-centre laser (0.85 m ahead, 0.24 m left, turned 42 degrees; 768
beams over 270 degrees, 7.5 Hz, +inf, NaN and the chair's own 0 readings), a robot at 1 m/s
turning a corner, a person walking past."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ontogeny.cli import main
from ontogeny.experience import Experience
from ontogeny.recording import Recording
from sim.bag_writer import write_bag
from sim.replica import corridor_loop

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def replica():
    # 20 s from 12 m along the south corridor: 8.6 m to its end, the corner, 10 m north; a
    # person walking the other way passes the robot at about 1.5 m
    return corridor_loop(20.0, seed=0, start=12.0)


@pytest.fixture(scope="module")
def bag(replica, tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("replica") / "wheelchair"
    return write_bag(path, replica.frames, ros=1, mount=replica.config.mount)


def test_perceive_bag_on_the_replica_keeps_the_path_and_sees_few_dynamic_readings(
    replica, bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["perceive", "--bag", str(bag), "--out", str(tmp_path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["scans"] == len(replica.frames)
    assert summary["bag"]["laser_mount"] == pytest.approx(list(replica.config.mount), abs=1e-6)
    assert summary["laser"]["n_beams"] == 768
    assert summary["dynamic_share"] < 0.05  # the person's readings, about 1.6 %
    assert summary["trackers"] >= 1  # the person
    # the estimated laser path against the truth (the map frame is the first odometry pose,
    # which the replica starts at the truth): within 10 cm over the 20 m driven (0.5 %);
    # the drifting odometry alone is 13 cm off by the end
    est = np.array(
        [tuple(p.pose) for _f, p, _t in Experience.from_recording(Recording(bag, "bag")).run()]
    )
    err = np.hypot(*(est[:, :2] - replica.laser[: len(est), :2]).T)
    assert len(est) == len(replica.frames)
    assert err.max() < 0.10
