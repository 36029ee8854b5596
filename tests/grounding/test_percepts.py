"""Percepts of Eq 6 and 7 and the robot's loc and head."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.objects.percepts import angle_of, dist_of, robot_percepts, tracker_percepts
from kb.ontology import ROBOT
from sim.sensors import Pose


def test_angle_is_the_mean_support_index_and_dist_the_least_range() -> None:
    ranges = np.linspace(1.0, 3.0, 181)
    ranges[95] = 0.7
    support = (90, 91, 95, 99)
    assert angle_of(support) == pytest.approx(93.75)
    assert dist_of(support, ranges, window=1) == 0.7  # Eq 7 exactly
    supp, angle, dist = tracker_percepts(4.2, 7, support, ranges, window=1)
    assert (supp.subject, supp.t, supp.name, supp.value) == (7, 4.2, "supp", support)
    assert (angle.name, angle.value) == ("angle", 93.75)
    assert (dist.name, dist.value) == ("dist", 0.7)
    assert isinstance(dist.value, float) and isinstance(angle.value, float)


def test_robot_percepts() -> None:
    loc, head = robot_percepts(1.0, Pose(3.0, 2.0, -0.5))
    assert (loc.subject, loc.name, loc.value) == (ROBOT, "loc", (3.0, 2.0))
    assert (head.subject, head.name, head.value) == (ROBOT, "head", -0.5)


def test_empty_support_is_an_error() -> None:
    with pytest.raises(ValueError, match="non-empty support"):
        angle_of(())


def test_default_dist_resists_noise_and_keeps_corners() -> None:
    rng = np.random.default_rng(0)
    # A flat face 1 m ahead seen by 30 beams, 1 cm noise: Eq 7 reads short, the fit much less.
    bearings = np.radians(np.arange(75, 105) - 90.0)
    true = 1.0 / np.cos(bearings)
    support = tuple(range(75, 105))
    plain, fitted = [], []
    for _ in range(400):
        ranges = np.zeros(181)
        ranges[75:105] = true + rng.normal(0, 0.01, true.size)
        plain.append(dist_of(support, ranges, window=1) - 1.0)
        fitted.append(dist_of(support, ranges) - 1.0)
    assert np.mean(np.abs(plain) <= 0.02) < 0.95
    assert np.mean(np.abs(fitted) <= 0.02) > 0.97
    assert abs(np.mean(fitted)) < abs(np.mean(plain)) / 2
    # A box's corner 2 m away, faces at 45 degrees: each beam off the apex reads ~3.5 cm longer.
    # The fit follows a face to the apex; a running mean would read it 2.3 cm long.
    apex = 2.0 + 0.035 * np.abs(np.arange(-6, 7))
    errors = [dist_of(range(13), apex + rng.normal(0, 0.01, 13)) - 2.0 for _ in range(400)]
    assert np.mean(np.abs(errors) <= 0.02) > 0.95
    assert dist_of(range(13), apex) == pytest.approx(2.0, abs=1e-12)


def test_dist_reference_fit_agrees_with_plain_python() -> None:
    def reference(r: list[float], window: int) -> float:
        n, w = len(r), window - 1
        best = math.inf
        for i in range(n):
            fits = []
            for lo, hi, centred in (
                (i - w, i, False),
                (i, i + w, False),
                (i - w // 2, i + w - w // 2, True),
            ):
                lo, hi = max(lo, 0), min(hi, n - 1)
                if hi - lo < 2:
                    continue
                xs = [k - i for k in range(lo, hi + 1)]
                ys = r[lo : hi + 1]
                b, a = np.polyfit(xs, ys, 1)
                var = sum((a + b * x - y) ** 2 for x, y in zip(xs, ys, strict=True)) / (len(xs) - 2)
                a = max(a, min(ys))  # never below the window's readings
                fits.append((var / 4.0 if centred else var, a))  # the centred line preferred
            if fits:
                best = min(best, min(fits)[1])
        return best

    rng = np.random.default_rng(3)
    for _ in range(50):
        n = int(rng.integers(3, 30))
        r = rng.uniform(0.5, 3.0, n)
        for window in (3, 5, 7):
            assert dist_of(range(n), r, window) == pytest.approx(
                reference(list(r), window), abs=1e-9
            )
    # A depth step at the support's end (an arm of an L in front of the other): no extrapolation.
    step = np.array([3.06, 3.05, 3.05, 3.04, 3.06, 3.04, 3.05, 2.60, 2.60])
    assert dist_of(range(9), step) == pytest.approx(2.60, abs=1e-9)
    # Short supports take Eq 7's minimum.
    assert dist_of((3, 4), np.array([0, 0, 0, 1.0, 2.0])) == 1.0
    with pytest.raises(ValueError, match="window must be >= 1, actual value: 0"):
        dist_of((3,), np.ones(5), window=0)


def test_angle_is_the_bearing_in_degrees_for_any_layout() -> None:
    from grounding.scan import ScanSpec

    wide = ScanSpec(768, -math.radians(135), math.radians(270) / 767)
    support = (383, 384)  # the two beams either side of straight ahead
    assert angle_of(support, wide) == pytest.approx(90.0)
    assert angle_of((0,), wide) == pytest.approx(-45.0)  # 135 degrees to the right
    assert angle_of((767,), wide) == pytest.approx(225.0)
    _, angle, _ = tracker_percepts(0.0, 1, (0, 1, 2), np.full(768, 2.0), spec=wide)
    assert angle.value == pytest.approx(-45.0 + 270 / 767)
    # the default laser: the mean support index, bit for bit
    for support in [(0,), (3, 4, 9), tuple(range(40, 97)), (179, 180)]:
        assert angle_of(support, ScanSpec()) == angle_of(support) == sum(support) / len(support)
