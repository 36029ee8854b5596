"""Percepts (Eq 6, 7): a tracker's support, angle and dist at a tick; the robot's loc and head.

``angle`` is the mean support index (beam-index degrees, 90 straight ahead); ``dist`` is the least
range over the support, in metres. The robot's own percepts have subject ``kb.ontology.ROBOT``.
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


def dist_of(support: Sequence[int], ranges: np.ndarray) -> float:
    """Eq 7: the least range over the support, m."""
    if not support:
        raise ValueError("a percept needs a non-empty support, actual support: ()")
    return float(np.min(ranges[np.asarray(support, dtype=np.int64)]))


def robot_percepts(t: float, pose: Pose) -> tuple[Percept, Percept]:
    """loc_t(rho) = (x, y) and head_t(rho) = theta (radians) of the estimated pose."""
    return (
        Percept(ROBOT, t, "loc", (float(pose.x), float(pose.y))),
        Percept(ROBOT, t, "head", float(pose.theta)),
    )


def tracker_percepts(
    t: float, tracker: int, support: Sequence[int], ranges: np.ndarray
) -> tuple[Percept, Percept, Percept]:
    """supp_t(tau), angle_t(tau) and dist_t(tau) of tracker ``tracker`` at time ``t``.

    >>> [str(p) for p in tracker_percepts(1.5, 3, (89, 90, 91), np.full(181, 2.0))]
    ['supp_1.5(tau3) = (89, 90, 91)', 'angle_1.5(tau3) = 90', 'dist_1.5(tau3) = 2']
    """
    supp = tuple(int(i) for i in support)
    return (
        Percept(tracker, t, "supp", supp),
        Percept(tracker, t, "angle", angle_of(supp)),
        Percept(tracker, t, "dist", dist_of(supp, ranges)),
    )
