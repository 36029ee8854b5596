"""Surface patches: the map's sub-cell model of where, inside its cells, the static surface lies.

Each cell keeps the moments of the static endpoints that fell in it (weighted by how well the pose
they were seen from was known, with the weighted sum of that pose's variance as a seventh); a cell's patch is the mean and,
along a wall, the normal of the endpoints of the occupied 3 x 3 around it. The localizer matches
readings to these lines (``grounding.localization.matching``), not to cell centres, and ``predict_scan`` ends
its rays on them.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from grounding.map.static_map import SurfaceView

__all__ = [
    "add_endpoint",
    "fit_surface",
    "flag_around",
    "patch_spread",
    "surface_near",
    "surface_of",
]


@numba.njit(cache=True, inline="always")
def flag_around(flags, ci, cj):
    """Sets the flags of the 3 x 3 cells around (ci, cj) (the patches to refit)."""
    for i in range(max(ci - 1, 0), min(ci + 2, flags.shape[0])):
        for j in range(max(cj - 1, 0), min(cj + 2, flags.shape[1])):
            flags[i, j] = True


@numba.njit(cache=True, inline="always")
def add_endpoint(moments, i, j, u, v, max_count, weight=1.0, var=0.0):
    """Adds a static endpoint at (u, v) from cell (i, j)'s lower-left corner to its moments.

    The moments are halved first when their count has reached ``max_count``, so the patch follows
    recent evidence. ``weight`` (at most 1) is the endpoint's share of a count: an endpoint seen
    from a pose known less well along the surface's normal (by ``var``, m^2) says less of where
    the surface is; the seventh moment sums ``weight * var`` (``patch_spread``).
    """
    mo = moments[i, j]
    if mo[0] >= max_count:
        for q in range(mo.shape[0]):
            mo[q] *= 0.5
    mo[6] += weight * var
    mo[0] += weight
    mo[1] += weight * u
    mo[2] += weight * v
    mo[3] += weight * u * u
    mo[4] += weight * u * v
    mo[5] += weight * v * v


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


@numba.njit(cache=True, inline="always")
def surface_of(view: SurfaceView, i, j):
    """Cell (i, j)'s surface patch (mean u, mean v, normal x, normal y), refitted if flagged.

    The patch pools the occupied 3 x 3 around the cell, which need not be occupied itself; a
    NaN mean says no occupied cell is near.
    """
    surfaces = view.surfaces
    if view.dirty[i, j]:
        cnt, mu, mv, nxx, nyy = fit_surface(
            view.log_odds, view.moments, view.occ_thr, view.res, i, j, view.planar
        )
        if cnt <= 0.0:
            mu = np.nan
        surfaces[i, j, 0] = mu
        surfaces[i, j, 1] = mv
        surfaces[i, j, 2] = nxx
        surfaces[i, j, 3] = nyy
        surfaces[i, j, 4] = _pooled_spread(view.log_odds, view.moments, view.occ_thr, i, j)
        view.dirty[i, j] = False
    return surfaces[i, j, 0], surfaces[i, j, 1], surfaces[i, j, 2], surfaces[i, j, 3]


@numba.njit(cache=True, inline="always")
def _pooled_spread(log_odds, moments, occ_thr, bi, bj):
    """The weighted mean of the 7th moment over the occupied 3 x 3 around (bi, bj)."""
    n = 0.0
    v = 0.0
    for i in range(max(bi - 1, 0), min(bi + 2, log_odds.shape[0])):
        for j in range(max(bj - 1, 0), min(bj + 2, log_odds.shape[1])):
            if log_odds[i, j] > occ_thr and moments[i, j, 0] > 0.0:
                n += moments[i, j, 0]
                v += moments[i, j, 6]
    return v / n if n > 0.0 else 0.0


@numba.njit(cache=True, inline="always")
def patch_spread(view: SurfaceView, qx, qy):
    """How well the map knows where its surface near a point lies: the weighted mean, over the
    endpoints of the occupied 3 x 3 around the point's cell, of the variance along the surface's
    normal of the pose each was seen from (m^2; 0 where every endpoint was seen from a pose the
    scan pinned, or outside the map). Taken as one error shared by all (the drift of one pose
    estimate), it bounds the variance of the patch's place."""
    i = int(math.floor((qx - view.xmin) / view.res))
    j = int(math.floor((qy - view.ymin) / view.res))
    if i < 0 or j < 0 or i >= view.log_odds.shape[0] or j >= view.log_odds.shape[1]:
        return 0.0
    surface_of(view, i, j)
    v = view.surfaces[i, j, 4]
    return 0.0 if math.isnan(v) else float(v)


@numba.njit(cache=True, inline="always")
def surface_near(view: SurfaceView, qx, qy, gate2):
    """The map's surface patch at a point: (found, mean x, mean y, normal x, normal y).

    The patch of the point's own cell, which pools the occupied cells around it (one cell is
    read: the matcher's cost is memory, not arithmetic); not found when there is none or its
    mean lies farther than ``sqrt(gate2)``.
    """
    xmin = view.xmin
    ymin = view.ymin
    res = view.res
    i = int(math.floor((qx - xmin) / res))
    j = int(math.floor((qy - ymin) / res))
    if i < 0 or j < 0 or i >= view.log_odds.shape[0] or j >= view.log_odds.shape[1]:
        return False, 0.0, 0.0, 0.0, 0.0
    mu, mv, nx_, ny_ = surface_of(view, i, j)
    if math.isnan(mu):
        return False, 0.0, 0.0, 0.0, 0.0
    mx = xmin + i * res + mu
    my = ymin + j * res + mv
    if (qx - mx) ** 2 + (qy - my) ** 2 > gate2:
        return False, 0.0, 0.0, 0.0, 0.0
    return True, mx, my, nx_, ny_
