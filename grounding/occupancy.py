"""The static map: a log-odds occupancy grid that also marks every cell ever believed clear.

The grid follows Thrun, Burgard & Fox (2005): each beam clears the cells it crosses and, when it is
a static reading, makes its endpoint cell more likely occupied. Beside the usual log-odds it keeps
the paper's mark (Modayil & Kuipers, "Formation of Trackers"): a boolean per cell, set once the
cell's log-odds falls below a strong threshold and never reset. A reading whose endpoint lands in
such a cell violates the static world and is dynamic.

Log-odds assume a cell is wholly full or empty and its beams independent. A 2 cm chair leg fills
part of a 5 cm cell, beams passing beside it drive its log-odds down while others keep ending on
it, and at 3 m a leg can fall between two beams; a face seen edge-on hides along the beams that
graze it. Once such a cell was ever-clear, the readings on it were dynamic, never again integrated
as hits, and the leg became a tracker for good (13 to 64 trackers in 300 s of ``clutter``, where
nothing moves). So the mark asks for more than low log-odds:

- no cell of its 3 x 3 reflects: at most ``max_reflection`` of the beams that recently observed
  each ended in it (Thrun et al.'s reflection rate, with forgetting, so the cells of an object
  taken away do become ever-clear once beams cross them);
- beyond ``dense_range`` (4 m), where beams lie 7 cm apart or more, it was seen free along two
  lines at least ``min_spread`` apart (not only edge-on, not only between the same two beams);
  nearer, one line suffices, so a robot standing still sees the space around it clear.

From one spot, a cell crossed beside a thin leg between two beams is no different from clear
floor, and the experimenter may put an object on floor seen so (``push`` needs such cells up to
about 3.5 m away): between 2.3 m (where 1-degree beams lie 4 cm apart) and ``dense_range`` a leg
can still turn ever-clear when the robot stands still at the start.

Frames and indexing: cell ``(i, j)`` covers ``[xmin + i*res, xmin + (i+1)*res) x
[ymin + j*res, ymin + (j+1)*res)``; arrays are indexed ``[i, j]`` (x first), so draw them with
``imshow(a.T, origin="lower", extent=grid.extent)``. Cell boundaries lie on the global lattice
``k * res``, so the grid can grow by whole cells without resampling.

Extent and memory: by default the grid starts as ``initial_size`` metres around ``center`` and grows
(by ``grow_margin`` beyond what a scan needs) whenever a scan reaches outside it; it costs about
62 bytes per cell (float32 log-odds, float32 likelihood field, int32 hit stamp, two bools, six
float32 endpoint moments, a four-float32 surface patch and two float32 reflection counts), so the
sim's room (16 x 16 m first grid) takes 0.1 M cells (6.4 MB) and loop5's 39 x 39 m building 0.6 M
cells (38 MB).
``max_cells`` bounds it. A fixed ``extent`` turns growth off; readings beyond it are then ignored.

Beams that read ``range_max`` or more are no-returns: they neither clear nor mark (a dropout in
front of a wall must not clear the wall). Dynamic readings clear their ray up to
``dynamic_margin`` short of the endpoint and never mark it occupied, so an object never enters the
static map. Static readings mark their endpoint's cell and clear their ray up to a margin short of
it that grows as the beam meets the surface more obliquely (see ``GridConfig.hit_margin``): a
grazing beam runs inside the wall's cells for a long way and would otherwise erase the wall, whose
cells would then be ever-clear and its readings dynamic. A cell hit by a scan is not cleared by
that scan's other beams.

For matching below the cell size, each cell keeps the moments of the static endpoints that fell in
it, and a surface patch (mean and, along a wall, the normal) fitted over its 3 x 3 neighbourhood:
the localizer matches readings to these lines, not to cell centres.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np
from scipy import ndimage

from sim.sensors import Pose

__all__ = [
    "ConsistencyMeter",
    "GridConfig",
    "OccupancyGrid",
    "fit_surface",
    "integrate_scan",
    "surface_of",
    "scan_consistency",
]


@dataclass(frozen=True)
class GridConfig:
    """How the occupancy grid is built and updated.

    Args:
        resolution: cell side, m.
        l_occ: log-odds added to a static endpoint's cell.
        l_free: log-odds added to each cell a beam crosses (negative).
        l_min: lower clamp of the log-odds (keeps a cleared cell able to fill again).
        l_max: upper clamp of the log-odds.
        occupied_threshold: a cell is occupied when its log-odds exceeds this.
        clear_threshold: a cell is marked ever-clear when its log-odds falls below this
            (the paper's "believed clear with high confidence"; -3 is p < 0.05).
        max_reflection: a cell is marked ever-clear only while at most this share of the beams
            that recently observed it ended in it (see ``reflection_memory``). The log-odds
            treat a cell as wholly full or empty, but a chair leg (2 cm) fills a fraction of a
            5 cm cell: the beams passing beside it drive its log-odds down although it keeps
            reflecting, and once ever-clear its readings would be dynamic, never again integrated
            as hits. A cell of free space reflects nothing. 1 turns the test off.
        reflection_memory: the reflection counts forget with factor ``1 - 1 / reflection_memory``
            per observation of the cell (about that many recent beams count), so the cells of an
            object taken away do become ever-clear once enough beams have crossed them.
        min_spread: a cell farther than ``dense_range`` from the laser is marked ever-clear only
            once beams crossed it along two lines at least this far apart in direction, rad:
            there the beams lie far apart (7 cm at 4 m for 1-degree beams), and a leg between
            two of them, or a face seen edge-on, may hide in a cell they cross.
            0 turns it off.
        dense_range: see ``min_spread``, m. Nearer, one line suffices (so a robot standing still
            still sees the space around it clear).
        hit_margin: a static beam clears its ray up to this far short of its endpoint, m,
            plus ``grazing_cells * resolution / sin(incidence)`` (at most ``max_margin``), where
            the incidence is the angle between the beam and the surface through its
            neighbours' endpoints: a shallow beam would otherwise erase the surface it hits.
        grazing_cells: see ``hit_margin``.
        max_margin: see ``hit_margin``, m.
        dynamic_margin: a dynamic beam clears its ray up to this far short of its endpoint, m.
        initial_size: (width, height) of the first grid, m, centred on ``center``.
        grow_margin: extra room added around what a scan needs when the grid grows, m.
        extent: a fixed (xmin, xmax, ymin, ymax), m; growth is off when set.
        max_cells: the grid refuses to grow beyond this many cells.
        field_max_dist: the likelihood field is the distance to the nearest occupied cell,
            truncated at this, m.
        max_count: a cell's endpoint moments are halved when their count reaches this, so
            the surface's position follows recent evidence.
        planar: a cell's surface patch is a line (with a normal, for point-to-line matching)
            when its endpoints' smaller spread is below this share of the larger.
    """

    resolution: float = 0.05
    l_occ: float = 0.85
    l_free: float = -0.4
    l_min: float = -4.0
    l_max: float = 4.0
    occupied_threshold: float = 0.0
    clear_threshold: float = -3.0
    max_reflection: float = 0.05
    reflection_memory: float = 20.0
    min_spread: float = 0.1
    dense_range: float = 4.0
    hit_margin: float = 0.05
    grazing_cells: float = 1.5
    max_margin: float = 1.0
    dynamic_margin: float = 0.1
    initial_size: tuple[float, float] = (16.0, 16.0)
    grow_margin: float = 4.0
    extent: tuple[float, float, float, float] | None = None
    max_cells: int = 40_000_000
    field_max_dist: float = 0.5
    max_count: float = 256.0
    planar: float = 0.2

    def __post_init__(self) -> None:
        if not (self.resolution > 0 and math.isfinite(self.resolution)):
            raise ValueError(f"resolution must be positive, actual value: {self.resolution}")
        if not self.l_occ > 0:
            raise ValueError(f"l_occ must be positive, actual value: {self.l_occ}")
        if not self.l_free < 0:
            raise ValueError(f"l_free must be negative, actual value: {self.l_free}")
        if not self.l_min < self.clear_threshold < self.occupied_threshold < self.l_max:
            raise ValueError(
                "the log-odds levels must satisfy l_min < clear_threshold < occupied_threshold "
                f"< l_max, actual values: {self.l_min}, {self.clear_threshold}, "
                f"{self.occupied_threshold}, {self.l_max}"
            )
        if not 0.0 <= self.max_reflection <= 1.0:
            raise ValueError(
                f"max_reflection must be in [0, 1], actual value: {self.max_reflection}"
            )
        if not self.reflection_memory >= 1.0:
            raise ValueError(
                f"reflection_memory must be >= 1, actual value: {self.reflection_memory}"
            )
        if self.hit_margin < 0 or self.dynamic_margin < 0:
            raise ValueError(
                "hit_margin and dynamic_margin must be >= 0, actual values: "
                f"{self.hit_margin}, {self.dynamic_margin}"
            )
        if self.field_max_dist <= 0:
            raise ValueError(
                f"field_max_dist must be positive, actual value: {self.field_max_dist}"
            )
        if self.extent is not None:
            xmin, xmax, ymin, ymax = self.extent
            if not (xmax > xmin and ymax > ymin):
                raise ValueError(
                    f"extent must be (xmin, xmax, ymin, ymax) with xmax > xmin and ymax > ymin, "
                    f"actual value: {self.extent}"
                )


# ---------------------------------------------------------------------------------------------
# Hot loops


@numba.njit(cache=True)
def _bump(log_odds, surface_dirty, i, j, delta, l_min, l_max, occ_thr, flips, nflip):
    """Adds ``delta`` to one hit cell, clamps, records an occupied-state flip.

    A hit never marks a cell ever-clear: it has just reflected a beam.
    """
    before = log_odds[i, j]
    after = before + delta
    if after < l_min:
        after = l_min
    elif after > l_max:
        after = l_max
    log_odds[i, j] = after
    if (before > occ_thr) != (after > occ_thr):
        _flag_around(surface_dirty, i, j)
        if nflip < flips.shape[0]:
            flips[nflip, 0] = i
            flips[nflip, 1] = j
        nflip += 1
    return nflip


@numba.njit(cache=True, inline="always")
def _flag_around(flags, ci, cj):
    """Sets the flags of the 3 x 3 cells around (ci, cj)."""
    for i in range(max(ci - 1, 0), min(ci + 2, flags.shape[0])):
        for j in range(max(cj - 1, 0), min(cj + 2, flags.shape[1])):
            flags[i, j] = True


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
def _free_margins(ex, ey, ok, dx, dy, hit_margin, res, grazing_cells, max_margin, max_gap):
    """How far short of its endpoint each static beam stops clearing, m.

    A beam that meets a surface at a shallow angle runs within a cell of it for a long way
    (``res / sin(incidence)``), and clearing there would erase the surface itself. The incidence
    comes from the surface through the neighbouring endpoints; a beam with no close neighbour on
    either side gets ``max_margin``, which is conservative.
    """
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
def integrate_scan(
    log_odds,
    ever_clear,
    hit_stamp,
    moments,
    surface_dirty,
    reflect,
    max_count,
    stamp,
    xmin,
    ymin,
    res,
    ox,
    oy,
    heading,
    ranges,
    bearings,
    range_max,
    static,
    l_occ,
    l_free,
    l_min,
    l_max,
    occ_thr,
    clear_thr,
    decay,
    max_reflection,
    min_spread,
    dense_range,
    hit_margin,
    grazing_cells,
    max_margin,
    dynamic_margin,
    flips,
):
    """Integrates one scan into the grid in place (Amanatides-Woo traversal); returns the flip count.

    Static endpoints are marked first and stamped with ``stamp`` in ``hit_stamp``; a cell hit by
    this scan is not cleared by this scan's other beams. ``reflect`` (float32 (nx, ny, 3), see
    ``OccupancyGrid.reflections``) holds each cell's forgetting counts of reflections and of beams
    (hits plus passes), each multiplied by ``decay`` whenever the cell is observed, and the lines
    it was crossed along. A crossed cell becomes ever-clear when its log-odds is below
    ``clear_thr``, it was crossed within ``dense_range`` of the laser or along lines at least
    ``min_spread`` apart, and no cell of its 3 x 3 reflected more than ``max_reflection`` of its
    beams. ``flips``
    (int64 (cap, 2)) receives the cells whose occupied state changed (possibly twice); a return
    value above its capacity means some were not recorded. The surface patches near every hit cell
    and every flipped cell are flagged in ``surface_dirty`` for refitting.
    """
    nx = log_odds.shape[0]
    ny = log_odds.shape[1]
    n = ranges.shape[0]
    nflip = 0
    cap = flips.shape[0]
    gx0 = (ox - xmin) / res
    gy0 = (oy - ymin) / res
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
        valid[b] = r < range_max and r > 0.0
        ex[b] = ox + dx[b] * r
        ey[b] = oy + dy[b] * r
        hit_ok[b] = valid[b] and static[b]
    dense2 = (dense_range / res) ** 2
    orient = np.empty(n)
    for b in range(n):
        orient[b] = (heading + bearings[b]) % math.pi
    margins = _free_margins(ex, ey, hit_ok, dx, dy, hit_margin, res, grazing_cells, max_margin, 0.3)
    for b in range(n):
        if hit_ok[b]:
            ie = int(math.floor((ex[b] - xmin) / res))
            je = int(math.floor((ey[b] - ymin) / res))
            if 0 <= ie < nx and 0 <= je < ny:
                hit_stamp[ie, je] = stamp
                _flag_around(surface_dirty, ie, je)
                # where in the cell the surface lies, for sub-cell matching
                u = ex[b] - (xmin + ie * res)
                v = ey[b] - (ymin + je * res)
                mo = moments[ie, je]
                if mo[0] >= max_count:
                    for q in range(6):
                        mo[q] *= 0.5
                mo[0] += 1.0
                mo[1] += u
                mo[2] += v
                mo[3] += u * u
                mo[4] += u * v
                mo[5] += v * v
                # the cell reflected: its (forgetting) share of reflected beams rises
                reflect[ie, je, 0] = decay * reflect[ie, je, 0] + 1.0
                reflect[ie, je, 1] = decay * reflect[ie, je, 1] + 1.0
                nflip = _bump(
                    log_odds, surface_dirty, ie, je, l_occ, l_min, l_max, occ_thr, flips, nflip
                )
    for b in range(n):
        if not valid[b]:
            continue
        length = ranges[b] - (margins[b] if static[b] else dynamic_margin)
        if length <= 0.0:
            continue
        ddx = dx[b]
        ddy = dy[b]
        i = int(math.floor(gx0))
        j = int(math.floor(gy0))
        gl = length / res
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
        for _ in range(n_steps + 1):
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
                elif seen == 0.0:
                    reflect[i, j, 2] = orient[b] + 1.0  # the first line it was seen free along
                elif seen > 0.0:
                    d = abs(orient[b] + 1.0 - seen)
                    if min(d, math.pi - d) > min_spread:
                        reflect[i, j, 2] = -1.0  # seen free along two different lines
                if (
                    after < clear_thr
                    and reflect[i, j, 2] < 0.0
                    and _quiet(reflect, i, j, max_reflection)
                ):
                    ever_clear[i, j] = True
                if before > occ_thr and after <= occ_thr:
                    # the surface is gone: forget where it was
                    for q in range(6):
                        moments[i, j, q] = 0.0
                    _flag_around(surface_dirty, i, j)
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


@numba.njit(cache=True)
def _scan_box(x, y, th, ranges, bearings, range_max):
    """The box (xlo, xhi, ylo, yhi) holding the laser and every endpoint with a return."""
    xlo = xhi = x
    ylo = yhi = y
    for b in range(ranges.shape[0]):
        r = ranges[b]
        if r < range_max and r > 0.0:
            ex = x + r * math.cos(th + bearings[b])
            ey = y + r * math.sin(th + bearings[b])
            xlo = min(xlo, ex)
            xhi = max(xhi, ex)
            ylo = min(ylo, ey)
            yhi = max(yhi, ey)
    return xlo, xhi, ylo, yhi


@numba.njit(cache=True)
def fit_surface(log_odds, moments, occ_thr, res, bi, bj, planar):
    """The surface patch around cell (bi, bj) from the endpoints of the occupied 3 x 3 around it.

    Returns (count, mean u, mean v, normal x, normal y): the mean relative to the cell's corner,
    and the unit normal when the endpoints spread along a line (smaller eigenvalue below
    ``planar`` times the larger, at least 3 endpoints), else a zero normal (a point-like patch).
    """
    nx = log_odds.shape[0]
    ny = log_odds.shape[1]
    n = 0.0
    su = sv = suu = suv = svv = 0.0
    for i in range(bi - 1, bi + 2):
        if i < 0 or i >= nx:
            continue
        for j in range(bj - 1, bj + 2):
            if j < 0 or j >= ny:
                continue
            c = moments[i, j, 0]
            if c <= 0.0 or log_odds[i, j] <= occ_thr:
                continue
            ou = (i - bi) * res
            ov = (j - bj) * res
            u1 = moments[i, j, 1]
            v1 = moments[i, j, 2]
            n += c
            su += u1 + c * ou
            sv += v1 + c * ov
            suu += moments[i, j, 3] + 2.0 * ou * u1 + c * ou * ou
            suv += moments[i, j, 4] + ou * v1 + ov * u1 + c * ou * ov
            svv += moments[i, j, 5] + 2.0 * ov * v1 + c * ov * ov
    if n <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    mu = su / n
    mv = sv / n
    cuu = suu / n - mu * mu
    cuv = suv / n - mu * mv
    cvv = svv / n - mv * mv
    disc = math.sqrt(max(0.0, 0.25 * (cuu - cvv) ** 2 + cuv * cuv))
    lmax = 0.5 * (cuu + cvv) + disc
    lmin = 0.5 * (cuu + cvv) - disc
    if n >= 3.0 and lmax > 1e-6 and lmin < planar * lmax:
        phi = 0.5 * math.atan2(2.0 * cuv, cuu - cvv)
        return n, mu, mv, -math.sin(phi), math.cos(phi)
    return n, mu, mv, 0.0, 0.0


@numba.njit(cache=True)
def surface_of(log_odds, moments, surfaces, surface_dirty, occ_thr, res, planar, i, j):
    """Cell (i, j)'s surface patch (mean u, mean v, normal x, normal y), refitted if flagged.

    The patch pools the occupied 3 x 3 around the cell, which need not be occupied itself; a
    NaN mean says no occupied cell is near.
    """
    if surface_dirty[i, j]:
        cnt, mu, mv, nxx, nyy = fit_surface(log_odds, moments, occ_thr, res, i, j, planar)
        if cnt <= 0.0:
            mu = np.nan
        surfaces[i, j, 0] = mu
        surfaces[i, j, 1] = mv
        surfaces[i, j, 2] = nxx
        surfaces[i, j, 3] = nyy
        surface_dirty[i, j] = False
    return surfaces[i, j, 0], surfaces[i, j, 1], surfaces[i, j, 2], surfaces[i, j, 3]


@numba.njit(cache=True)
def _stamp_occupied(field, cells, n, res, max_dist):
    """Lowers the truncated distance field around newly occupied cells (exact, by brute force)."""
    nx = field.shape[0]
    ny = field.shape[1]
    rad = int(math.ceil(max_dist / res))
    for k in range(n):
        ci = cells[k, 0]
        cj = cells[k, 1]
        for di in range(-rad, rad + 1):
            i = ci + di
            if i < 0 or i >= nx:
                continue
            for dj in range(-rad, rad + 1):
                j = cj + dj
                if j < 0 or j >= ny:
                    continue
                d = math.sqrt(di * di + dj * dj) * res
                if d < field[i, j]:
                    field[i, j] = d if d < max_dist else max_dist


@numba.njit(cache=True)
def _near_occupied(xy, log_odds, occ_thr, xmin, ymin, res, cells):
    """Per point: is a cell within ``cells`` (Chebyshev) of its cell occupied? Only the blocks
    around the points are read (the whole grid is 0.6 M cells on loop5)."""
    nx = log_odds.shape[0]
    ny = log_odds.shape[1]
    out = np.zeros(xy.shape[0], dtype=np.bool_)
    for k in range(xy.shape[0]):
        ci = int(math.floor((xy[k, 0] - xmin) / res))
        cj = int(math.floor((xy[k, 1] - ymin) / res))
        for i in range(max(ci - cells, 0), min(ci + cells + 1, nx)):
            for j in range(max(cj - cells, 0), min(cj + cells + 1, ny)):
                if log_odds[i, j] > occ_thr:
                    out[k] = True
    return out


# ---------------------------------------------------------------------------------------------


class OccupancyGrid:
    """A growing log-odds occupancy grid with the ever-clear mark and a likelihood field.

    Args:
        config: how the grid is built; the defaults suit the simulator and loop5.
        center: where the first grid is centred, m (the robot's start).

    >>> grid = OccupancyGrid(center=(3.0, 2.0))
    >>> grid.resolution
    0.05
    """

    def __init__(
        self, config: GridConfig | None = None, center: tuple[float, float] = (0.0, 0.0)
    ) -> None:
        self.config = config if config is not None else GridConfig()
        res = self.config.resolution
        if self.config.extent is not None:
            xmin, xmax, ymin, ymax = self.config.extent
        else:
            w, h = self.config.initial_size
            xmin, xmax = center[0] - w / 2, center[0] + w / 2
            ymin, ymax = center[1] - h / 2, center[1] + h / 2
        # integer lattice indices of the lower-left cell and the size, so growth is exact
        self._i0 = math.floor(xmin / res)
        self._j0 = math.floor(ymin / res)
        nx = max(1, math.ceil(xmax / res) - self._i0)
        ny = max(1, math.ceil(ymax / res) - self._j0)
        self._check_size(nx, ny)
        self.log_odds = np.zeros((nx, ny), dtype=np.float32)
        self.ever_clear = np.zeros((nx, ny), dtype=np.bool_)
        self._hit_stamp = np.zeros((nx, ny), dtype=np.int32)
        self.moments = np.zeros((nx, ny, 6), dtype=np.float32)
        """Per cell: count, sums of u, v, u^2, uv, v^2 of its static endpoints (u, v: offsets
        from the cell's lower-left corner, m); where in the cell the surface lies."""
        self.surfaces = np.full((nx, ny, 4), np.nan, dtype=np.float32)
        """Per cell: the surface patch fitted to the endpoints of the occupied 3 x 3 around it
        (mean u, mean v, normal x, normal y); a zero normal is a point-like patch (see
        ``fit_surface``), a NaN mean no patch. Refitted lazily: read it through ``surface_of``."""
        self.surface_dirty = np.zeros((nx, ny), dtype=np.bool_)
        self.reflections = np.zeros((nx, ny, 3), dtype=np.float32)
        """Per cell: the forgetting counts of the static endpoints in it and of all beams that
        observed it (endpoints plus passes), each multiplied by ``1 - 1 / reflection_memory`` at
        every observation (their ratio is the cell's recent reflection rate); and the lines it
        was seen free along: 0 none yet, 1 + the first line's direction (mod pi, rad), or -1
        once a second line at least ``min_spread`` away crossed it."""
        self._field = np.full((nx, ny), self.config.field_max_dist, dtype=np.float32)
        self._flips = np.zeros((4096, 2), dtype=np.int64)
        self._stale: tuple[int, int, int, int] | None = None  # cell box whose field needs a redo
        self.n_updates = 0

    # -- geometry --------------------------------------------------------------------------

    @property
    def resolution(self) -> float:
        return self.config.resolution

    @property
    def shape(self) -> tuple[int, int]:
        return self.log_odds.shape  # type: ignore[return-value]

    @property
    def origin(self) -> tuple[float, float]:
        """(xmin, ymin), the lower-left corner of cell (0, 0), m."""
        res = self.config.resolution
        return self._i0 * res, self._j0 * res

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax), m."""
        res = self.config.resolution
        nx, ny = self.log_odds.shape
        return self._i0 * res, (self._i0 + nx) * res, self._j0 * res, (self._j0 + ny) * res

    def world_to_cell(self, xy: np.ndarray) -> np.ndarray:
        """The cell (i, j) of each point (int64 (k, 2)); cells may lie outside the grid."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        xmin, ymin = self.origin
        return np.floor((xy - (xmin, ymin)) / self.config.resolution).astype(np.int64)

    def cell_centers(self, cells: np.ndarray) -> np.ndarray:
        """The centre (x, y) of each cell (float64 (k, 2)), m."""
        xmin, ymin = self.origin
        return (np.asarray(cells, dtype=np.float64) + 0.5) * self.config.resolution + (xmin, ymin)

    def _lookup(self, array: np.ndarray, xy: np.ndarray) -> np.ndarray:
        cells = self.world_to_cell(xy)
        nx, ny = array.shape
        inside = (cells[:, 0] >= 0) & (cells[:, 0] < nx) & (cells[:, 1] >= 0) & (cells[:, 1] < ny)
        out = np.zeros(len(cells), dtype=np.bool_)
        out[inside] = array[cells[inside, 0], cells[inside, 1]]
        return out

    def occupied(self) -> np.ndarray:
        """The occupied cells, bool (nx, ny)."""
        return self.log_odds > self.config.occupied_threshold

    def ever_clear_at(self, xy: np.ndarray) -> np.ndarray:
        """Whether each point's cell was ever believed clear (bool[k]); outside the grid: False."""
        return self._lookup(self.ever_clear, xy)

    def occupied_at(self, xy: np.ndarray) -> np.ndarray:
        """Whether each point's cell is occupied now (bool[k]); outside the grid: False."""
        return self._lookup(self.occupied(), xy)

    def near_occupied_at(self, xy: np.ndarray, cells: int = 1) -> np.ndarray:
        """Whether an occupied cell lies within ``cells`` cells (Chebyshev) of each point's cell."""
        xy = np.ascontiguousarray(np.asarray(xy, dtype=np.float64).reshape(-1, 2))
        xmin, ymin = self.origin
        return _near_occupied(
            xy, self.log_odds, self.config.occupied_threshold, xmin, ymin, self.resolution, cells
        )

    # -- updating --------------------------------------------------------------------------

    def _check_size(self, nx: int, ny: int) -> None:
        if nx * ny > self.config.max_cells:
            raise ValueError(
                f"the occupancy grid may hold at most max_cells={self.config.max_cells} cells, "
                f"actual value: {nx * ny} ({nx} x {ny})"
            )

    def _ensure(self, xlo: float, xhi: float, ylo: float, yhi: float) -> None:
        """Grows the grid so that it covers the box, with ``grow_margin`` to spare."""
        if self.config.extent is not None:
            return
        gxmin, gxmax, gymin, gymax = self.extent
        if xlo >= gxmin and xhi < gxmax and ylo >= gymin and yhi < gymax:
            return
        res, m = self.config.resolution, self.config.grow_margin
        i0 = min(self._i0, math.floor((xlo - m) / res)) if xlo < gxmin else self._i0
        j0 = min(self._j0, math.floor((ylo - m) / res)) if ylo < gymin else self._j0
        nx_old, ny_old = self.log_odds.shape
        i1 = (
            max(self._i0 + nx_old, math.ceil((xhi + m) / res))
            if xhi >= gxmax
            else self._i0 + nx_old
        )
        j1 = (
            max(self._j0 + ny_old, math.ceil((yhi + m) / res))
            if yhi >= gymax
            else self._j0 + ny_old
        )
        nx, ny = i1 - i0, j1 - j0
        self._check_size(nx, ny)
        di, dj = self._i0 - i0, self._j0 - j0
        for name, fill in (
            ("log_odds", 0.0),
            ("ever_clear", False),
            ("_hit_stamp", 0),
            ("moments", 0.0),
            ("surfaces", np.nan),
            ("surface_dirty", False),
            ("reflections", 0.0),
        ):
            old = getattr(self, name)
            new = np.full((nx, ny, *old.shape[2:]), fill, dtype=old.dtype)
            new[di : di + nx_old, dj : dj + ny_old] = old
            setattr(self, name, new)
        old = self._field
        self._field = np.full((nx, ny), self.config.field_max_dist, dtype=np.float32)
        self._field[di : di + nx_old, dj : dj + ny_old] = old
        if self._stale is not None:
            a, b, c, d = self._stale
            self._stale = (a + di, b + di, c + dj, d + dj)
        self._i0, self._j0 = i0, j0

    def update(
        self,
        pose: Pose,
        ranges: np.ndarray,
        bearings: np.ndarray,
        range_max: float,
        static: np.ndarray | None = None,
    ) -> None:
        """Integrates one scan taken at ``pose``.

        Args:
            pose: the laser's pose in the map frame (the localizer's estimate).
            ranges: float64[n], m; a reading that is not finite, <= 0 or >= ``range_max`` is a
                no-return.
            bearings: float64[n], rad about the heading.
            range_max: readings at or above it are no-returns, m.
            static: bool[n], False for readings classified dynamic; all static when None.
        """
        ranges = np.ascontiguousarray(ranges, dtype=np.float64)
        bearings = np.ascontiguousarray(bearings, dtype=np.float64)
        if ranges.shape != bearings.shape or ranges.ndim != 1:
            raise ValueError(
                "ranges and bearings must be 1-D of the same length, actual shapes: "
                f"{ranges.shape}, {bearings.shape}"
            )
        if static is None:
            static = np.ones(ranges.shape, dtype=np.bool_)
        else:
            static = np.ascontiguousarray(static, dtype=np.bool_)
            if static.shape != ranges.shape:
                raise ValueError(
                    f"static must have one flag per beam ({ranges.size}), actual shape: "
                    f"{static.shape}"
                )
        x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(th)):
            raise ValueError(f"pose must be finite, actual value: {tuple(pose)}")
        range_max = float(range_max)
        self._ensure(*_scan_box(x, y, th, ranges, bearings, range_max))
        c = self.config
        xmin, ymin = self.origin
        self.n_updates += 1
        nflip = integrate_scan(
            self.log_odds, self.ever_clear, self._hit_stamp, self.moments, self.surface_dirty,
            self.reflections, c.max_count,
            self.n_updates, xmin, ymin, c.resolution, x, y, th, ranges, bearings, range_max,
            static, c.l_occ, c.l_free, c.l_min, c.l_max, c.occupied_threshold,
            c.clear_threshold, 1.0 - 1.0 / c.reflection_memory, c.max_reflection,
            c.min_spread, c.dense_range, c.hit_margin, c.grazing_cells, c.max_margin,
            c.dynamic_margin, self._flips,
        )  # fmt: skip
        if nflip > self._flips.shape[0]:
            self._stale = (0, self.log_odds.shape[0], 0, self.log_odds.shape[1])
            self.surface_dirty[:] = True
        elif nflip:
            self._apply_flips(self._flips[:nflip])

    def _apply_flips(self, flips: np.ndarray) -> None:
        occ = self.log_odds[flips[:, 0], flips[:, 1]] > self.config.occupied_threshold
        added = np.ascontiguousarray(flips[occ])
        if len(added):
            _stamp_occupied(
                self._field, added, len(added), self.config.resolution, self.config.field_max_dist
            )
        removed = flips[~occ]
        if len(removed):
            box = (
                int(removed[:, 0].min()),
                int(removed[:, 0].max()) + 1,
                int(removed[:, 1].min()),
                int(removed[:, 1].max()) + 1,
            )
            if self._stale is not None:
                a, b, cc, d = self._stale
                box = (min(a, box[0]), max(b, box[1]), min(cc, box[2]), max(d, box[3]))
            self._stale = box

    # -- the likelihood field ----------------------------------------------------------------

    def likelihood_field(self) -> np.ndarray:
        """The distance from each cell's centre to the nearest occupied cell's, truncated, m.

        float32 (nx, ny), indexed like ``log_odds``; at most ``field_max_dist``. Cells that
        become occupied lower it at once (exactly, in ``update``); cells that stop being
        occupied are recomputed here, by a distance transform over the box they touch.
        """
        if self._stale is not None:
            self._refresh(*self._stale)
            self._stale = None
        return self._field

    def _refresh(self, i0: int, i1: int, j0: int, j1: int) -> None:
        res, dmax = self.config.resolution, self.config.field_max_dist
        rad = int(math.ceil(dmax / res))
        nx, ny = self._field.shape
        # the field in the box dilated by rad depends only on cells within 2 rad of the box
        oi0, oi1 = max(0, i0 - 2 * rad), min(nx, i1 + 2 * rad)
        oj0, oj1 = max(0, j0 - 2 * rad), min(ny, j1 + 2 * rad)
        fi0, fi1 = max(0, i0 - rad), min(nx, i1 + rad)
        fj0, fj1 = max(0, j0 - rad), min(ny, j1 + rad)
        occ = self.log_odds[oi0:oi1, oj0:oj1] > self.config.occupied_threshold
        if occ.any():
            dist = ndimage.distance_transform_edt(~occ, sampling=res)
        else:
            dist = np.full(occ.shape, dmax)
        self._field[fi0:fi1, fj0:fj1] = np.minimum(
            dist[fi0 - oi0 : fi1 - oi0, fj0 - oj0 : fj1 - oj0], dmax
        )


def scan_consistency(
    grid: OccupancyGrid,
    pose: Pose,
    ranges: np.ndarray,
    bearings: np.ndarray,
    range_max: float,
    static: np.ndarray | None = None,
    cells: int = 1,
) -> tuple[int, int]:
    """How well one scan agrees with a map: (consistent, counted) static endpoints.

    A static reading (not a no-return, not flagged dynamic) is consistent when its endpoint lands
    within ``cells`` cells (Chebyshev distance, so the 3 x 3 block for 1) of a cell the map holds
    occupied. Call it with the map *before* the scan is integrated, so that a scan cannot agree
    with itself; the share over a run is the map's consistency.
    """
    ranges = np.asarray(ranges, dtype=np.float64)
    bearings = np.asarray(bearings, dtype=np.float64)
    ok = (ranges < range_max) & (ranges > 0)
    if static is not None:
        ok &= np.asarray(static, dtype=np.bool_)
    n = int(ok.sum())
    if n == 0:
        return 0, 0
    a = pose[2] + bearings[ok]
    xy = np.column_stack((pose[0] + ranges[ok] * np.cos(a), pose[1] + ranges[ok] * np.sin(a)))
    return int(grid.near_occupied_at(xy, cells).sum()), n


class ConsistencyMeter:
    """Scores a run's map against its own scans, without truth: how static is the static map?

    Attached to a grid, it sees every scan just before the grid integrates it (it wraps the
    grid's ``update``), and counts with ``scan_consistency`` against the map *as it was before
    that scan*; the first scan (an empty map) is skipped. It also counts the readings with a
    return and those the caller flagged dynamic.

    >>> grid = OccupancyGrid()
    >>> meter = ConsistencyMeter(grid)
    >>> meter.consistency, meter.dynamic_share
    (0.0, 0.0)
    """

    def __init__(self, grid: OccupancyGrid, cells: int = 1) -> None:
        self.grid = grid
        self.cells = cells
        self.scans = 0
        self.consistent = 0
        self.counted = 0
        self.returned = 0
        self.dynamic = 0
        self.seconds = 0.0
        """Wall time spent measuring (not in the grid's update), s: to time the pipeline alone."""
        self._update = grid.update
        grid.update = self._measured_update  # type: ignore[method-assign]

    def _measured_update(
        self,
        pose: Pose,
        ranges: np.ndarray,
        bearings: np.ndarray,
        range_max: float,
        static: np.ndarray | None = None,
    ) -> None:
        start = time.perf_counter()
        r = np.asarray(ranges, dtype=np.float64)
        returned = (r < range_max) & (r > 0)
        self.returned += int(returned.sum())
        if static is not None:
            self.dynamic += int((returned & ~np.asarray(static, dtype=np.bool_)).sum())
        if self.scans > 0:
            good, n = scan_consistency(
                self.grid, pose, ranges, bearings, range_max, static, self.cells
            )
            self.consistent += good
            self.counted += n
        self.scans += 1
        self.seconds += time.perf_counter() - start
        self._update(pose, ranges, bearings, range_max, static)

    @property
    def consistency(self) -> float:
        """Share of static endpoints (scans 2..N) within ``cells`` of the map's occupied cells."""
        return self.consistent / self.counted if self.counted else 0.0

    @property
    def dynamic_share(self) -> float:
        """Share of readings with a return that were flagged dynamic."""
        return self.dynamic / self.returned if self.returned else 0.0
