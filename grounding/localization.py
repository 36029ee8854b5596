"""Localization: the robot's loc(rho) and head(rho), by matching each scan against the map.

The robot starts knowing its pose in the room frame (as a robot given its start on a map). Each tick
the pose is predicted from the odometry delta since the last frame, carried into the estimate's
frame, and refined by Gauss-Newton on the map's likelihood field (the distance from each reading's
endpoint to the nearest occupied cell) with Cauchy weights, so that readings the map does not
explain (objects, people) barely pull. A weak prior towards the prediction keeps the estimate
where the scan says nothing (a long corridor). When the refined fit is poor (odometry slipped a
lot, the view changed), a correlative search around the prediction finds the basin first.

Pushing and being blocked: the odometry prior's spread grows with the tick's motion, so odometry
holds where the scan is silent. What the robot pushes moves with it: while odometry says the robot
moves ahead, readings within ``near_range`` pin the pose only across that motion (a pushed box's
face says nothing true about the motion along the push; a wall the robot slides along still pins
the robot to it). When nearly all readings are near (a corner), they are all matched at full
weight: a blocked robot is then the likelier story, and the far structure cannot tell.

Only the sensor stream is used: scans, odometry and the map built from them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from grounding.occupancy import OccupancyGrid, surface_of
from kb.errors import PerceptionError
from sim.sensors import Odometry, Pose

__all__ = [
    "Localizer",
    "LocalizerConfig",
    "compose_delta",
    "match_scan",
    "odometry_delta",
    "refine_scan",
]


@dataclass(frozen=True)
class LocalizerConfig:
    """How scans are matched against the map.

    Args:
        near_range: readings closer than this are near, m: what touches the robot may be
            what it is pushing, which moves with it. While odometry says the robot moves ahead
            (at least ``push_min`` this tick), a near reading pins the pose only across that
            motion (its gradient along the push is dropped): a pushed box's hundred readings
            would otherwise hold the estimate still wherever the far walls run parallel to the
            push or hide behind the box, while a wall the robot slides along still pins it.
        near_weight: a near reading's weight in the match (below 1; 0 leaves them out).
        min_far_points: with fewer far readings than this (the robot in a corner, its view
            filled by what it touches), every reading is matched at full weight and without
            the push rule: nothing farther can tell, and a robot blocked there is likelier
            than one pushing the walls along.
        push_min: see ``near_range``, m per tick.
        motion_share: the odometry prior's spread grows by this share of the tick's motion
            (the wheels' error grows with it; a tight prior keeps odometry where the scan
            says little, as along a corridor).
        iterations: at most this many Gauss-Newton steps per scan.
        tolerance: stop when a step moves less than this (m, and rad times 1 m).
        robust_scale: the Cauchy weight's scale, m: a reading this far from the map counts half.
        range_sigma: the spread of a reading about the map, m (sets the scan's weight against
            the odometry prior).
        prior_sigma_xy: the odometry prediction's spread per tick when still, m (plus
            ``motion_share`` of the motion).
        prior_sigma_theta: the odometry prediction's spread per tick, rad.
        min_points: with fewer readings near the map, the prediction is kept as is.
        good_fit: a fit is good when this share of the readings near the map lie within
            ``inlier_dist``; otherwise the correlative search runs.
        inlier_dist: see ``good_fit``, m.
        search_xy: the correlative search's half-width in x and y, m.
        search_theta: its half-width in heading, rad.
        search_steps: poses per half-width and axis (the grid has (2 n + 1)^3 poses).
        refine_iterations: Gauss-Newton steps of the sub-cell refinement (0: none).
        quick_share: the refinement runs first, from the prediction; when it matches at least
            this share of the readings, that is the estimate, else the likelihood-field match
            (and the search) find the basin and the refinement runs again from there.
        refine_scale: the refinement's Cauchy scale, m.
        refine_gate: a reading farther than this from the map's nearest surface point is left
            out of the refinement, m.
    """

    near_range: float = 0.7
    near_weight: float = 0.1
    min_far_points: int = 20
    push_min: float = 0.005
    motion_share: float = 0.3
    iterations: int = 5
    tolerance: float = 3e-4
    robust_scale: float = 0.05
    range_sigma: float = 0.03
    prior_sigma_xy: float = 0.03
    prior_sigma_theta: float = 0.1
    min_points: int = 10
    good_fit: float = 0.5
    inlier_dist: float = 0.05
    search_xy: float = 0.3
    search_theta: float = 0.3
    search_steps: int = 6
    refine_iterations: int = 5
    quick_share: float = 0.6
    refine_scale: float = 0.02
    refine_gate: float = 0.1

    def __post_init__(self) -> None:
        if not (self.near_range >= 0 and math.isfinite(self.near_range)):
            raise ValueError(f"near_range must be >= 0, actual value: {self.near_range}")
        if not 0.0 <= self.near_weight <= 1.0:
            raise ValueError(f"near_weight must be within [0, 1], actual value: {self.near_weight}")
        for name in (
            "tolerance",
            "robust_scale",
            "range_sigma",
            "prior_sigma_xy",
            "prior_sigma_theta",
            "inlier_dist",
            "push_min",
            "search_xy",
            "search_theta",
            "refine_scale",
            "refine_gate",
        ):
            value = getattr(self, name)
            if not (value > 0 and math.isfinite(value)):
                raise ValueError(f"{name} must be positive, actual value: {value}")
        for name in (
            "iterations",
            "min_points",
            "min_far_points",
            "search_steps",
            "refine_iterations",
        ):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 0):
                raise ValueError(f"{name} must be an integer >= 0, actual value: {value!r}")
        if not (self.motion_share >= 0 and math.isfinite(self.motion_share)):
            raise ValueError(f"motion_share must be >= 0, actual value: {self.motion_share}")
        if not 0.0 <= self.quick_share <= 1.0:
            raise ValueError(f"quick_share must be within [0, 1], actual value: {self.quick_share}")
        if not 0.0 <= self.good_fit <= 1.0:
            raise ValueError(f"good_fit must be within [0, 1], actual value: {self.good_fit}")


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def odometry_delta(before: Odometry | Pose, after: Odometry | Pose) -> Pose:
    """The motion from ``before`` to ``after`` in ``before``'s own frame (dx ahead, dy left, dtheta)."""
    x0, y0, t0 = before.x, before.y, before.theta
    dx, dy = after.x - x0, after.y - y0
    c, s = math.cos(t0), math.sin(t0)
    return Pose(c * dx + s * dy, -s * dx + c * dy, _wrap(after.theta - t0))


def compose_delta(pose: Pose, delta: Pose) -> Pose:
    """``pose`` moved by ``delta`` given in its own frame."""
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    return Pose(
        pose.x + c * delta.x - s * delta.y,
        pose.y + s * delta.x + c * delta.y,
        _wrap(pose.theta + delta.theta),
    )


# ---------------------------------------------------------------------------------------------
# Hot loops


@numba.njit(cache=True)
def _points(ranges, bearings, range_max, near_range, near_weight, min_far):
    """The readings the match uses, in the robot's frame, and each one's weight.

    Far readings (at ``near_range`` or more) weigh 1 and near ones ``near_weight``; near
    readings of weight 0 are left out. With fewer than ``min_far`` far readings, every reading
    is used at weight 1 (nothing else is left to match). Returns (px, py, pw, far count).
    """
    nfar = 0
    nall = 0
    for b in range(ranges.shape[0]):
        r = ranges[b]
        if r < range_max and r > 0.0:
            nall += 1
            if r >= near_range:
                nfar += 1
    fallback = nfar < min_far
    n = nall if (fallback or near_weight > 0.0) else nfar
    px = np.empty(n)
    py = np.empty(n)
    pw = np.empty(n)
    k = 0
    for b in range(ranges.shape[0]):
        r = ranges[b]
        if not (r < range_max and r > 0.0):
            continue
        w = 1.0 if (fallback or r >= near_range) else near_weight
        if w <= 0.0:
            continue
        px[k] = r * math.cos(bearings[b])
        py[k] = r * math.sin(bearings[b])
        pw[k] = w
        k += 1
    return px, py, pw, nfar


@numba.njit(cache=True)
def _field_at(field, xmin, ymin, res, dmax, qx, qy):
    """Bilinear distance at a point (cell-centre samples) and its gradient; dmax, 0, 0 outside."""
    u = (qx - xmin) / res - 0.5
    v = (qy - ymin) / res - 0.5
    i = int(math.floor(u))
    j = int(math.floor(v))
    if i < 0 or j < 0 or i + 1 >= field.shape[0] or j + 1 >= field.shape[1]:
        return dmax, 0.0, 0.0
    fu = u - i
    fv = v - j
    f00 = field[i, j]
    f10 = field[i + 1, j]
    f01 = field[i, j + 1]
    f11 = field[i + 1, j + 1]
    d = (1 - fu) * (1 - fv) * f00 + fu * (1 - fv) * f10 + (1 - fu) * fv * f01 + fu * fv * f11
    gu = (1 - fv) * (f10 - f00) + fv * (f11 - f01)
    gv = (1 - fu) * (f01 - f00) + fu * (f11 - f10)
    return d, gu / res, gv / res


@numba.njit(cache=True)
def _cost(field, xmin, ymin, res, dmax, px, py, pw, x, y, th, scale):
    """Sum of Cauchy losses of the points at a pose, and how many lie near the map."""
    c = math.cos(th)
    s = math.sin(th)
    total = 0.0
    near = 0
    k2 = scale * scale
    for n in range(px.shape[0]):
        qx = x + c * px[n] - s * py[n]
        qy = y + s * px[n] + c * py[n]
        d, _, _ = _field_at(field, xmin, ymin, res, dmax, qx, qy)
        total += pw[n] * 0.5 * k2 * math.log1p(d * d / k2)
        if d < dmax:
            near += 1
    return total, near


@numba.njit(cache=True, inline="always")
def _accumulate(acc, w, gx, gy, j2, r, carried, ux, uy):
    """Add one point's term w * J^T J and w * J^T r to ``acc`` (H's upper triangle, then g), with
    J = (gx, gy, j2) the residual's gradient in (x, y, theta).

    A point possibly ``carried`` along the push (ux, uy) says nothing about motion along it:
    that part of its gradient is dropped, so it pins the pose only across the push."""
    if carried:
        along = gx * ux + gy * uy
        gx -= along * ux
        gy -= along * uy
    acc[0] += w * gx * gx
    acc[1] += w * gx * gy
    acc[2] += w * gx * j2
    acc[3] += w * gy * gy
    acc[4] += w * gy * j2
    acc[5] += w * j2 * j2
    acc[6] += w * gx * r
    acc[7] += w * gy * r
    acc[8] += w * j2 * r


@numba.njit(cache=True, inline="always")
def _prior_step(acc, w_xy, w_th, ex, ey, eth):
    """One Gauss-Newton step: add the prior (weights w_xy, w_th on the offsets ex, ey, eth from
    the prediction) to H and g of ``acc``, then solve H delta = -g by the 3 x 3 adjugate (H is
    symmetric, positive definite thanks to the prior). Returns (ok, dx, dy, dth); not ok if H
    is singular."""
    h00 = acc[0] + w_xy
    h01 = acc[1]
    h02 = acc[2]
    h11 = acc[3] + w_xy
    h12 = acc[4]
    h22 = acc[5] + w_th
    g0 = acc[6] + w_xy * ex
    g1 = acc[7] + w_xy * ey
    g2 = acc[8] + w_th * eth
    a00 = h11 * h22 - h12 * h12
    a01 = h02 * h12 - h01 * h22
    a02 = h01 * h12 - h02 * h11
    det = h00 * a00 + h01 * a01 + h02 * a02
    if det <= 0.0:
        return False, 0.0, 0.0, 0.0
    a11 = h00 * h22 - h02 * h02
    a12 = h01 * h02 - h00 * h12
    a22 = h00 * h11 - h01 * h01
    dx = -(a00 * g0 + a01 * g1 + a02 * g2) / det
    dy = -(a01 * g0 + a11 * g1 + a12 * g2) / det
    dth = -(a02 * g0 + a12 * g1 + a22 * g2) / det
    return True, dx, dy, dth


@numba.njit(cache=True)
def match_scan(
    field,
    xmin,
    ymin,
    res,
    dmax,
    px,
    py,
    pw,
    x0,
    y0,
    th0,
    scale,
    range_sigma,
    w_xy,
    w_th,
    iterations,
    tolerance,
    inlier_dist,
    ux=0.0,
    uy=0.0,
):
    """Gauss-Newton on the likelihood field from the prediction (x0, y0, th0), with a prior on it.

    Points of weight below 1 (near readings) are taken as possibly carried along the unit
    direction (ux, uy) (the push, in the map frame): that part of their gradient is dropped, so
    they pin the pose only across it. (0, 0): no push.

    Returns (x, y, theta, near, inliers): the refined pose, how many points lie where the field
    is informative (closer than ``dmax`` to the map), and how many within ``inlier_dist``.
    """
    x = x0
    y = y0
    th = th0
    k2 = scale * scale
    inv_r2 = 1.0 / (range_sigma * range_sigma)
    n = px.shape[0]
    acc = np.zeros(9)  # H's upper triangle (h00 h01 h02 h11 h12 h22), then g (g0 g1 g2)
    for _ in range(iterations):
        c = math.cos(th)
        s = math.sin(th)
        acc[:] = 0.0
        for m in range(n):
            rx = c * px[m] - s * py[m]
            ry = s * px[m] + c * py[m]
            d, gx, gy = _field_at(field, xmin, ymin, res, dmax, x + rx, y + ry)
            if d >= dmax:
                continue
            w = pw[m] * inv_r2 / (1.0 + d * d / k2)
            _accumulate(acc, w, gx, gy, -gx * ry + gy * rx, d, pw[m] < 1.0, ux, uy)
        ok, dx, dy, dth = _prior_step(acc, w_xy, w_th, x - x0, y - y0, th - th0)
        if not ok:
            break
        x += dx
        y += dy
        th += dth
        if math.sqrt(dx * dx + dy * dy + dth * dth) < tolerance:
            break
    c = math.cos(th)
    s = math.sin(th)
    near = 0
    inliers = 0
    for m in range(n):
        d, _, _ = _field_at(
            field, xmin, ymin, res, dmax, x + c * px[m] - s * py[m], y + s * px[m] + c * py[m]
        )
        if d < dmax:
            near += 1
            if d < inlier_dist:
                inliers += 1
    return x, y, th, near, inliers


@numba.njit(cache=True)
def _surface_near(
    log_odds, moments, surfaces, dirty, occ_thr, planar, xmin, ymin, res, qx, qy, gate2
):
    """The map's surface patch at a point: (found, mean x, mean y, normal x, normal y).

    The patch of the point's own cell, which pools the occupied cells around it (one cell is
    read: the matcher's cost is memory, not arithmetic); not found when there is none or its
    mean lies farther than ``sqrt(gate2)``.
    """
    i = int(math.floor((qx - xmin) / res))
    j = int(math.floor((qy - ymin) / res))
    if i < 0 or j < 0 or i >= log_odds.shape[0] or j >= log_odds.shape[1]:
        return False, 0.0, 0.0, 0.0, 0.0
    mu, mv, nx_, ny_ = surface_of(log_odds, moments, surfaces, dirty, occ_thr, res, planar, i, j)
    if math.isnan(mu):
        return False, 0.0, 0.0, 0.0, 0.0
    mx = xmin + i * res + mu
    my = ymin + j * res + mv
    if (qx - mx) ** 2 + (qy - my) ** 2 > gate2:
        return False, 0.0, 0.0, 0.0, 0.0
    return True, mx, my, nx_, ny_


@numba.njit(cache=True)
def refine_scan(
    log_odds,
    moments,
    surfaces,
    dirty,
    occ_thr,
    planar,
    xmin,
    ymin,
    res,
    px,
    py,
    pw,
    x0,
    y0,
    th0,
    xp,
    yp,
    thp,
    scale,
    range_sigma,
    w_xy,
    w_th,
    gate,
    iterations,
    tolerance,
    ux=0.0,
    uy=0.0,
):
    """Gauss-Newton point-to-line (or point-to-point) on the map's sub-cell surfaces.

    Starts at (x0, y0, th0); the prior is on the prediction (xp, yp, thp). Points of weight
    below 1 pin the pose only across the push direction (ux, uy), as in ``match_scan``. Returns (x, y, theta,
    matched points).
    """
    x = x0
    y = y0
    th = th0
    k2 = scale * scale
    inv_r2 = 1.0 / (range_sigma * range_sigma)
    gate2 = gate * gate
    used = 0
    acc = np.zeros(9)
    for _ in range(iterations):
        c = math.cos(th)
        s = math.sin(th)
        acc[:] = 0.0
        used = 0
        for m in range(px.shape[0]):
            rx = c * px[m] - s * py[m]
            ry = s * px[m] + c * py[m]
            qx = x + rx
            qy = y + ry
            found, mx, my, nx_, ny_ = _surface_near(
                log_odds, moments, surfaces, dirty, occ_thr, planar, xmin, ymin, res, qx, qy, gate2
            )
            if not found:
                continue
            if nx_ == 0.0 and ny_ == 0.0:
                dd = math.hypot(qx - mx, qy - my)
                if dd < 1e-9:
                    continue
                nx_ = (qx - mx) / dd
                ny_ = (qy - my) / dd
            r = nx_ * (qx - mx) + ny_ * (qy - my)
            w = pw[m] * inv_r2 / (1.0 + r * r / k2)
            _accumulate(acc, w, nx_, ny_, -nx_ * ry + ny_ * rx, r, pw[m] < 1.0, ux, uy)
            used += 1
        ok, dx, dy, dth = _prior_step(acc, w_xy, w_th, x - xp, y - yp, th - thp)
        if not ok:
            break
        x += dx
        y += dy
        th += dth
        if math.sqrt(dx * dx + dy * dy + dth * dth) < tolerance:
            break
    return x, y, th, used


@numba.njit(cache=True)
def _correlative_search(
    field, xmin, ymin, res, dmax, px, py, pw, x0, y0, th0, hxy, hth, steps, scale
):
    """The pose of least Cauchy cost on a (2 steps + 1)^3 grid around (x0, y0, th0)."""
    best = 1e300
    bx = x0
    by = y0
    bth = th0
    for a in range(-steps, steps + 1):
        th = th0 + hth * a / steps if steps > 0 else th0
        for b in range(-steps, steps + 1):
            x = x0 + hxy * b / steps if steps > 0 else x0
            for e in range(-steps, steps + 1):
                y = y0 + hxy * e / steps if steps > 0 else y0
                cost, _ = _cost(field, xmin, ymin, res, dmax, px, py, pw, x, y, th, scale)
                # ties go to the pose nearest the prediction
                cost += 1e-9 * (a * a + b * b + e * e)
                if cost < best:
                    best = cost
                    bx = x
                    by = y
                    bth = th
    return bx, by, bth


# ---------------------------------------------------------------------------------------------


class Localizer:
    """Tracks the robot's pose in the map frame from odometry and scan matching.

    Args:
        initial_pose: the robot's pose at the first frame, in the map (room) frame.
        config: how scans are matched.
    """

    def __init__(self, initial_pose: Pose, config: LocalizerConfig | None = None) -> None:
        self.config = config if config is not None else LocalizerConfig()
        self.pose = Pose(float(initial_pose[0]), float(initial_pose[1]), float(initial_pose[2]))
        self._last_odometry: Odometry | None = None
        self.prediction = self.pose
        """The last odometry-only prediction (before matching)."""
        self.matched = False
        """Whether the last update matched the scan (False: the prediction was kept)."""
        self.searched = False
        """Whether the last update needed the correlative search."""
        self.inlier_share = 0.0
        """Share of the last scan's readings that the match explained."""
        self.near_fallback = False
        """Whether the last scan had too few far readings, so that the near ones were matched."""
        self.push = (0.0, 0.0)
        """The last update's push direction (unit, map frame), (0, 0) when not moving ahead."""

    def update(
        self,
        odometry: Odometry,
        ranges: np.ndarray,
        bearings: np.ndarray,
        range_max: float,
        grid: OccupancyGrid,
    ) -> Pose:
        """Predicts the pose from odometry, then matches the scan against the map; returns it.

        Args:
            odometry: this frame's odometry (only its change since the last frame is used).
            ranges: float64[n] cleaned ranges, m; readings at ``range_max`` are no-returns.
            bearings: float64[n] bearings about the heading, rad.
            range_max: the scan's no-return reading, m.
            grid: the map built so far (not yet holding this scan).

        Raises:
            PerceptionError: the odometry is not finite.
        """
        if not (
            math.isfinite(odometry.x)
            and math.isfinite(odometry.y)
            and math.isfinite(odometry.theta)
        ):
            raise PerceptionError(
                "odometry must be finite, actual value: "
                f"({odometry.x}, {odometry.y}, {odometry.theta}) at t={odometry.t}"
            )
        last = self.pose
        delta = Pose(0.0, 0.0, 0.0)
        if self._last_odometry is not None:
            delta = odometry_delta(self._last_odometry, odometry)
            self.pose = compose_delta(self.pose, delta)
        self._last_odometry = odometry
        self.prediction = self.pose
        self.matched = self.searched = False
        px, py, pw, nfar = _points(
            np.asarray(ranges, dtype=np.float64),
            np.asarray(bearings, dtype=np.float64),
            float(range_max),
            self.config.near_range,
            self.config.near_weight,
            self.config.min_far_points,
        )
        self.near_fallback = nfar < self.config.min_far_points
        if px.size < max(1, self.config.min_points):
            return self.pose
        cfg = self.config
        moved = math.hypot(delta.x, delta.y)
        sigma = cfg.prior_sigma_xy + cfg.motion_share * moved
        w_xy = 1.0 / sigma**2
        # moving forward, the robot may push what it touches: near readings then pin the pose
        # only across the motion (in the map frame)
        self.push = (0.0, 0.0)
        if delta.x >= cfg.push_min:
            a = last.theta + math.atan2(delta.y, delta.x)
            self.push = (math.cos(a), math.sin(a))
        self.pose = self._match(grid, px, py, pw, self.pose, w_xy)
        return self.pose

    def _match(
        self,
        grid: OccupancyGrid,
        px: np.ndarray,
        py: np.ndarray,
        pw: np.ndarray,
        pred: Pose,
        w_xy: float,
    ) -> Pose:
        cfg = self.config
        field = grid.likelihood_field()
        xmin, ymin = grid.origin
        res = grid.resolution
        dmax = float(grid.config.field_max_dist)
        w_th = 1.0 / cfg.prior_sigma_theta**2
        surfaces = (
            grid.log_odds, grid.moments, grid.surfaces, grid.surface_dirty,
            grid.config.occupied_threshold, grid.config.planar, xmin, ymin, res, px, py, pw,
        )  # fmt: skip
        tail = (cfg.refine_scale, cfg.range_sigma, w_xy, w_th, cfg.refine_gate)
        n = px.size
        if cfg.refine_iterations > 0:
            # the usual case: odometry was nearly right, and the sub-cell refinement alone
            # settles the pose from the prediction
            x, y, th, used = refine_scan(
                *surfaces, pred.x, pred.y, pred.theta, pred.x, pred.y, pred.theta, *tail,
                cfg.refine_iterations, cfg.tolerance, *self.push,
            )  # fmt: skip
            if used >= max(cfg.min_points, cfg.quick_share * n):
                self.matched = True
                self.inlier_share = used / n
                return Pose(float(x), float(y), _wrap(float(th)))
        args = (field, xmin, ymin, res, dmax, px, py, pw)
        x, y, th, near, inliers = match_scan(
            *args, pred.x, pred.y, pred.theta, cfg.robust_scale, cfg.range_sigma, w_xy, w_th,
            cfg.iterations, cfg.tolerance, cfg.inlier_dist, *self.push,
        )  # fmt: skip
        if near < cfg.min_points:
            return pred
        if inliers < cfg.good_fit * near and cfg.search_steps > 0:
            sx, sy, sth = _correlative_search(
                *args, pred.x, pred.y, pred.theta, cfg.search_xy, cfg.search_theta,
                cfg.search_steps, cfg.robust_scale,
            )  # fmt: skip
            # the search's winner is a new seed, and the prior moves with it, so that the
            # refinement may settle in the new basin
            x2, y2, th2, near2, inliers2 = match_scan(
                *args, sx, sy, sth, cfg.robust_scale, cfg.range_sigma, w_xy, w_th,
                cfg.iterations, cfg.tolerance, cfg.inlier_dist, *self.push,
            )  # fmt: skip
            self.searched = True
            if near2 >= cfg.min_points and inliers2 * near > inliers * near2:
                x, y, th, near, inliers = x2, y2, th2, near2, inliers2
        if cfg.refine_iterations > 0:
            xr, yr, thr, used = refine_scan(
                *surfaces,
                x,
                y,
                th,
                x,
                y,
                th,
                *tail,
                cfg.refine_iterations,
                cfg.tolerance,
                *self.push,
            )
            if used >= cfg.min_points:
                x, y, th = xr, yr, thr
        self.matched = True
        self.inlier_share = inliers / n
        return Pose(float(x), float(y), _wrap(float(th)))
