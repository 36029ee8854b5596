"""Wheel odometry: the motion the wheels executed, integrated with Thrun's odometry noise model.

The wheels turn as the motors command (the robot's kinematic control body), whether or not the
robot moves: a robot pushing against a wall spins its wheels and its odometry runs on, as on a
real robot. That, plus the random error of each reading, is why the robot must localize.

The noise is the odometry motion model of Thrun, Burgard and Fox, *Probabilistic Robotics*
(table 5.6): each tick's motion is split into a rotation, a translation and a rotation, and each
part is perturbed by a zero-mean Gaussian whose variance grows with the squared motion::

    rot1' = rot1 + N(alpha1 rot1^2 + alpha2 trans^2)
    trans' = trans + N(alpha3 trans^2 + alpha4 (rot1^2 + rot2^2))
    rot2' = rot2 + N(alpha1 rot2^2 + alpha2 trans^2)

It is applied once per tick (10 Hz), so the figures below are per tick: a robot standing still
reads no motion at all, and the error of a long run is a random walk.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.sensors import Odometry, Pose, wrap_angle


@dataclass(frozen=True)
class OdometryNoise:
    """The four alphas of Thrun's odometry model (variances per squared motion, per tick).

    Args:
        alpha1: rotation error from rotation, rad^2 per rad^2.
        alpha2: rotation error from translation, rad^2 per m^2.
        alpha3: translation error from translation, m^2 per m^2.
        alpha4: translation error from rotation, m^2 per rad^2.

    >>> OdometryNoise(alpha1=-1.0)
    Traceback (most recent call last):
    ...
    ValueError: alpha1 must be finite and >= 0, actual value: -1.0
    """

    alpha1: float = 0.02
    alpha2: float = 0.01
    alpha3: float = 0.01
    alpha4: float = 0.005

    def __post_init__(self) -> None:
        for name in ("alpha1", "alpha2", "alpha3", "alpha4"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be finite and >= 0, actual value: {value!r}")

    @classmethod
    def none(cls) -> OdometryNoise:
        """Noise-free odometry (it still slips: it reports the wheels, not the robot)."""
        return cls(0.0, 0.0, 0.0, 0.0)


class WheelOdometry:
    """The odometry's running account of the robot's pose, starting at ``start``.

    Args:
        start: the pose the odometry frame starts at (the robot's true start pose, in the
            simulator; only differences between readings mean anything).
        noise: the error model.
    """

    def __init__(self, start: Pose, noise: OdometryNoise | None = None) -> None:
        self.noise = noise if noise is not None else OdometryNoise()
        self.x = float(start.x)
        self.y = float(start.y)
        self.theta = wrap_angle(float(start.theta))

    def advance(self, trans: float, rot: float, rng: np.random.Generator) -> None:
        """Integrate one tick of wheel motion: ``trans`` m forward and ``rot`` rad turned.

        Draws three standard normals from ``rng`` on every call, moving or not, so the stream
        of random numbers does not depend on the motion.
        """
        n = self.noise
        e1, e2, e3 = rng.standard_normal(3).tolist()
        half = 0.5 * rot  # an arc is a half turn, a chord and a half turn
        hh = half * half
        tt = trans * trans
        rot_sigma = math.sqrt(n.alpha1 * hh + n.alpha2 * tt)
        heading = self.theta + half + e1 * rot_sigma
        trans += e2 * math.sqrt(n.alpha3 * tt + n.alpha4 * 2.0 * hh)
        self.x += trans * math.cos(heading)
        self.y += trans * math.sin(heading)
        self.theta = wrap_angle(heading + half + e3 * rot_sigma)

    def reading(self, t: float) -> Odometry:
        """The odometry message at time ``t``."""
        return Odometry(t, self.x, self.y, self.theta)
