"""The map's compiled update calls: a scan's integration and the footprint, one call each, and the field.

``OccupancyGrid.update`` and ``OccupancyGrid.clear_footprint`` each make one call here: numba
types a named tuple's fields one by one in Python at every call (about 4 us for the grid's
cells and rules), so they hand over the grid's plain tuple of cells and its rules as one
float64 array (``grounding.map.integration.pack_rules``), which are named again inside. The cells an
update made occupied lower the likelihood field at once (``apply_flips``), exactly.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from grounding.map.footprint import clear_footprint
from grounding.map.integration import (
    PosedScan,
    beam_geometry,
    beams_box,
    integrate_beams,
    unpack_cells,
    unpack_rules,
)

__all__ = ["apply_flips", "field_offsets", "footprint_cells", "refresh_freed", "update_cells"]


@numba.njit(cache=True)
def _stamp_occupied(field, cells, n, res, max_dist):
    """Lowers the truncated distance field around newly occupied cells (exact, by brute force:
    each offset's distance, ``sqrt(di^2 + dj^2) * res``, computed once per call)."""
    nx = field.shape[0]
    ny = field.shape[1]
    rad = int(math.ceil(max_dist / res))
    if n == 0:
        return
    table = np.empty((2 * rad + 1, 2 * rad + 1))
    for di in range(-rad, rad + 1):
        for dj in range(-rad, rad + 1):
            table[di + rad, dj + rad] = math.sqrt(di * di + dj * dj) * res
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
                d = table[di + rad, dj + rad]
                if d < field[i, j]:
                    field[i, j] = d if d < max_dist else max_dist


@numba.njit(cache=True)
def apply_flips(field, log_odds, flips, occ_thr, res, max_dist):
    """Applies one update's flips (int64 (k, 2) cells) to the distance field: the cells now
    occupied lower it (``_stamp_occupied``, in the flips' order); returns the box (i0, i1, j0,
    j1) of the cells now free, whose field needs a redo (i1 = 0 when there is none).
    ``occ_thr`` is float32, like the log-odds."""
    k = flips.shape[0]
    added = np.empty((k, 2), dtype=np.int64)
    n = 0
    i0 = j0 = np.iinfo(np.int64).max
    i1 = j1 = 0
    for q in range(k):
        i = flips[q, 0]
        j = flips[q, 1]
        if log_odds[i, j] > occ_thr:
            added[n, 0] = i
            added[n, 1] = j
            n += 1
        else:
            i0 = min(i0, i)
            i1 = max(i1, i + 1)
            j0 = min(j0, j)
            j1 = max(j1, j + 1)
    _stamp_occupied(field, added, n, res, max_dist)
    return i0, i1, j0, j1


def field_offsets(res: float, max_dist: float) -> tuple[np.ndarray, np.ndarray]:
    """The cell offsets (int64 (k, 2)) nearer than ``max_dist`` (m), nearest first, and each
    one's distance (float64[k], m), computed as ``scipy.ndimage.distance_transform_edt`` does
    (``sqrt((di res)^2 + (dj res)^2)``): ``refresh_freed``'s search order."""
    rad = int(math.ceil(max_dist / res))
    di, dj = np.mgrid[-rad : rad + 1, -rad : rad + 1]
    di, dj = di.ravel().astype(np.float64), dj.ravel().astype(np.float64)
    dist = np.sqrt((di * res) * (di * res) + (dj * res) * (dj * res))
    keep = dist < max_dist
    order = np.argsort(dist[keep], kind="stable")
    offsets = np.column_stack((di[keep], dj[keep]))[order].astype(np.int64)
    return np.ascontiguousarray(offsets), np.ascontiguousarray(dist[keep][order])


@numba.njit(cache=True)
def refresh_freed(field, log_odds, freed, occ_thr, offsets, dist, res, max_dist):
    """Recomputes the truncated distance field near the cells ``freed`` (int64 (k, 2)) that
    are free now: every cell within ``max_dist`` (Chebyshev, in cells) of one gets its
    distance to the nearest occupied cell, found by trying ``offsets`` nearest first
    (``field_offsets``), ``max_dist`` when none is nearer. The same values as a distance
    transform over the box around them, at the cost of the cells near what was freed only
    (a long-range laser frees cells metres apart in one scan). ``occ_thr`` is float32."""
    nx = field.shape[0]
    ny = field.shape[1]
    rad = int(math.ceil(max_dist / res))
    # first mark every cell to redo (-1), so a cell near several freed ones is done once
    for k in range(freed.shape[0]):
        ci = freed[k, 0]
        cj = freed[k, 1]
        if log_odds[ci, cj] > occ_thr:
            continue
        for i in range(max(ci - rad, 0), min(ci + rad + 1, nx)):
            for j in range(max(cj - rad, 0), min(cj + rad + 1, ny)):
                field[i, j] = -1.0
    for k in range(freed.shape[0]):
        ci = freed[k, 0]
        cj = freed[k, 1]
        if log_odds[ci, cj] > occ_thr:
            continue
        for i in range(max(ci - rad, 0), min(ci + rad + 1, nx)):
            for j in range(max(cj - rad, 0), min(cj + rad + 1, ny)):
                if field[i, j] >= 0.0:
                    continue
                d = max_dist
                for q in range(offsets.shape[0]):
                    oi = i + offsets[q, 0]
                    oj = j + offsets[q, 1]
                    if 0 <= oi < nx and 0 <= oj < ny and log_odds[oi, oj] > occ_thr:
                        d = dist[q]
                        break
                field[i, j] = d


@numba.njit(cache=True, inline="always")
def _flips_to_field(field, log_odds, flips, nflip, occ_thr, res, max_dist, box):
    """Applies the first ``nflip`` flips to the field (``apply_flips``) when all were recorded;
    ``box`` (int64[4]) receives the cells now free, (i0, i1, j0, j1), ``box[1]`` 0 for none."""
    box[1] = 0
    if 0 < nflip <= flips.shape[0]:
        i0, i1, j0, j1 = apply_flips(
            field, log_odds, flips[:nflip], np.float32(occ_thr), res, max_dist
        )
        box[0] = i0
        box[1] = i1
        box[2] = j0
        box[3] = j1


@numba.njit(cache=True)
def update_cells(
    packed,
    field,
    extent,
    max_dist,
    rules_a,
    x,
    y,
    th,
    ranges,
    bearings,
    range_max,
    static,
    ux,
    uy,
    var,
    stamp,
    flips,
    grow,
    reach_box,
    box,
):
    """One scan's integration as ``OccupancyGrid.update`` makes it, in one compiled call.

    ``packed`` is the grid's plain tuple of ``GridCells``' fields, ``extent`` its (xmin, xmax,
    ymin, ymax), ``max_dist`` the field's truncation, ``rules_a`` its ``pack_rules``. With
    ``grow`` and a scan reaching outside the extent nothing is written: ``reach_box``
    (float64[4]) receives the scan's box (``scan_box``'s, ``beams_box``) and -1 is returned (the grid grows, then calls
    again). Else the scan is integrated (``integrate_scan``), the recorded flips are applied to
    ``field`` (``box``: see ``_flips_to_field``) and the flip count is returned.
    """
    rules = unpack_rules(rules_a)
    scan = PosedScan(x, y, th, ranges, bearings, range_max, static, ux, uy, var)
    geometry = beam_geometry(scan)
    if grow:
        reach = max(min(rules.no_return_range, range_max - rules.no_return_margin), 0.0)
        dx, dy, ex, ey, valid, _ = geometry
        xlo, xhi, ylo, yhi = beams_box(x, y, dx, dy, ex, ey, valid, ranges, range_max, reach)
        if not (xlo >= extent[0] and xhi < extent[1] and ylo >= extent[2] and yhi < extent[3]):
            reach_box[0] = xlo
            reach_box[1] = xhi
            reach_box[2] = ylo
            reach_box[3] = yhi
            return -1
    cells = unpack_cells(packed)
    nflip = integrate_beams(cells, rules, scan, stamp, flips, geometry)
    _flips_to_field(field, cells.log_odds, flips, nflip, rules.occ_thr, cells.res, max_dist, box)
    return nflip


@numba.njit(cache=True)
def footprint_cells(packed, field, max_dist, rules_a, x, y, radius, stamp, flips, box):
    """``clear_footprint`` as ``OccupancyGrid.clear_footprint`` makes it, in one compiled call,
    its flips applied to ``field`` as ``update_cells`` does (``box``)."""
    rules = unpack_rules(rules_a)
    cells = unpack_cells(packed)
    nflip = clear_footprint(cells, rules, x, y, radius, stamp, flips)
    _flips_to_field(field, cells.log_odds, flips, nflip, rules.occ_thr, cells.res, max_dist, box)
    return nflip
