"""Percepts of Eq 6 and 7 and the robot's loc and head."""

from __future__ import annotations

import numpy as np
import pytest

from grounding.percepts import angle_of, dist_of, robot_percepts, tracker_percepts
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


def test_default_dist_averages_three_support_beams_against_noise() -> None:
    rng = np.random.default_rng(0)
    # A flat face 1 m ahead seen by 30 beams, 1 cm noise: Eq 7 reads short, the window less so.
    bearings = np.radians(np.arange(75, 105) - 90.0)
    true = 1.0 / np.cos(bearings)
    support = tuple(range(75, 105))
    plain, smooth = [], []
    for _ in range(400):
        ranges = np.zeros(181)
        ranges[75:105] = true + rng.normal(0, 0.01, true.size)
        plain.append(dist_of(support, ranges, window=1) - 1.0)
        smooth.append(dist_of(support, ranges) - 1.0)
    assert np.mean(np.abs(plain) <= 0.02) < 0.95
    assert np.mean(np.abs(smooth) <= 0.02) > 0.99
    assert abs(np.mean(smooth)) < abs(np.mean(plain)) / 2
    # Short supports are averaged whole.
    assert dist_of((3, 4), np.array([0, 0, 0, 1.0, 2.0])) == 1.5
    with pytest.raises(ValueError, match="window must be >= 1, actual value: 0"):
        dist_of((3,), np.ones(5), window=0)
