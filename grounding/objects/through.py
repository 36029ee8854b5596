"""Readings that went through a surface the map held: a push shorter than the clearing margin.

The rule and its reasons are ``grounding.objects.motion``'s module docstring ("went through");
``MotionConfig.through_*`` are its settings.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from grounding.objects.motion_config import MotionConfig
from sim.sensors import Pose


@numba.njit(cache=True)
def _through(x, y, points, ranges, range_max, skip, log_odds, since, reflect, now, held, occ_thr,
             xmin, ymin, res, near, far, offset, reach, lost_reflection, reflected,
             least, moments, fresh):  # fmt: skip
    n = ranges.shape[0]
    nx, ny = log_odds.shape
    found = np.zeros(n, dtype=np.bool_)
    crossed = np.full((n, 2), np.nan)
    crossed_since = np.zeros(n, dtype=np.int64)
    step = 0.5 * res
    for b in range(n):
        r = ranges[b]
        if skip[b] or not (0.0 < r < range_max) or r <= near or r > reach:
            continue
        # this scan's surface at the endpoint, through its neighbours' endpoints
        lo = b - 1 if b > 0 and 0.0 < ranges[b - 1] < range_max else b
        hi = b + 1 if b + 1 < n and 0.0 < ranges[b + 1] < range_max else b
        if lo != b and math.hypot(points[lo, 0] - points[b, 0], points[lo, 1] - points[b, 1]) > far:
            lo = b
        if hi != b and math.hypot(points[hi, 0] - points[b, 0], points[hi, 1] - points[b, 1]) > far:
            hi = b
        tx = points[hi, 0] - points[lo, 0]
        ty = points[hi, 1] - points[lo, 1]
        tn = math.hypot(tx, ty)
        if tn == 0.0:
            continue  # no surface to measure against
        nxx = -ty / tn
        nyy = tx / tn
        ie = int(math.floor((points[b, 0] - xmin) / res))
        je = int(math.floor((points[b, 1] - ymin) / res))
        end_since = 0
        if 0 <= ie < nx and 0 <= je < ny:
            end_since = since[ie, je]
        ux = (points[b, 0] - x) / r
        uy = (points[b, 1] - y) / r
        # a face the map made occupied just now behind a surface it has long held: that surface
        # may still be occupied (a push shorter than the static beams' clearing margin leaves its
        # old cells untouched), and is then asked where its endpoints lay, not by its cell
        young = fresh > 0 and end_since > 0 and now - end_since <= fresh
        end_weight = 0.0
        if 0 <= ie < nx and 0 <= je < ny:
            end_weight = moments[ie, je, 0]
        s = max(r - far, 0.0)
        stop = r - min(near, offset) if fresh > 0 else r - near
        pi = -1
        pj = -1
        while s <= stop:
            i = int(math.floor((x + s * ux - xmin) / res))
            j = int(math.floor((y + s * uy - ymin) / res))
            s += step
            if i == pi and j == pj:
                continue
            pi = i
            pj = j
            if not (0 <= i < nx and 0 <= j < ny):
                continue
            held_now = log_odds[i, j] > occ_thr
            if held_now and fresh <= 0:
                continue
            if since[i, j] <= 0 or now - since[i, j] < held:
                continue  # never held occupied, or not for long
            if not held_now and end_since > 0 and end_since < since[i, j] + held:
                continue  # the surface behind is about as old: a thick wall, not a move
            # it reflected many beams once (a surface stood there, not a stray reading), and
            # the beams that observe it now mostly pass (a thin leg keeps reflecting; a cell
            # still held has not been crossed since: the beams stop short of it)
            if reflect[i, j, 0] < reflected or (
                not held_now and reflect[i, j, 0] > lost_reflection * reflect[i, j, 1]
            ):
                continue
            if held_now:
                w = moments[i, j, 0]
                if w <= 0.0 or not (young or 4.0 * end_weight < w):
                    continue  # the surface behind is not new: as often seen as this one
                # where its endpoints lay: the beam must pass through them (within half a
                # cell), and they more than ``offset`` in front of this endpoint along it
                cx = xmin + i * res + moments[i, j, 1] / w
                cy = ymin + j * res + moments[i, j, 2] / w
                sc = (cx - x) * ux + (cy - y) * uy
                if abs((cx - x) * uy - (cy - y) * ux) > 0.5 * res:
                    continue
                if sc > r - offset or sc < r - far:
                    continue
            else:
                cx = xmin + (i + 0.5) * res
                cy = ymin + (j + 0.5) * res
                sc = (cx - x) * ux + (cy - y) * uy
                if sc > r - near or sc < r - far:
                    continue
            if abs((cx - points[b, 0]) * nxx + (cy - points[b, 1]) * nyy) < offset:
                continue  # within the margin of the surface seen now (a beam grazing a wall)
            found[b] = True
            crossed[b, 0] = cx
            crossed[b, 1] = cy
            crossed_since[b] = since[i, j]
            break
    # a face, not noise nor a wall's edge: runs of at least ``least`` consecutive beams
    out = np.zeros(n, dtype=np.bool_)
    b = 0
    while b < n:
        if not found[b]:
            b += 1
            continue
        e = b
        while e + 1 < n and found[e + 1]:
            e += 1
        if e - b + 1 >= least:
            out[b : e + 1] = True
        b = e + 1
    return out, crossed, crossed_since


def ray_arguments(
    pose: Pose, points: np.ndarray, ranges: np.ndarray, range_max: float, skip: np.ndarray | None
) -> tuple[float, float, np.ndarray, np.ndarray, float, np.ndarray]:
    """The laser's x, y and its readings as the ray rules' kernels take them (contiguous float64;
    ``skip`` all False when None): the leading arguments of ``_through`` and ``motion._receding``."""
    n = ranges.shape[0]
    return (
        float(pose[0]),
        float(pose[1]),
        np.ascontiguousarray(points, dtype=np.float64),
        np.ascontiguousarray(ranges, dtype=np.float64),
        float(range_max),
        np.zeros(n, dtype=np.bool_) if skip is None else np.ascontiguousarray(skip),
    )


def through_readings(
    pose: Pose,
    points: np.ndarray,
    ranges: np.ndarray,
    range_max: float,
    grid: object,
    config: MotionConfig | None = None,
    skip: np.ndarray | None = None,
    ask_young: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Which readings went through a surface the map has long held (see the module's docstring).

    Args:
        pose: the laser's pose in the map frame.
        points: the readings' endpoints in the map frame, (n, 2), m.
        ranges: float64[n], m.
        range_max: the no-return reading, m.
        grid: the map (``OccupancyGrid``: its log-odds, ``occupied_since``, ``reflections``,
            ``n_updates``).
        config: ``through_*``.
        skip: readings already known dynamic, not asked again.
        ask_young: run the kernel even within the first ``through_held`` updates, when no cell
            can qualify (the answer is the same; ``grounding.jit.warm_up`` loads the kernel so).

    Returns:
        bool[n], the readings that went through; (n, 2) where each crossed the surface (NaN for
        the others), m; int64[n] the update since which the crossed cell was held occupied.
    """
    if config is None:
        config = MotionConfig()
    c = config
    n = ranges.shape[0]
    # a crossed cell must have been made occupied (at an update's stamp, >= 1) at least
    # ``through_held`` updates ago: within the first ``through_held`` updates none was
    young = int(grid.n_updates) <= c.through_held and not ask_young  # type: ignore[attr-defined]
    if c.through_reach <= c.through_margin or young:
        return np.zeros(n, dtype=np.bool_), np.full((n, 2), np.nan), np.zeros(n, dtype=np.int64)
    xmin, ymin = grid.origin  # type: ignore[attr-defined]
    return _through(
        *ray_arguments(pose, points, ranges, range_max, skip),
        grid.log_odds,  # type: ignore[attr-defined]
        grid.occupied_since,  # type: ignore[attr-defined]
        grid.reflections,  # type: ignore[attr-defined]
        int(grid.n_updates),  # type: ignore[attr-defined]
        int(c.through_held),
        float(grid.config.occupied_threshold),  # type: ignore[attr-defined]
        float(xmin),
        float(ymin),
        float(grid.resolution),  # type: ignore[attr-defined]
        float(c.through_margin),
        float(c.through_reach),
        float(c.through_offset),
        float(c.through_range),
        float(c.through_reflection),
        float(c.through_reflected),
        int(c.through_least),
        grid.moments,  # type: ignore[attr-defined]
        int(c.through_fresh),
    )
