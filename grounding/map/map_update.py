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

__all__ = ["apply_flips", "footprint_cells", "update_cells"]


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
