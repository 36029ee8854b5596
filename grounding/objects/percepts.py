"""Percepts (Eq 6, 7): a tracker's support, angle and dist at a tick; the robot's loc and head.

``angle`` is the bearing of the mean support index, in degrees with 90 straight ahead (the
paper's units: for the default laser, 1-degree beams from -90 degrees, it is the mean support
index itself, Eq 6, bit for bit; another laser's indices are mapped through its layout,
``grounding.scan.ScanSpec``); ``dist`` is the least range over the support, in metres. The
robot's own percepts have subject ``kb.ontology.ROBOT``.

Eq 7 takes the least of noisy readings, which reads short by about two noise deviations on an
object many beams see at nearly the same range; a plain running mean instead rounds off a box's
corner (reads it long by most of a beam's step in range). So by default each
support reading is replaced by an edge-preserving local fit before the minimum: of the three
lines fitted to ``window`` neighbouring support readings ending at it, starting at it, or
centred on it, the one that fits best gives its value, never below the window's least reading
(a 1-D Kuwahara filter with linear fits, the centred line preferred; on a corner the fit runs
along one face up to the apex); the README gives its accuracy beside Eq 7's and a running
mean's. ``window=1`` is Eq 7 exactly.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np

from grounding.scan import ScanSpec
from kb.errors import ConfigurationError, PerceptionError
from kb.ontology import ROBOT, Percept, Snapshot, Tracker
from sim.sensors import Pose

DEFAULT_HOLD = 1.0
"""Seconds a babble step holds its command, and so the period over which a percept's change
(delta) is taken (``grounding.actions.action_data``, Eq 14's ``ObjectPoses``)."""


@dataclass(frozen=True, eq=False)
class Percepts:
    """What perception made of one tick: plain data for the knowledge base and the learners.

    Args:
        t: time of the frame, s.
        pose: the robot's pose estimate (x, y, theta) in the map frame.
        snapshots: this tick's snapshots, each with ``tracker`` set (None when it started none).
        trackers: the trackers alive after this tick, by id (a tracker within its grace of one
            unseen tick is alive but has no snapshot and no percepts this tick).
        ended: the trackers that ended at this tick, with ``end_reason`` (``ended`` is the time
            each was last seen).
        percepts: loc and head of the robot (subject None), then supp, angle, dist per tracker
            seen this tick, by tracker id; then loc and head of the trackers matched to
            concepts (Eq 14), when ``Perception.objects`` is set.
        dynamic: bool[n], the readings classified dynamic.
        ranges: float64[n], the cleaned ranges, m.
        unobserved: the part of the pose's motion this tick (map frame, m) that only odometry
            gave (``Localizer.unobserved``): the scan said nothing along it.
    """

    t: float
    pose: Pose
    snapshots: tuple[Snapshot, ...]
    trackers: tuple[Tracker, ...]
    ended: tuple[Tracker, ...]
    percepts: tuple[Percept, ...]
    dynamic: np.ndarray
    ranges: np.ndarray
    unobserved: tuple[float, float] = (0.0, 0.0)

    def of(self, tracker: int | None) -> dict[str, object]:
        """This tick's percepts of one subject (a tracker id, or None for the robot) by name."""
        return {p.name: p.value for p in self.percepts if p.subject == tracker}


def angle_of(support: Sequence[int], spec: ScanSpec | None = None) -> float:
    """Eq 6: the bearing of the mean of the support's beam indices, degrees, 90 ahead.

    Args:
        support: the beam indices.
        spec: the laser's layout (None: the default laser, where the angle is the mean index).

    >>> angle_of((88, 89, 90, 91))
    89.5
    >>> import math
    >>> angle_of((0, 1), ScanSpec(768, -math.radians(135), math.radians(270) / 767))
    -44.82398956975228
    """
    if not support:
        raise PerceptionError("a percept needs a non-empty support, actual support: ()")
    index = float(sum(support)) / len(support)
    return index if spec is None else spec.angle_degrees(index)


DIST_WINDOW = 5
"""Support readings per local fit before the minimum of Eq 7 (1: Eq 7 exactly)."""


def dist_of(support: Sequence[int], ranges: np.ndarray, window: int = DIST_WINDOW) -> float:
    """Eq 7: the least range over the support, m, after the edge-preserving fit (module doc).

    The fit runs over consecutive support readings in support order; windows are cut at the
    support's ends and need at least 3 readings (a shorter support gives Eq 7's plain minimum).

    >>> dist_of((10, 11, 12, 13), np.array([0.0] * 10 + [1.0, 1.3, 1.6, 1.9]), window=1)
    1.0
    >>> corner = np.array([1.3, 1.2, 1.1, 1.0, 1.1, 1.2, 1.3])  # a noise-free corner's apex
    >>> round(dist_of(range(7), corner), 9)
    1.0
    """
    if not support:
        raise PerceptionError("a percept needs a non-empty support, actual support: ()")
    if window < 1:
        raise ConfigurationError(f"window must be >= 1, actual value: {window}")
    r = np.asarray(ranges, dtype=np.float64)[np.asarray(support, dtype=np.int64)]
    if window < 3 or r.size < 3:
        return float(r.min())
    return float(_fitted_min(r, window, CENTRAL_PREFERENCE))


CENTRAL_PREFERENCE = 4.0
"""A one-sided fit is chosen only when its residual variance is this many times lower than the
centred fit's: the centred line is the less noisy one (0.45 vs 0.77 noise deviations for 5
readings), a face's line wins only where the centred one bends over a corner."""


@numba.njit(cache=True, inline="always")
def _line_at(r: np.ndarray, lo: int, hi: int, i: int) -> tuple[float, float]:
    """Least-squares line through r[lo..hi] (inclusive): (its value at i, residual variance)."""
    m = hi - lo + 1
    sx = sy = sxx = sxy = 0.0
    for k in range(lo, hi + 1):
        x = float(k - i)
        sx += x
        sy += r[k]
        sxx += x * x
        sxy += x * r[k]
    den = m * sxx - sx * sx
    b = (m * sxy - sx * sy) / den
    a = (sy - b * sx) / m
    sse = 0.0
    for k in range(lo, hi + 1):
        e = a + b * (k - i) - r[k]
        sse += e * e
    return a, sse / (m - 2)


@numba.njit(cache=True)
def _fitted_min(r: np.ndarray, window: int, prefer: float) -> float:
    n = r.shape[0]
    w = window - 1
    h = w // 2
    best = np.inf
    for i in range(n):
        value = np.inf
        fit = np.inf
        for c in range(3):
            if c == 0:
                lo, hi = i - w, i
            elif c == 1:
                lo, hi = i, i + w
            else:
                lo, hi = i - h, i + w - h
            lo = max(lo, 0)
            hi = min(hi, n - 1)
            if hi - lo < 2:
                continue
            a, var = _line_at(r, lo, hi, i)
            # Never below the window's own readings: a line across a depth step (one part of
            # an object in front of another) would extrapolate far short.
            floor = r[lo]
            for k in range(lo + 1, hi + 1):
                floor = min(floor, r[k])
            a = max(a, floor)
            if c == 2:
                var /= prefer
            if var < fit:
                fit = var
                value = a
        if value < best:
            best = value
    return best


def robot_percepts(t: float, pose: Pose) -> tuple[Percept, Percept]:
    """loc_t(rho) = (x, y) and head_t(rho) = theta (radians) of the estimated pose."""
    return (
        Percept(ROBOT, t, "loc", (float(pose.x), float(pose.y))),
        Percept(ROBOT, t, "head", float(pose.theta)),
    )


def tracker_percepts(
    t: float,
    tracker: int,
    support: Sequence[int],
    ranges: np.ndarray,
    window: int = DIST_WINDOW,
    spec: ScanSpec | None = None,
) -> tuple[Percept, Percept, Percept]:
    """supp_t(tau), angle_t(tau) and dist_t(tau) of tracker ``tracker`` at time ``t``.

    ``spec`` is the laser's layout, for the angle (None: the default laser).

    >>> [str(p) for p in tracker_percepts(1.5, 3, (89, 90, 91), np.full(181, 2.0))]
    ['supp_1.5(tau3) = (89, 90, 91)', 'angle_1.5(tau3) = 90', 'dist_1.5(tau3) = 2']
    """
    # Snapshots already hold a tuple of ints; converting again costs more than the percepts.
    supp = support if type(support) is tuple else tuple(int(i) for i in support)
    return (
        Percept(tracker, t, "supp", supp),
        Percept(tracker, t, "angle", angle_of(supp, spec)),
        Percept(tracker, t, "dist", dist_of(supp, ranges, window)),
    )
