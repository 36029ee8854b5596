"""Percepts (Eq 6, 7): a tracker's support, angle and dist at a tick; the robot's loc and head.

``angle`` is the mean support index (beam-index degrees, 90 straight ahead); ``dist`` is the least
range over the support, in metres. The robot's own percepts have subject ``kb.ontology.ROBOT``.

Eq 7 takes the least of noisy readings, which reads short by about two noise deviations on an
object many beams see at nearly the same range (a round bin up close: with 1 cm noise, one tick
in fifteen reads more than 2 cm short). So ``dist`` is by default the least of the readings
averaged over ``window`` = 3 neighbouring support beams (noise / sqrt 3; a corner's apex reads
about 1 cm long at 1 m); ``window=1`` is Eq 7 exactly.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from kb.ontology import ROBOT, Percept
from sim.sensors import Pose


def angle_of(support: Sequence[int]) -> float:
    """Eq 6: the mean of the support's beam indices.

    >>> angle_of((88, 89, 90, 91))
    89.5
    """
    if not support:
        raise ValueError("a percept needs a non-empty support, actual support: ()")
    return float(sum(support)) / len(support)


DIST_WINDOW = 3
"""Support beams averaged before the minimum of Eq 7 (1: Eq 7 exactly)."""


def dist_of(support: Sequence[int], ranges: np.ndarray, window: int = DIST_WINDOW) -> float:
    """Eq 7: the least range over the support, m, after a running mean over ``window`` beams.

    The mean runs over consecutive support beams in support order; a support shorter than the
    window is averaged whole.

    >>> dist_of((10, 11, 12, 13), np.array([0.0] * 10 + [1.0, 1.3, 1.6, 1.9]), window=1)
    1.0
    >>> round(dist_of((10, 11, 12, 13), np.array([0.0] * 10 + [1.0, 1.3, 1.6, 1.9])), 6)
    1.3
    """
    if not support:
        raise ValueError("a percept needs a non-empty support, actual support: ()")
    if window < 1:
        raise ValueError(f"window must be >= 1, actual value: {window}")
    r = ranges[np.asarray(support, dtype=np.int64)]
    w = min(window, r.size)
    if w == 1:
        return float(r.min())
    sums = np.cumsum(np.concatenate(((0.0,), r)))
    return float((sums[w:] - sums[:-w]).min() / w)


def robot_percepts(t: float, pose: Pose) -> tuple[Percept, Percept]:
    """loc_t(rho) = (x, y) and head_t(rho) = theta (radians) of the estimated pose."""
    return (
        Percept(ROBOT, t, "loc", (float(pose.x), float(pose.y))),
        Percept(ROBOT, t, "head", float(pose.theta)),
    )


def tracker_percepts(
    t: float, tracker: int, support: Sequence[int], ranges: np.ndarray, window: int = DIST_WINDOW
) -> tuple[Percept, Percept, Percept]:
    """supp_t(tau), angle_t(tau) and dist_t(tau) of tracker ``tracker`` at time ``t``.

    >>> [str(p) for p in tracker_percepts(1.5, 3, (89, 90, 91), np.full(181, 2.0))]
    ['supp_1.5(tau3) = (89, 90, 91)', 'angle_1.5(tau3) = 90', 'dist_1.5(tau3) = 2']
    """
    supp = tuple(int(i) for i in support)
    return (
        Percept(tracker, t, "supp", supp),
        Percept(tracker, t, "angle", angle_of(supp)),
        Percept(tracker, t, "dist", dist_of(supp, ranges, window)),
    )
