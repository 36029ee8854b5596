"""Integrating one scan into the occupancy grid's cells: the numba kernels of the map's update.

Static endpoints are marked first; then each beam's ray is traversed (Amanatides-Woo, ``clear_ray``)
and the cells it crosses cleared, marked ever-clear when the rules of ``grounding.map.occupancy`` hold,
and stamped *vacated* when a cell once held occupied is so seen clear (an object the map held there
has moved: ``grounding.objects.motion.receding_readings``).
The kernels take the grid through named structures (``GridCells``, ``UpdateRules``, ``PosedScan``),
so that a swapped argument cannot go unnoticed. Handing numba a named tuple costs microseconds
per call (it is typed field by field in Python), so the grid calls them through its kept plain
tuple of cells and its rules as one float64 array (``pack_rules``), which ``unpack_cells`` and
``unpack_rules`` name again inside the compiled code, where that costs nothing.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numba
import numpy as np

from grounding.map.surfaces import add_endpoint, flag_around

if TYPE_CHECKING:
    from grounding.map.grid_config import GridConfig

__all__ = [
    "GridCells",
    "PosedScan",
    "UpdateRules",
    "beam_geometry",
    "beams_box",
    "clear_ray",
    "integrate_beams",
    "integrate_scan",
    "pack_rules",
    "ray_start",
    "scan_box",
    "unpack_cells",
    "unpack_rules",
]


class GridCells(NamedTuple):
    """The per-cell arrays a scan's integration writes, and where cell (0, 0) lies.

    Args:
        log_odds: float32 (nx, ny).
        ever_clear: bool (nx, ny), the paper's mark.
        hit_stamp: int32 (nx, ny), the last update whose static endpoint fell in each cell.
        moments: float32 (nx, ny, 7), the static endpoints' moments (``grounding.map.surfaces``).
        surface_dirty: bool (nx, ny), the surface patches to refit.
        reflect: float32 (nx, ny, 4), see ``OccupancyGrid.reflections``.
        xmin: x of the lower-left corner of cell (0, 0), m.
        ymin: y of that corner, m.
        res: the cell side, m.
        occupied_since: int32 (nx, ny), the update at which a static endpoint first made it
            occupied since it was last vacated (0: not since).
        vacated: int32 (nx, ny), the last update at which a cell once occupied was seen clear
            with high confidence (0: never).
    """

    log_odds: np.ndarray
    ever_clear: np.ndarray
    hit_stamp: np.ndarray
    moments: np.ndarray
    surface_dirty: np.ndarray
    reflect: np.ndarray
    xmin: float
    ymin: float
    res: float
    occupied_since: np.ndarray
    vacated: np.ndarray


class UpdateRules(NamedTuple):
    """A ``GridConfig``'s update rules as the kernels read them (see ``GridConfig``).

    ``decay`` is the reflection counts' forgetting factor, ``1 - 1 / reflection_memory``;
    ``sweep_bins`` the strips of ``GridConfig.sweep_bins``.
    """

    l_occ: float
    l_free: float
    l_min: float
    l_max: float
    occ_thr: float
    clear_thr: float
    decay: float
    max_reflection: float
    min_spread: float
    dense_spacing: float
    hit_margin: float
    grazing_cells: float
    max_margin: float
    dynamic_margin: float
    max_count: float
    l_free_no_return: float
    no_return_range: float
    no_return_margin: float
    vacated_reflection: float
    vacated_after: float
    sweep_bins: int
    pinned_var: float

    @classmethod
    def of(cls, c: GridConfig) -> UpdateRules:
        """The rules of a grid configuration."""
        return cls(
            float(c.l_occ), float(c.l_free), float(c.l_min), float(c.l_max),
            float(c.occupied_threshold), float(c.clear_threshold),
            1.0 - 1.0 / c.reflection_memory, float(c.max_reflection), float(c.min_spread),
            float(c.dense_spacing), float(c.hit_margin), float(c.grazing_cells),
            float(c.max_margin), float(c.dynamic_margin), float(c.max_count),
            float(c.l_free_no_return), float(c.no_return_range), float(c.no_return_margin),
            float(c.vacated_reflection), float(c.vacated_after),
            int(c.sweep_bins), float(c.pinned_sigma) ** 2,
        )  # fmt: skip


def pack_rules(rules: UpdateRules) -> np.ndarray:
    """The rules as float64[22] in ``UpdateRules``' field order (``unpack_rules`` names them)."""
    return np.array(rules, dtype=np.float64)


@numba.njit(cache=True, inline="always")
def unpack_rules(a) -> UpdateRules:  # pragma: no cover - compiled
    """The ``UpdateRules`` of ``pack_rules``' array (in compiled code; every value as it was:
    the floats are the same float64, ``sweep_bins`` a whole number)."""
    return UpdateRules(
        a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9], a[10], a[11], a[12], a[13],
        a[14], a[15], a[16], a[17], a[18], a[19], int(a[20]), a[21],
    )  # fmt: skip


@numba.njit(cache=True, inline="always")
def unpack_cells(t) -> GridCells:  # pragma: no cover - compiled
    """The ``GridCells`` of a plain tuple of its fields in order (in compiled code)."""
    return GridCells(t[0], t[1], t[2], t[3], t[4], t[5], t[6], t[7], t[8], t[9], t[10])


class PosedScan(NamedTuple):
    """One scan and the laser's pose in the map frame.

    Args:
        x: the laser's x, m.
        y: its y, m.
        heading: its heading, rad.
        ranges: float64[n], m.
        bearings: float64[n], rad about the heading.
        range_max: readings at or above it are no-returns, m.
        static: bool[n], False for readings classified dynamic.
        weak_x: the unit direction (map frame) along which the pose is known less well, x.
        weak_y: ... its y.
        weak_var: the pose's variance along it beyond a pinned estimate's, m^2 (0: none; see
            ``GridConfig.pinned_sigma``).
    """

    x: float
    y: float
    heading: float
    ranges: np.ndarray
    bearings: np.ndarray
    range_max: float
    static: np.ndarray
    weak_x: float = 0.0
    weak_y: float = 0.0
    weak_var: float = 0.0


@numba.njit(cache=True, inline="always")
def _bump(log_odds, surface_dirty, i, j, delta, rules, flips, nflip):
    """Adds ``delta`` to one hit cell, clamps, records an occupied-state flip.

    A hit never marks a cell ever-clear: it has just reflected a beam.
    """
    before = log_odds[i, j]
    after = before + delta
    if after < rules.l_min:
        after = rules.l_min
    elif after > rules.l_max:
        after = rules.l_max
    log_odds[i, j] = after
    if (before > rules.occ_thr) != (after > rules.occ_thr):
        flag_around(surface_dirty, i, j)
        if nflip < flips.shape[0]:
            flips[nflip, 0] = i
            flips[nflip, 1] = j
        nflip += 1
    return nflip


@numba.njit(cache=True, inline="always")
def _quiet(reflect, ci, cj, max_reflection):
    """Whether no cell of the 3 x 3 around (ci, cj) recently reflected more than
    ``max_reflection`` of the beams that observed it."""
    for i in range(max(ci - 1, 0), min(ci + 2, reflect.shape[0])):
        for j in range(max(cj - 1, 0), min(cj + 2, reflect.shape[1])):
            if reflect[i, j, 0] > max_reflection * reflect[i, j, 1]:
                return False
    return True


@numba.njit(cache=True)
def _free_margins(ex, ey, ok, dx, dy, rules, res, max_gap):
    """How far short of its endpoint each static beam stops clearing, m.

    A beam that meets a surface at a shallow angle runs within a cell of it for a long way
    (``res / sin(incidence)``), and clearing there would erase the surface itself. The incidence
    comes from the surface through the neighbouring endpoints; a beam with no close neighbour on
    either side gets ``max_margin``, which is conservative.
    """
    hit_margin = rules.hit_margin
    grazing_cells = rules.grazing_cells
    max_margin = rules.max_margin
    n = ex.shape[0]
    out = np.empty(n)
    for b in range(n):
        out[b] = max_margin
        if not ok[b]:
            continue
        lo = b - 1 if b > 0 and ok[b - 1] else b
        hi = b + 1 if b + 1 < n and ok[b + 1] else b
        if lo == hi:
            continue
        # drop a neighbour across a depth jump: it lies on another surface
        if lo != b and math.hypot(ex[lo] - ex[b], ey[lo] - ey[b]) > max_gap:
            lo = b
        if hi != b and math.hypot(ex[hi] - ex[b], ey[hi] - ey[b]) > max_gap:
            hi = b
        if lo == hi:
            continue
        tx = ex[hi] - ex[lo]
        ty = ey[hi] - ey[lo]
        tn = math.hypot(tx, ty)
        if tn == 0.0:
            continue
        s = abs(dx[b] * ty - dy[b] * tx) / tn
        m = hit_margin + grazing_cells * res / max(s, 1e-6)
        out[b] = m if m < max_margin else max_margin
    return out


@numba.njit(cache=True)
def _endpoint_weights(ex, ey, ok, dx, dy, ux, uy, var, pinned_var, max_gap, normal_var):
    """Each static endpoint's weight in its cell's moments: ``pinned_var / (pinned_var + var
    (n . u)^2)``, ``n`` the normal of the surface through its neighbours' endpoints (the beam's
    direction without close neighbours), ``u`` the direction the pose is known less well along
    by ``var``: the endpoint's place along the surface's normal is that uncertain (a side wall
    seen while the pose drifts along it keeps full weight; an end wall seen then counts little,
    so the map keeps where it saw it from a pose it knew). ``normal_var`` receives ``var (n .
    u)^2``, the pose's variance along the normal."""
    n = ex.shape[0]
    out = np.ones(n)
    normal_var[:] = 0.0
    if var <= 0.0:
        return out
    for b in range(n):
        if not ok[b]:
            continue
        nx_ = dx[b]
        ny_ = dy[b]
        lo = b - 1 if b > 0 and ok[b - 1] else b
        hi = b + 1 if b + 1 < n and ok[b + 1] else b
        if lo != b and math.hypot(ex[lo] - ex[b], ey[lo] - ey[b]) > max_gap:
            lo = b
        if hi != b and math.hypot(ex[hi] - ex[b], ey[hi] - ey[b]) > max_gap:
            hi = b
        if lo != hi:
            tx = ex[hi] - ex[lo]
            ty = ey[hi] - ey[lo]
            tn = math.hypot(tx, ty)
            if tn > 0.0:
                nx_ = -ty / tn
                ny_ = tx / tn
        c = nx_ * ux + ny_ * uy
        normal_var[b] = var * c * c
        out[b] = pinned_var / (pinned_var + normal_var[b])
    return out


@numba.njit(cache=True, inline="always")
def ray_start(gx0, gy0, ddx, ddy, gl):
    """The Amanatides-Woo traversal's start for a ray from (gx0, gy0) (in cells) along the unit
    direction (ddx, ddy) for ``gl`` cells.

    Returns (i, j, step_i, step_j, t_max_x, t_max_y, t_dx, t_dy, n_steps): the first cell, the
    steps, the ray parameters (in cells) of the next x and y boundaries and between boundaries,
    and how many steps reach the cell holding the ray's end. Step to x when ``t_max_x < t_max_y``.
    """
    i = int(math.floor(gx0))
    j = int(math.floor(gy0))
    i_end = int(math.floor(gx0 + ddx * gl))
    j_end = int(math.floor(gy0 + ddy * gl))
    step_i = 1 if ddx > 0 else -1
    step_j = 1 if ddy > 0 else -1
    t_max_x = 1e300
    t_dx = 1e300
    t_max_y = 1e300
    t_dy = 1e300
    if ddx != 0.0:
        nxt = (i + 1.0) if ddx > 0 else float(i)
        t_max_x = (nxt - gx0) / ddx
        t_dx = abs(1.0 / ddx)
    if ddy != 0.0:
        nxt = (j + 1.0) if ddy > 0 else float(j)
        t_max_y = (nxt - gy0) / ddy
        t_dy = abs(1.0 / ddy)
    n_steps = abs(i_end - i) + abs(j_end - j)
    return i, j, step_i, step_j, t_max_x, t_max_y, t_dx, t_dy, n_steps


@numba.njit(cache=True, inline="always")
def clear_ray(
    cells, rules, gx0, gy0, ddx, ddy, length, orient, dense2, stamp, flips, nflip, l_free, guarded
):
    """Clears the cells one beam crosses, from the laser at (gx0, gy0) (in cells) along the unit
    direction (ddx, ddy) for ``length`` m, each by ``l_free``; returns the flip count so far.

    ``orient`` is the beam's direction mod pi (the line a cell is seen free along) and ``dense2``
    the squared ``dense_range`` in cells. A cell hit by this scan (``hit_stamp == stamp``) is
    not cleared; see ``integrate_scan`` for the mark. A ``guarded`` ray (a no-return's) stops at
    the first cell with an occupied cell in its 3 x 3: a dropout in front of a wall the map
    holds must not wear the wall down.
    """
    log_odds = cells.log_odds
    ever_clear = cells.ever_clear
    hit_stamp = cells.hit_stamp
    moments = cells.moments
    reflect = cells.reflect
    nx = log_odds.shape[0]
    ny = log_odds.shape[1]
    l_min = rules.l_min
    decay = rules.decay
    max_reflection = rules.max_reflection
    cap = flips.shape[0]
    i, j, step_i, step_j, t_max_x, t_max_y, t_dx, t_dy, n_steps = ray_start(
        gx0, gy0, ddx, ddy, length / cells.res
    )
    occ_thr = rules.occ_thr
    sweep_bins = rules.sweep_bins
    sweep_full = (1 << sweep_bins) - 1 if sweep_bins > 0 else 0
    for _ in range(n_steps + 1):
        if guarded and 0 <= i < nx and 0 <= j < ny and log_odds[i, j] > l_min:
            blocked = False
            for ii in range(max(i - 1, 0), min(i + 2, nx)):
                for jj in range(max(j - 1, 0), min(j + 2, ny)):
                    if log_odds[ii, jj] > occ_thr:
                        blocked = True
            if blocked:
                break
        # most cells a beam crosses are ever-clear at the clamp already and quiet, with
        # nothing left to learn: test that before the stamp (a loud one must keep forgetting,
        # or it would keep its neighbours from the mark for good)
        if (
            0 <= i < nx
            and 0 <= j < ny
            and (
                log_odds[i, j] > l_min
                or not ever_clear[i, j]
                or reflect[i, j, 0] > max_reflection * reflect[i, j, 1]
            )
            and hit_stamp[i, j] != stamp
        ):
            before = log_odds[i, j]
            after = max(before + l_free, l_min)
            log_odds[i, j] = after
            reflect[i, j, 0] *= decay
            reflect[i, j, 1] = decay * reflect[i, j, 1] + 1.0
            seen = reflect[i, j, 2]
            ci = i + 0.5 - gx0
            cj = j + 0.5 - gy0
            if ci * ci + cj * cj <= dense2:
                reflect[i, j, 2] = -1.0  # seen from near, where beams lie densely
            elif seen >= 0.0:
                if seen == 0.0:
                    reflect[i, j, 2] = orient + 1.0  # the first line it was seen free along
                else:
                    d = abs(orient + 1.0 - seen)
                    if min(d, math.pi - d) > rules.min_spread:
                        reflect[i, j, 2] = -1.0  # seen free along two different lines
                if sweep_full > 0:
                    # which strip of the cell's width the beam passed through (the cell
                    # centre's signed offset from the ray, in cells)
                    strip = int(math.floor((ci * ddy - cj * ddx + 0.5) * sweep_bins))
                    if 0 <= strip < sweep_bins:
                        strips = int(reflect[i, j, 3]) | (1 << strip)
                        reflect[i, j, 3] = float(strips)
                        if strips == sweep_full:
                            reflect[i, j, 2] = -1.0  # beams swept across its whole width
            if (
                after < rules.clear_thr
                and reflect[i, j, 2] < 0.0
                and not ever_clear[i, j]  # (marked already: its 3 x 3 need not be asked)
                and _quiet(reflect, i, j, max_reflection)
            ):
                ever_clear[i, j] = True
            if (
                cells.occupied_since[i, j] > 0
                and stamp - cells.occupied_since[i, j] >= rules.vacated_after
                and after < rules.clear_thr
                and _quiet(reflect, i, j, rules.vacated_reflection)
            ):
                # held occupied, now seen clear with confidence: what the map held here moved
                cells.occupied_since[i, j] = 0
                cells.vacated[i, j] = stamp
            if before > rules.occ_thr and after <= rules.occ_thr:
                # the surface is gone: forget where it was
                for q in range(moments.shape[2]):
                    moments[i, j, q] = 0.0
                flag_around(cells.surface_dirty, i, j)
                if nflip < cap:
                    flips[nflip, 0] = i
                    flips[nflip, 1] = j
                nflip += 1
        if t_max_x < t_max_y:
            t_max_x += t_dx
            i += step_i
        else:
            t_max_y += t_dy
            j += step_j
    return nflip


@numba.njit(cache=True, inline="always")
def beam_geometry(scan: PosedScan):  # pragma: no cover - compiled
    """Each beam's unit direction (dx, dy) in the map frame, its endpoint (ex, ey), whether it
    returned (``valid``: 0 < range < range_max; NaN is not) and whether it returned as a static reading
    (``hit_ok``): float64[n] x 4, bool[n] x 2."""
    ox = scan.x
    oy = scan.y
    heading = scan.heading
    ranges = scan.ranges
    bearings = scan.bearings
    static = scan.static
    n = ranges.shape[0]
    dx = np.empty(n)
    dy = np.empty(n)
    ex = np.empty(n)
    ey = np.empty(n)
    valid = np.zeros(n, dtype=np.bool_)
    hit_ok = np.zeros(n, dtype=np.bool_)
    for b in range(n):
        a = heading + bearings[b]
        dx[b] = math.cos(a)
        dy[b] = math.sin(a)
        r = ranges[b]
        valid[b] = r < scan.range_max and r > 0.0
        ex[b] = ox + dx[b] * r
        ey[b] = oy + dy[b] * r
        hit_ok[b] = valid[b] and static[b]
    return dx, dy, ex, ey, valid, hit_ok


@numba.njit(cache=True, inline="always")
def beams_box(x, y, dx, dy, ex, ey, valid, ranges, range_max, reach):  # pragma: no cover
    """``scan_box`` from ``beam_geometry``'s arrays, the same values (``x + r cos`` is ``x +
    cos r``): the box holding the laser at (x, y), every return's endpoint and, for ``reach``
    > 0, every no-return's (a reading at or above ``range_max``) ray up to ``reach``; an
    invalid reading (NaN, at most 0) reaches nowhere."""
    xlo = xhi = x
    ylo = yhi = y
    far = reach > 0.0 and reach < range_max
    for b in range(dx.shape[0]):
        if valid[b]:
            px = ex[b]
            py = ey[b]
        elif far and ranges[b] >= range_max:
            px = x + dx[b] * reach
            py = y + dy[b] * reach
        else:
            continue
        xlo = min(xlo, px)
        xhi = max(xhi, px)
        ylo = min(ylo, py)
        yhi = max(yhi, py)
    return xlo, xhi, ylo, yhi


@numba.njit(cache=True)
def integrate_scan(cells: GridCells, rules: UpdateRules, scan: PosedScan, stamp, flips):
    """Integrates one scan into the grid in place (Amanatides-Woo traversal); returns the flip count.

    Static endpoints are marked first and stamped with ``stamp`` in ``hit_stamp``; a cell hit by
    this scan is not cleared by this scan's other beams (``clear_ray``). ``reflect`` holds each
    cell's forgetting counts of reflections and of beams (hits plus passes), each multiplied by
    ``decay`` whenever the cell is observed, and the lines it was crossed along. A crossed cell
    becomes ever-clear when its log-odds is below ``clear_thr``, it was crossed within
    ``dense_range`` of the laser, along lines at least ``min_spread`` apart or by passing beams
    through each of its ``sweep_bins`` strips, and no cell of its
    3 x 3 reflected more than ``max_reflection`` of its beams. ``flips`` (int64 (cap, 2))
    receives the cells whose occupied state changed (possibly twice); a return value above its
    capacity means some were not recorded. The surface patches near every hit cell and every
    flipped cell are flagged in ``surface_dirty`` for refitting.
    """
    return integrate_beams(cells, rules, scan, stamp, flips, beam_geometry(scan))


@numba.njit(cache=True, inline="always")
def integrate_beams(cells, rules, scan, stamp, flips, geometry):  # pragma: no cover - compiled
    """``integrate_scan`` with the scan's ``beam_geometry`` computed already."""
    dx, dy, ex, ey, valid, hit_ok = geometry
    log_odds = cells.log_odds
    reflect = cells.reflect
    xmin = cells.xmin
    ymin = cells.ymin
    res = cells.res
    ox = scan.x
    oy = scan.y
    heading = scan.heading
    ranges = scan.ranges
    bearings = scan.bearings
    static = scan.static
    decay = rules.decay
    nx = log_odds.shape[0]
    ny = log_odds.shape[1]
    n = ranges.shape[0]
    nflip = 0
    gx0 = (ox - xmin) / res
    gy0 = (oy - ymin) / res
    # within dense_range, where neighbouring beams lie at most dense_spacing apart
    increment = abs(bearings[n - 1] - bearings[0]) / (n - 1) if n > 1 else 0.0
    dense = rules.dense_spacing / increment if increment > 0.0 else 0.0
    dense2 = (dense / res) ** 2
    orient = np.empty(n)
    for b in range(n):
        orient[b] = (heading + bearings[b]) % math.pi
    margins = _free_margins(ex, ey, hit_ok, dx, dy, rules, res, 0.3)
    normal_var = np.empty(n)
    weights = _endpoint_weights(
        ex, ey, hit_ok, dx, dy, scan.weak_x, scan.weak_y, scan.weak_var, rules.pinned_var, 0.3,
        normal_var,
    )  # fmt: skip
    for b in range(n):
        if hit_ok[b]:
            ie = int(math.floor((ex[b] - xmin) / res))
            je = int(math.floor((ey[b] - ymin) / res))
            if 0 <= ie < nx and 0 <= je < ny:
                cells.hit_stamp[ie, je] = stamp
                flag_around(cells.surface_dirty, ie, je)
                # where in the cell the surface lies, for sub-cell matching
                u = ex[b] - (xmin + ie * res)
                v = ey[b] - (ymin + je * res)
                add_endpoint(
                    cells.moments, ie, je, u, v, rules.max_count, weights[b], normal_var[b]
                )
                # the cell reflected: its (forgetting) share of reflected beams rises
                reflect[ie, je, 0] = decay * reflect[ie, je, 0] + 1.0
                reflect[ie, je, 1] = decay * reflect[ie, je, 1] + 1.0
                nflip = _bump(
                    log_odds, cells.surface_dirty, ie, je, rules.l_occ, rules, flips, nflip
                )
                if log_odds[ie, je] > rules.occ_thr and cells.occupied_since[ie, je] == 0:
                    cells.occupied_since[ie, je] = stamp
    reach = min(rules.no_return_range, scan.range_max - rules.no_return_margin)
    for b in range(n):
        if not valid[b]:
            # a no-return (at or above range_max, +inf): nothing within range_max along it,
            # weaker evidence of free space up to ``reach`` (a costmap's raytrace range with
            # inf_is_valid). An invalid reading (NaN, -inf, at most 0: REP 117's erroneous or
            # too-close ones) tells nothing of free space: it neither clears nor marks.
            if reach > 0.0 and ranges[b] >= scan.range_max:
                nflip = clear_ray(
                    cells, rules, gx0, gy0, dx[b], dy[b], reach, orient[b], dense2, stamp,
                    flips, nflip, rules.l_free_no_return, True,
                )  # fmt: skip
            continue
        length = ranges[b] - (margins[b] if static[b] else rules.dynamic_margin)
        if length <= 0.0:
            continue
        nflip = clear_ray(
            cells, rules, gx0, gy0, dx[b], dy[b], length, orient[b], dense2, stamp, flips, nflip,
            rules.l_free, False,
        )  # fmt: skip
    return nflip


@numba.njit(cache=True)
def scan_box(x, y, th, ranges, bearings, range_max, reach=0.0):
    """The box (xlo, xhi, ylo, yhi) holding the laser, every endpoint with a return and, for
    ``reach`` > 0, every no-return's (at or above ``range_max``) ray up to ``reach``."""
    xlo = xhi = x
    ylo = yhi = y
    for b in range(ranges.shape[0]):
        r = ranges[b]
        if r >= range_max and reach > 0.0:  # a no-return's ray (an invalid reading: none)
            r = reach
        if r < range_max and r > 0.0:
            ex = x + r * math.cos(th + bearings[b])
            ey = y + r * math.sin(th + bearings[b])
            xlo = min(xlo, ex)
            xhi = max(xhi, ex)
            ylo = min(ylo, ey)
            yhi = max(yhi, ey)
    return xlo, xhi, ylo, yhi
