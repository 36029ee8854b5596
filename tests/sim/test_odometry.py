"""Wheel odometry: integration of the wheels' motion, and Thrun's noise model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.odometry import OdometryNoise, WheelOdometry, wrap_angle
from sim.sensors import Pose


def test_noise_free_odometry_integrates_an_arc() -> None:
    odo = WheelOdometry(Pose(1.0, 2.0, 0.0), OdometryNoise.none())
    rng = np.random.default_rng(0)
    for _ in range(50):  # 5 s at 0.2 m/s and 0.4 rad/s: a 0.5 m radius arc through 2 rad
        odo.advance(0.02, 0.04, rng)
    reading = odo.reading(5.0)
    assert reading.t == 5.0
    assert reading.theta == pytest.approx(2.0, abs=1e-12)
    # Chords of ticks as long as the arcs: the error is O(rot^2) per tick.
    assert reading.x == pytest.approx(1.0 + 0.5 * math.sin(2.0), abs=1e-3)
    assert reading.y == pytest.approx(2.0 + 0.5 * (1 - math.cos(2.0)), abs=1e-3)


def test_standing_still_reads_no_motion_even_with_noise() -> None:
    odo = WheelOdometry(Pose(1.0, 2.0, 3.0), OdometryNoise(0.5, 0.5, 0.5, 0.5))
    rng = np.random.default_rng(0)
    for _ in range(100):
        odo.advance(0.0, 0.0, rng)
    assert (odo.x, odo.y, odo.theta) == (1.0, 2.0, 3.0)


def test_the_noise_has_thruns_variances() -> None:
    noise = OdometryNoise(alpha1=0.04, alpha2=0.02, alpha3=0.03, alpha4=0.01)
    rng = np.random.default_rng(7)
    trans, rot = 0.05, 0.1
    samples = []
    for _ in range(20000):
        odo = WheelOdometry(Pose(0.0, 0.0, 0.0), noise)
        odo.advance(trans, rot, rng)
        samples.append((math.hypot(odo.x, odo.y), odo.theta))
    lengths, headings = np.array(samples).T
    half = rot / 2
    trans_sd = math.sqrt(noise.alpha3 * trans**2 + noise.alpha4 * 2 * half**2)
    rot_var = noise.alpha1 * half**2 + noise.alpha2 * trans**2
    assert lengths.mean() == pytest.approx(trans, abs=3 * trans_sd / math.sqrt(len(lengths)))
    assert lengths.std() == pytest.approx(trans_sd, rel=0.03)
    assert headings.mean() == pytest.approx(rot, abs=1e-3)
    assert headings.std() == pytest.approx(math.sqrt(2 * rot_var), rel=0.03)


def test_every_tick_draws_the_same_numbers_moving_or_not() -> None:
    a, b = np.random.default_rng(3), np.random.default_rng(3)
    WheelOdometry(Pose(0, 0, 0)).advance(0.0, 0.0, a)
    WheelOdometry(Pose(0, 0, 0)).advance(0.3, -0.2, b)
    assert a.random() == b.random()


def test_the_same_generator_state_gives_the_same_reading() -> None:
    def drive(seed: int) -> tuple[float, float, float]:
        odo, rng = WheelOdometry(Pose(0, 0, 0)), np.random.default_rng(seed)
        for _ in range(100):
            odo.advance(0.02, 0.01, rng)
        return odo.x, odo.y, odo.theta

    assert drive(1) == drive(1)
    assert drive(1) != drive(2)


def test_heading_is_wrapped() -> None:
    odo = WheelOdometry(Pose(0, 0, 3.0), OdometryNoise.none())
    odo.advance(0.0, 0.5, np.random.default_rng(0))
    assert odo.theta == pytest.approx(3.5 - 2 * math.pi)
    assert wrap_angle(math.pi) == pytest.approx(-math.pi)
    assert wrap_angle(-7.0) == pytest.approx(-7.0 + 2 * math.pi)


def test_a_negative_alpha_is_refused() -> None:
    with pytest.raises(ValueError, match=r"^alpha3 must be finite and >= 0, actual value: -0.1$"):
        OdometryNoise(alpha3=-0.1)
    with pytest.raises(ValueError, match=r"^alpha1 must be finite and >= 0, actual value: nan$"):
        OdometryNoise(alpha1=float("nan"))
