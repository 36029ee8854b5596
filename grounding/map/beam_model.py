"""The beam model's test of dynamic readings: a reading much shorter than the map expects, given the pose's uncertainty.

Thrun, Burgard & Fox (2005, section 6.3) model a range reading ``z`` of a beam whose expected
range on the map is ``z*`` as a mixture: a *hit* (Gaussian about ``z*``, ``sigma_hit``), a
*short* reading (an unmodelled object in front: exponential, rate ``lambda_short``, on
``[0, z*]``), a *max* reading (a no-return) and a *random* one (uniform on ``[0, range_max]``),
weighted ``z_hit, z_short, z_max, z_rand``. The posterior of the short component,

    P(short | z, z*) = z_short p_short(z) / (z_hit p_hit(z) + z_short p_short(z) + z_rand p_rand(z)),

is their section 6.6's filter for readings caused by what the map does not hold: a reading is
dynamic when it is high (at least ``p_dynamic``).

The map is built as the robot goes, so ``z*`` is the range at which the beam reaches a cell
the map holds occupied or has not seen clear with high confidence (not ever-clear,
``grounding.map.occupancy``: there may stand a surface the map has not mapped yet, which
explains the reading as a hit), among the cells from ``4 sigma_hit`` short of the reading on
(no farther: beyond 4 deviations the hit explains less than the short reading does), at most
``range_max``.
The cells the beam crossed well before its end do not explain it, whatever the map holds there:
the beam itself went through them (past a pillar's edge, its cells a little wider than the
pillar; between the cells of a thin leg). So ``z*`` is the range the map expects of a beam that
got that far, and a reading is short when the map vouches for clear floor some way beyond it.

The pose is uncertain (the localizer's covariance ``C`` of x, y, heading). The posterior is
averaged over seven sigma points of ``C`` (the unscented transform with equal weights: the mean and
the mean +- sqrt(3.5) times each column of ``C``'s square root), and at each, ``z*`` is the
shortest over the beam's width (its own ray and the two at +- half the angle increment). So a
reading counts as dynamic only when it is short from wherever the robot may be: far readings,
whose endpoints swing by ``range * sigma_theta``, need more room in front of the map than near
ones, and a reading by a wall's corner is explained by the rays that meet the wall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from grounding.map.integration import ray_start
from grounding.map.static_map import ClearView
from kb.errors import ConfigurationError

__all__ = ["BeamModelConfig", "expected_known_range", "short_posterior", "short_readings",
           "sigma_poses"]  # fmt: skip

_SPREAD = math.sqrt(3.5)
"""The sigma points' distance in deviations: sqrt(n + kappa), n = 3, kappa = 0.5 (equal weights)."""
_REACH = 4.0
"""How far short of a reading ``z*`` is looked for, in ``sigma_hit``: farther, the hit's density
is below the short one's (the posterior is above 0.9 at 4 deviations short)."""


@dataclass(frozen=True)
class BeamModelConfig:
    """The beam model's test of dynamic readings (``short_readings``).

    Args:
        on: use this test instead of the ever-clear-and-margin test
            (``grounding.objects.snapshots.SnapshotConfig.beam``).
        sigma_hit: m; the spread of a hit about its expected range (the laser's noise and where
            in its cell the surface lies).
        lambda_short: 1/m; the short component's rate.
        z_hit: the mixture's weights (their sum need not be 1: only ratios count).
        z_short: see ``z_hit``.
        z_rand: see ``z_hit`` (the max component never explains a reading with a return).
        p_dynamic: a reading is dynamic when its posterior of short is at least this.
        pose_uncertainty: average over the covariance's sigma points (off: the mean pose only).
        beam_width: ``z*`` is the shortest over the beam's width (off: its own ray only).
        max_sigma_xy: m; a pose whose position deviation exceeds this says nothing is dynamic
            (the robot does not know where it is).
    """

    on: bool = False
    sigma_hit: float = 0.012
    lambda_short: float = 0.1
    z_hit: float = 0.7
    z_short: float = 0.2
    z_rand: float = 0.01
    p_dynamic: float = 0.9
    pose_uncertainty: bool = True
    beam_width: bool = False
    max_sigma_xy: float = 0.5

    def __post_init__(self) -> None:
        positive = ("sigma_hit", "lambda_short", "z_hit", "z_short", "max_sigma_xy")
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigurationError(f"{name} must be positive, actual value: {value}")
        if not (math.isfinite(self.z_rand) and self.z_rand >= 0):
            raise ConfigurationError(f"z_rand must be >= 0, actual value: {self.z_rand}")
        if not 0.0 < self.p_dynamic <= 1.0:
            raise ConfigurationError(f"p_dynamic must be in (0, 1], actual value: {self.p_dynamic}")


@numba.njit(cache=True, inline="always")
def _posterior(z, zstar, range_max, sigma, lam, w_hit, w_short, w_rand):
    """P(short | z, z*) of the mixture (``short_posterior``)."""
    if not (0.0 < z < zstar):
        return 0.0
    d = (z - zstar) / sigma
    p_hit = math.exp(-0.5 * d * d) / (sigma * math.sqrt(2.0 * math.pi))
    p_short = lam * math.exp(-lam * z) / (1.0 - math.exp(-lam * zstar))
    p_rand = 1.0 / range_max
    short = w_short * p_short
    return short / (w_hit * p_hit + short + w_rand * p_rand)


def short_posterior(
    z: float, zstar: float, range_max: float, config: BeamModelConfig | None = None
) -> float:
    """The posterior that a reading ``z`` of a beam expected at ``zstar`` is short (m).

    >>> round(short_posterior(1.0, 3.0, 8.0), 3)
    0.982
    >>> short_posterior(2.99, 3.0, 8.0) < 0.01
    True
    """
    c = config if config is not None else BeamModelConfig()
    return float(
        _posterior(
            float(z),
            float(zstar),
            float(range_max),
            c.sigma_hit,
            c.lambda_short,
            c.z_hit,
            c.z_short,
            c.z_rand,
        )  # fmt: skip
    )


@numba.njit(cache=True, inline="always")
def _known(view, ox, oy, a, z, reach, length):
    """Along the ray from (ox, oy) at angle ``a``, among the cells it leaves after ``z - reach``:
    the range at which it first enters one occupied or not ever-clear; at most ``length`` (m)."""
    ever_clear = view.ever_clear
    log_odds = view.log_odds
    nx, ny = ever_clear.shape
    res = view.res
    ddx = math.cos(a)
    ddy = math.sin(a)
    i, j, step_i, step_j, t_max_x, t_max_y, t_dx, t_dy, n_steps = ray_start(
        (ox - view.xmin) / res, (oy - view.ymin) / res, ddx, ddy, length / res
    )
    t_in = 0.0
    near = (z - reach) / res
    for k in range(n_steps + 1):
        t_out = min(t_max_x, t_max_y)
        if k > 0 and t_out > near:  # (the laser's own cell is no obstacle to it)
            if not (0 <= i < nx and 0 <= j < ny):
                return t_in * res  # off the map: unknown
            if log_odds[i, j] > view.occ_thr or not ever_clear[i, j]:
                return t_in * res
        if t_max_x < t_max_y:
            t_in = t_max_x
            t_max_x += t_dx
            i += step_i
        else:
            t_in = t_max_y
            t_max_y += t_dy
            j += step_j
        if t_in * res >= length:
            break
    return length


@numba.njit(cache=True)
def _short(view, poses, ranges, bearings, range_max, half_width, sigma, lam, w_hit, w_short,
           w_rand, p_dynamic, out_p):  # fmt: skip
    n = ranges.shape[0]
    k_poses = poses.shape[0]
    out = np.zeros(n, dtype=np.bool_)
    ever_clear = view.ever_clear
    nx, ny = ever_clear.shape
    reach = _REACH * sigma
    widths = (-half_width, 0.0, half_width) if half_width > 0.0 else (0.0, 0.0, 0.0)
    for b in range(n):
        out_p[b] = 0.0
        z = ranges[b]
        if not (0.0 < z < range_max):
            continue
        # the mean pose's endpoint must lie in a cell seen clear: else z* <= z, not short
        a0 = poses[0, 2] + bearings[b]
        i = int(math.floor((poses[0, 0] + z * math.cos(a0) - view.xmin) / view.res))
        j = int(math.floor((poses[0, 1] + z * math.sin(a0) - view.ymin) / view.res))
        if i < 0 or j < 0 or i >= nx or j >= ny or not ever_clear[i, j]:
            continue
        total = 0.0
        for k in range(k_poses):
            zstar = range_max
            for w in widths:
                s = _known(view, poses[k, 0], poses[k, 1], poses[k, 2] + bearings[b] + w, z,
                           reach, zstar)  # fmt: skip
                if s < zstar:
                    zstar = s
            total += _posterior(z, zstar, range_max, sigma, lam, w_hit, w_short, w_rand)
            if (total + (k_poses - 1 - k)) < p_dynamic * k_poses:
                break  # even certain short at every pose left cannot reach p_dynamic
        p = total / k_poses
        out_p[b] = p
        out[b] = p >= p_dynamic
    return out


def sigma_poses(pose, covariance: np.ndarray | None, use: bool = True) -> np.ndarray:
    """The poses the test is asked at: (7, 3) (the mean and six sigma points of ``covariance``,
    3 x 3 over x, y, heading), or (1, 3) (the mean alone: no covariance, or ``use`` off)."""
    mean = np.array([float(pose[0]), float(pose[1]), float(pose[2])])
    if not use or covariance is None:
        return mean.reshape(1, 3)
    c = np.asarray(covariance, dtype=np.float64).reshape(3, 3)
    c = 0.5 * (c + c.T)
    values, vectors = np.linalg.eigh(c)
    root = vectors * np.sqrt(np.clip(values, 0.0, None))  # columns: the square root's
    out = np.empty((7, 3))
    out[0] = mean
    for q in range(3):
        out[1 + 2 * q] = mean + _SPREAD * root[:, q]
        out[2 + 2 * q] = mean - _SPREAD * root[:, q]
    return out


def short_readings(
    view: ClearView,
    pose,
    ranges: np.ndarray,
    bearings: np.ndarray,
    range_max: float,
    covariance: np.ndarray | None = None,
    config: BeamModelConfig | None = None,
    posterior: np.ndarray | None = None,
) -> np.ndarray:
    """Which readings are much shorter than the map expects, by the beam model: bool[n].

    Args:
        view: the map's ever-clear mark and occupancy (``OccupancyGrid.clear_view``).
        pose: the laser's pose estimate in the map frame.
        ranges: float64[n], m; no-returns (>= ``range_max``) and invalid readings (<= 0) never
            are.
        bearings: float64[n], rad about the heading, evenly spaced.
        range_max: the no-return reading, m.
        covariance: the pose's 3 x 3 covariance (x, y, heading); None: the mean pose only.
        config: the model's settings.
        posterior: float64[n] to receive each reading's posterior of short (0 where not asked).
    """
    c = config if config is not None else BeamModelConfig()
    r = np.ascontiguousarray(ranges, dtype=np.float64)
    n = r.shape[0]
    if covariance is not None:
        cov = np.asarray(covariance, dtype=np.float64)
        if math.sqrt(max(float(cov[0, 0]) + float(cov[1, 1]), 0.0)) > c.max_sigma_xy:
            if posterior is not None:
                posterior[:] = 0.0
            return np.zeros(n, dtype=np.bool_)
    poses = sigma_poses(pose, covariance, c.pose_uncertainty)
    b = np.ascontiguousarray(bearings, dtype=np.float64)
    half = 0.5 * abs(float(b[1] - b[0])) if (c.beam_width and n > 1) else 0.0
    out_p = posterior if posterior is not None else np.empty(n)
    return _short(view, poses, r, b, float(range_max), half, c.sigma_hit, c.lambda_short,
                  c.z_hit, c.z_short, c.z_rand, c.p_dynamic, out_p)  # fmt: skip


def expected_known_range(
    view: ClearView, pose, bearing: float, z: float, reach: float, range_max: float
) -> float:
    """The range ``short_readings`` expects of one ray at ``pose`` and ``bearing`` of a reading
    ``z``: where it enters a cell occupied or not seen clear, among those it leaves after
    ``z - reach``; at most ``range_max`` (m)."""
    return float(
        _known(
            view,
            float(pose[0]),
            float(pose[1]),
            float(pose[2]) + float(bearing),
            float(z),
            float(reach),
            float(range_max),
        )  # fmt: skip
    )
