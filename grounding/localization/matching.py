"""Scan matchers: a scan's points against the static map, by likelihood field, sub-cell surfaces
or a correlative search.

Each matcher takes the scan as a point set in the robot's frame (``ScanPoints``) and the map through
the ``StaticMap`` protocol's views (``FieldView``, ``SurfaceView``); the prediction they are pulled
towards, its weights and the push direction come as a ``Prior``, the robust Gauss-Newton's settings
as ``GaussNewton``. Both Gauss-Newton matchers weigh residuals by Cauchy weights and solve the
3 x 3 normal equations with the prior added; a point possibly carried along the push pins the pose
only across it (``grounding.localization.localizer`` says why).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from grounding.localization.borrowed import borrowed, borrowed_field, borrowed_surfaces
from grounding.map.static_map import FieldView, SurfaceView
from grounding.map.surfaces import patch_spread, surface_near

__all__ = [
    "GaussNewton",
    "beam_trig",
    "Prior",
    "ScanPoints",
    "borrowed_points",
    "correlative_search",
    "field_match",
    "match_field",
    "match_surfaces",
    "point_to_line",
    "point_to_line_patch",
    "scan_points",
    "surface_match",
]


class ScanPoints(NamedTuple):
    """The readings a match uses, in the robot's frame.

    Args:
        x: float64[k], ahead, m.
        y: float64[k], to the left, m.
        w: float64[k], each reading's weight (below 1: a near reading, possibly pushed).
    """

    x: np.ndarray
    y: np.ndarray
    w: np.ndarray
    nx: np.ndarray
    ny: np.ndarray


class Prior(NamedTuple):
    """What odometry says of the pose: the prediction, its weights and the push.

    Args:
        x: the predicted x, m.
        y: the predicted y, m.
        theta: the predicted heading, rad.
        w_xy: the prior's weight on x and y (1 / sigma^2).
        w_theta: its weight on the heading.
        push_x: the push's unit direction in the map frame, x ((0, 0): no push).
        push_y: its y.
    """

    x: float
    y: float
    theta: float
    w_xy: float
    w_theta: float
    push_x: float = 0.0
    push_y: float = 0.0


class GaussNewton(NamedTuple):
    """A robust Gauss-Newton's settings.

    Args:
        scale: the Cauchy weight's scale, m.
        range_sigma: a reading's spread about the map, m.
        iterations: at most this many steps.
        tolerance: stop when a step moves less than this (m, and rad times 1 m).
        gate: the field match counts an inlier within this, m; the surface match leaves out
            a reading farther than this from the map's nearest surface point, m.
    """

    scale: float
    range_sigma: float
    iterations: int
    tolerance: float
    gate: float


SPARSE_RANGE = 3.0
"""m: from this range on a reading carries the normal of the line through its scan neighbours,
for a map patch too sparse to have one (a far wall seen at a grazing angle leaves one endpoint per
cell); nearer, where the map's patches are dense, the map's own geometry is matched as it is."""


@numba.njit(cache=True)
def beam_trig(bearings):  # pragma: no cover - compiled
    """Each bearing's cosine and sine (float64[n] each), as the compiled code computes them."""
    n = bearings.shape[0]
    cos_b = np.empty(n)
    sin_b = np.empty(n)
    for b in range(n):
        cos_b[b] = math.cos(bearings[b])
        sin_b[b] = math.sin(bearings[b])
    return cos_b, sin_b


@numba.njit(cache=True)
def _points(ranges, cos_b, sin_b, range_max, near_range, near_weight, min_far):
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
    pnx = np.zeros(n)
    pny = np.zeros(n)
    nb = ranges.shape[0]
    k = 0
    for b in range(nb):
        r = ranges[b]
        if not (r < range_max and r > 0.0):
            continue
        w = 1.0 if (fallback or r >= near_range) else near_weight
        if w <= 0.0:
            continue
        px[k] = r * cos_b[b]
        py[k] = r * sin_b[b]
        pw[k] = w
        # the surface through the neighbouring readings: its normal, when both neighbours lie
        # on it (collinear, no depth jump), for a far reading (SPARSE_RANGE)
        if 0 < b < nb - 1 and r >= SPARSE_RANGE:
            ra = ranges[b - 1]
            rb = ranges[b + 1]
            if 0.0 < ra < range_max and 0.0 < rb < range_max:
                ax = ra * cos_b[b - 1]
                ay = ra * sin_b[b - 1]
                bx = rb * cos_b[b + 1]
                by = rb * sin_b[b + 1]
                gap = 1.5
                if (
                    math.hypot(ax - px[k], ay - py[k]) < gap
                    and math.hypot(bx - px[k], by - py[k]) < gap
                ):
                    tx = bx - ax
                    ty = by - ay
                    tn = math.hypot(tx, ty)
                    # collinear: the middle reading lies on the chord
                    if tn > 0.0 and abs((px[k] - ax) * ty - (py[k] - ay) * tx) / tn < 0.03:
                        pnx[k] = -ty / tn
                        pny[k] = tx / tn
        k += 1
    return px, py, pw, pnx, pny, nfar


def scan_points(
    ranges: np.ndarray,
    bearings: np.ndarray,
    range_max: float,
    near_range: float,
    near_weight: float,
    min_far: int,
    trig: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[ScanPoints, int]:
    """The readings the match uses, in the robot's frame, and each one's weight.

    Far readings (at ``near_range`` or more) weigh 1 and near ones ``near_weight``; near
    readings of weight 0 are left out. With fewer than ``min_far`` far readings, every reading
    is used at weight 1 (nothing else is left to match). Returns the points and the far count.
    ``trig`` is ``beam_trig(bearings)`` when the caller keeps it (a laser's bearings do not
    change from scan to scan).
    """
    if trig is None:
        trig = beam_trig(np.asarray(bearings, dtype=np.float64))
    px, py, pw, pnx, pny, nfar = _points(
        np.asarray(ranges, dtype=np.float64),
        trig[0],
        trig[1],
        float(range_max),
        float(near_range),
        float(near_weight),
        int(min_far),
    )
    return ScanPoints(px, py, pw, pnx, pny), int(nfar)


@numba.njit(cache=True, inline="always")
def borrowed_points(pts: ScanPoints) -> ScanPoints:  # pragma: no cover - compiled
    """The scan points with their arrays borrowed (``grounding.localization.borrowed``)."""
    return ScanPoints(
        borrowed(pts.x), borrowed(pts.y), borrowed(pts.w), borrowed(pts.nx), borrowed(pts.ny)
    )


@numba.njit(cache=True, inline="always")
def _field_at(fv, qx, qy):
    """Bilinear distance at a point (cell-centre samples) and its gradient; dmax, 0, 0 outside."""
    field = fv.field
    res = fv.res
    u = (qx - fv.xmin) / res - 0.5
    v = (qy - fv.ymin) / res - 0.5
    i = int(math.floor(u))
    j = int(math.floor(v))
    if i < 0 or j < 0 or i + 1 >= field.shape[0] or j + 1 >= field.shape[1]:
        return fv.dmax, 0.0, 0.0
    fu = u - i
    fv_ = v - j
    f00 = field[i, j]
    f10 = field[i + 1, j]
    f01 = field[i, j + 1]
    f11 = field[i + 1, j + 1]
    d = (1 - fu) * (1 - fv_) * f00 + fu * (1 - fv_) * f10 + (1 - fu) * fv_ * f01 + fu * fv_ * f11
    gu = (1 - fv_) * (f10 - f00) + fv_ * (f11 - f01)
    gv = (1 - fu) * (f01 - f00) + fu * (f11 - f10)
    return d, gu / res, gv / res


@numba.njit(cache=True)
def _cost(fv, pts, x, y, th, scale):
    """Sum of Cauchy losses of the points at a pose, and how many lie near the map."""
    fv = borrowed_field(fv)
    pts = borrowed_points(pts)
    px = pts.x
    py = pts.y
    pw = pts.w
    c = math.cos(th)
    s = math.sin(th)
    total = 0.0
    near = 0
    k2 = scale * scale
    for n in range(px.shape[0]):
        qx = x + c * px[n] - s * py[n]
        qy = y + s * px[n] + c * py[n]
        d, _, _ = _field_at(fv, qx, qy)
        total += pw[n] * 0.5 * k2 * math.log1p(d * d / k2)
        if d < fv.dmax:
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
def field_match(fv: FieldView, pts: ScanPoints, prior: Prior, gn: GaussNewton):
    """Gauss-Newton on the likelihood field from the prediction, with the prior on it.

    Points of weight below 1 (near readings) are taken as possibly carried along the prior's push
    direction: that part of their gradient is dropped, so they pin the pose only across it.

    Returns (x, y, theta, near, inliers): the refined pose, how many points lie where the field
    is informative (closer than ``dmax`` to the map), and how many within ``gn.gate``.
    """
    fv = borrowed_field(fv)
    pts = borrowed_points(pts)
    px = pts.x
    py = pts.y
    pw = pts.w
    dmax = fv.dmax
    x0 = prior.x
    y0 = prior.y
    th0 = prior.theta
    x = x0
    y = y0
    th = th0
    k2 = gn.scale * gn.scale
    inv_r2 = 1.0 / (gn.range_sigma * gn.range_sigma)
    n = px.shape[0]
    acc = np.zeros(9)  # H's upper triangle (h00 h01 h02 h11 h12 h22), then g (g0 g1 g2)
    for _ in range(gn.iterations):
        c = math.cos(th)
        s = math.sin(th)
        acc[:] = 0.0
        for m in range(n):
            rx = c * px[m] - s * py[m]
            ry = s * px[m] + c * py[m]
            d, gx, gy = _field_at(fv, x + rx, y + ry)
            if d >= dmax:
                continue
            w = pw[m] * inv_r2 / (1.0 + d * d / k2)
            _accumulate(
                acc, w, gx, gy, -gx * ry + gy * rx, d, pw[m] < 1.0, prior.push_x, prior.push_y
            )
        ok, dx, dy, dth = _prior_step(acc, prior.w_xy, prior.w_theta, x - x0, y - y0, th - th0)
        if not ok:
            break
        x += dx
        y += dy
        th += dth
        if math.sqrt(dx * dx + dy * dy + dth * dth) < gn.tolerance:
            break
    c = math.cos(th)
    s = math.sin(th)
    near = 0
    inliers = 0
    for m in range(n):
        d, _, _ = _field_at(fv, x + c * px[m] - s * py[m], y + s * px[m] + c * py[m])
        if d < dmax:
            near += 1
            if d < gn.gate:
                inliers += 1
    return x, y, th, near, inliers


@numba.njit(cache=True, inline="always")
def point_to_line(sv: SurfaceView, pts: ScanPoints, m, x, y, c, s, gate2, inv_r2, k2, floor=-1.0):
    """Scan point ``m``'s point-to-line term at the pose (x, y, heading of cosine c, sine s):
    ``point_to_line_patch`` without the patch's own normal."""
    ok, w, nx_, ny_, j2, r, _, _ = point_to_line_patch(
        sv, pts, m, x, y, c, s, gate2, inv_r2, k2, floor
    )
    return ok, w, nx_, ny_, j2, r


@numba.njit(cache=True, inline="always")
def point_to_line_patch(
    sv: SurfaceView, pts: ScanPoints, m, x, y, c, s, gate2, inv_r2, k2, floor=-1.0
):
    """Scan point ``m``'s point-to-line term at the pose (x, y, heading of cosine c, sine s).

    The point is rotated and moved into the map, the surface near it looked up (within the
    squared gate ``gate2``); a point-like patch takes the scan's own surface normal, and failing
    that the direction from the patch to the point. Returns (ok, w, nx, ny, j2, r, pnx, pny):
    not ok when no surface is near or the point sits on a point-like patch; else the Cauchy
    weight (range precision ``inv_r2``, squared scale ``k2``), the unit normal, the heading's
    Jacobian entry and the signed distance to the line; last, the patch's own normal as the map
    holds it ((0, 0): a point-like patch), so that a caller need not look the patch up again.
    With ``floor`` >= 0 (``least_spread``), the weight is also scaled by
    ``(pinned_var + floor) / (pinned_var + spread)``, the patch's spread against the best-known
    patch's: a surface mapped while the pose drifted counts less.
    """
    rx = c * pts.x[m] - s * pts.y[m]
    ry = s * pts.x[m] + c * pts.y[m]
    qx = x + rx
    qy = y + ry
    found, mx, my, nx_, ny_ = surface_near(sv, qx, qy, gate2)
    if not found:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    pnx, pny = nx_, ny_
    if nx_ == 0.0 and ny_ == 0.0 and (pts.nx[m] != 0.0 or pts.ny[m] != 0.0):
        # a point-like patch (sparse endpoints: a far wall seen at a grazing angle):
        # the scan's own surface through this reading gives the line, so the match
        # pins the pose across it only, not along it to where earlier endpoints fell
        nx_ = c * pts.nx[m] - s * pts.ny[m]
        ny_ = s * pts.nx[m] + c * pts.ny[m]
    if nx_ == 0.0 and ny_ == 0.0:
        dd = math.hypot(qx - mx, qy - my)
        if dd < 1e-9:
            return False, 0.0, 0.0, 0.0, 0.0, 0.0, pnx, pny
        nx_ = (qx - mx) / dd
        ny_ = (qy - my) / dd
    r = nx_ * (qx - mx) + ny_ * (qy - my)
    w = pts.w[m] * inv_r2 / (1.0 + r * r / k2)
    if floor >= 0.0:
        # a patch mapped from poses that drifted along its normal is known only that well,
        # against the best-known patch the scan meets (``least_spread``)
        w *= (sv.pinned_var + floor) / (sv.pinned_var + patch_spread(sv, qx, qy))
    return True, w, nx_, ny_, -nx_ * ry + ny_ * rx, r, pnx, pny


@numba.njit(cache=True)
def least_spread(sv: SurfaceView, pts: ScanPoints, x, y, th, gate2, ux, uy):
    """The least spread (``grounding.map.surfaces.patch_spread``, m^2) of the map's line patches
    the scan's readings meet at the pose (x, y, th), within the squared gate, that face the
    direction (ux, uy) (the pose's drift direction; within 45 degrees); -1 when there is no
    direction, 0 when no such patch is met (no weighting by spread then)."""
    if ux == 0.0 and uy == 0.0:
        return -1.0
    sv = borrowed_surfaces(sv)
    pts = borrowed_points(pts)
    c = math.cos(th)
    s = math.sin(th)
    least = 1e300
    for m in range(pts.x.shape[0]):
        qx = x + c * pts.x[m] - s * pts.y[m]
        qy = y + s * pts.x[m] + c * pts.y[m]
        found, _, _, pnx, pny = surface_near(sv, qx, qy, gate2)
        if found and abs(pnx * ux + pny * uy) >= FACING:
            least = min(least, patch_spread(sv, qx, qy))
    return least if least < 1e300 else -1.0


FACING = math.cos(math.pi / 4)
"""|cos| between a patch's normal and a direction for the patch to face it (``least_spread``)."""


@numba.njit(cache=True)
def surface_match(
    sv: SurfaceView,
    pts: ScanPoints,
    x0,
    y0,
    th0,
    prior: Prior,
    gn: GaussNewton,
    drift_x=0.0,
    drift_y=0.0,
):
    """Gauss-Newton point-to-line (or point-to-point) on the map's sub-cell surfaces.

    Starts at (x0, y0, th0), the prior on its prediction. Points of weight below 1 pin the pose
    only across the push direction, as in ``field_match``; a point farther than ``gn.gate`` from
    its cell's patch is left out. Along the pose's drift direction (``drift_x``, ``drift_y``;
    none by default), a patch mapped while the pose drifted counts less than the best-known
    patch facing that direction (``least_spread``): an end wall seen again after the pose drifted
    is found where it was first mapped. Returns (x, y, theta, matched points).
    """
    sv = borrowed_surfaces(sv)
    pts = borrowed_points(pts)
    x = x0
    y = y0
    th = th0
    k2 = gn.scale * gn.scale
    inv_r2 = 1.0 / (gn.range_sigma * gn.range_sigma)
    gate2 = gn.gate * gn.gate
    used = 0
    acc = np.zeros(9)
    floor = least_spread(sv, pts, x, y, th, gate2, drift_x, drift_y)
    for _ in range(gn.iterations):
        c = math.cos(th)
        s = math.sin(th)
        acc[:] = 0.0
        used = 0
        for m in range(pts.x.shape[0]):
            ok, w, nx_, ny_, j2, r = point_to_line(sv, pts, m, x, y, c, s, gate2, inv_r2, k2, floor)
            if not ok:
                continue
            _accumulate(acc, w, nx_, ny_, j2, r, pts.w[m] < 1.0, prior.push_x, prior.push_y)
            used += 1
        ok, dx, dy, dth = _prior_step(
            acc, prior.w_xy, prior.w_theta, x - prior.x, y - prior.y, th - prior.theta
        )
        if not ok:
            break
        x += dx
        y += dy
        th += dth
        if math.sqrt(dx * dx + dy * dy + dth * dth) < gn.tolerance:
            break
    return x, y, th, used


@numba.njit(cache=True)
def _surface_match_tuples(sv, pts, x0, y0, th0, prior, gn, drift_x, drift_y):  # pragma: no cover
    return surface_match(
        SurfaceView(*sv), ScanPoints(*pts), x0, y0, th0, Prior(*prior), GaussNewton(*gn),
        drift_x, drift_y,
    )  # fmt: skip


@numba.njit(cache=True)
def _field_match_tuples(fv, pts, prior, gn):  # pragma: no cover - compiled
    return field_match(FieldView(*fv), ScanPoints(*pts), Prior(*prior), GaussNewton(*gn))


def match_surfaces(
    sv: SurfaceView,
    pts: ScanPoints,
    x0: float,
    y0: float,
    th0: float,
    prior: Prior,
    gn: GaussNewton,
    drift_x: float = 0.0,
    drift_y: float = 0.0,
) -> tuple[float, float, float, int]:
    """``surface_match``, called with its named tuples as plain ones (the same compiled match,
    the same bits): numba's dispatcher types a plain tuple's fields in C, a named tuple's in
    Python, some 5 us more a call with the surface view's ten fields."""
    return _surface_match_tuples(
        tuple(sv), tuple(pts), x0, y0, th0, tuple(prior), tuple(gn), drift_x, drift_y
    )


def match_field(
    fv: FieldView, pts: ScanPoints, prior: Prior, gn: GaussNewton
) -> tuple[float, float, float, int, int]:
    """``field_match`` called with plain tuples (``match_surfaces`` says why)."""
    return _field_match_tuples(tuple(fv), tuple(pts), tuple(prior), tuple(gn))


@numba.njit(cache=True, inline="always")
def _cost_below(fv, pts, x, y, th, scale, tie, best):
    """``_cost``'s sum at the pose plus ``tie``, or ``best`` once its partial sum reaches
    ``best`` (every term is >= 0 and rounding is monotone, so the whole sum would too): the
    search's winner is the same, with most poses given up after a few points."""
    px = pts.x
    py = pts.y
    pw = pts.w
    c = math.cos(th)
    s = math.sin(th)
    total = 0.0
    k2 = scale * scale
    for n in range(px.shape[0]):
        qx = x + c * px[n] - s * py[n]
        qy = y + s * px[n] + c * py[n]
        d, _, _ = _field_at(fv, qx, qy)
        total += pw[n] * 0.5 * k2 * math.log1p(d * d / k2)
        if (n & 15) == 15 and total + tie >= best:
            return best
    return total + tie


@numba.njit(cache=True)
def correlative_search(fv: FieldView, pts: ScanPoints, x0, y0, th0, hxy, hth, steps, scale):
    """The pose of least Cauchy cost (``scale``, m) on a (2 steps + 1)^3 grid around
    (x0, y0, th0), ``hxy`` m and ``hth`` rad to either side; ties go to the pose nearest it."""
    fv = borrowed_field(fv)
    pts = borrowed_points(pts)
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
                # ties go to the pose nearest the prediction
                tie = 1e-9 * (a * a + b * b + e * e)
                cost = _cost_below(fv, pts, x, y, th, scale, tie, best)
                if cost < best:
                    best = cost
                    bx = x
                    by = y
                    bth = th
    return bx, by, bth
