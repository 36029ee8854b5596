"""The sensor contract: scans keep what the sensor gave, commands clip to the robot's limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.sensors import (
    MAX_DRIVE,
    MAX_TURN,
    N_BEAMS,
    Body,
    LaserScan,
    MotorCommand,
    Odometry,
    SensorFrame,
)


def test_beam_90_points_straight_ahead_and_0_to_the_right():
    scan = LaserScan(0.0, np.full(N_BEAMS, 8.0))
    bearings = scan.bearings()
    assert bearings[90] == pytest.approx(0.0, abs=1e-12)
    assert bearings[0] == pytest.approx(-math.pi / 2)
    assert bearings[180] == pytest.approx(math.pi / 2)
    assert scan.angle_max == pytest.approx(math.pi / 2)


def test_scan_ranges_are_float32_and_read_only():
    scan = LaserScan(0.0, [1.0, 2.0, 3.0])
    assert scan.ranges.dtype == np.float32
    with pytest.raises(ValueError):
        scan.ranges[0] = 5.0


def test_scan_keeps_nan_for_the_perceiver_to_clean():
    scan = LaserScan(0.0, [1.0, float("nan")])
    assert np.isnan(scan.ranges[1])
    assert scan == LaserScan(0.0, [1.0, float("nan")])


def test_scan_refuses_a_non_vector():
    with pytest.raises(ValueError, match=r"non-empty 1-D array, actual shape: \(2, 2\)"):
        LaserScan(0.0, np.ones((2, 2)))


@pytest.mark.parametrize(
    ("drive", "turn", "expected"),
    [
        (0.2, -0.4, (0.2, -0.4)),
        (3.0, 0.0, (MAX_DRIVE, 0.0)),
        (-3.0, 9.0, (-MAX_DRIVE, MAX_TURN)),
        (0.0, -9.0, (0.0, -MAX_TURN)),
    ],
)
def test_commands_beyond_the_limits_are_clipped(drive, turn, expected):
    command = MotorCommand(drive, turn)
    assert (command.drive, command.turn) == expected


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), "fast", None])
def test_a_non_finite_command_is_a_value_error(bad):
    with pytest.raises(ValueError, match=r"drive must be a finite number, actual value: "):
        MotorCommand(bad, 0.0)


def test_a_class_with_reset_and_step_is_a_body():
    class Still:
        def reset(self, *, seed=None):
            return self.step(MotorCommand())

        def step(self, command):
            return SensorFrame(0.0, LaserScan(0.0, [1.0]), Odometry(0.0, 0.0, 0.0, 0.0), command)

    assert isinstance(Still(), Body)
    assert Still().reset().command.is_stop


def test_a_trusted_scan_is_the_checked_one_and_read_only():
    ranges = np.linspace(0.5, 7.5, N_BEAMS).astype(np.float32)
    scan = LaserScan.trusted(0.3, ranges.copy(), -math.pi / 2, math.pi / 180, 0.02, 8.0)
    assert scan == LaserScan(0.3, ranges) and scan.n == N_BEAMS and scan.t == 0.3
    with pytest.raises(ValueError):
        scan.ranges[0] = 5.0
    with pytest.raises(AttributeError):  # frozen, as the checked one
        scan.t = 1.0  # type: ignore[misc]
