"""Readings on floor the map never saw clear beside a dynamic object's: kept out of the static map.

An object that stands partly on floor the map saw clear and partly on floor it never saw (the
shadow of a pillar from where the robot stood, the place under where it stood before a push) gives
dynamic readings on the seen floor and, beside them on the same surface, readings on unknown
floor that violate nothing. Integrated as hits, those make cells occupied next to the dynamic
readings, whose margin test (an occupied cell within a cell: a wall seen from a slightly wrong
pose) then fails: next scan they are static too, are integrated, and the object is absorbed into
the map cell by cell along its face (``random(2)``, ``pillars``). What the robot sees here is one
surface, part of which moved into space seen clear; the rest of it is no evidence of a static
wall. ``beside_dynamic`` finds those readings (each within ``gap`` of the last along the scan,
within ``reach`` of a dynamic one, on a cell neither ever-clear nor by an occupied cell); the
pipeline does not integrate them as hits (they still clear their rays), and they stay unknown.

Nor, for the same reason, readings on unknown floor within the reach of a live tracker out of view
(``near_trackers``:
its last circle grown by twice its size, the most its object can extend beyond the part last seen,
and ``hold_margin``): a tracked object out of view is seen next from another side, and that side
often stands on floor never seen clear (``pillars``: a can tracked from one side, its far side in
a pillar's shadow from where the robot first stood, was absorbed while its tracker waited).

And what is kept out there is, while its tracker waits out of view, that object's other side: the
readings on unknown floor within its reach, in a run of at least ``least`` beams (a face, not a
stray), are dynamic (``other_side``), so the tracker can claim them (``grounding.objects.trackers``: up
to twice its size beyond the part last seen) instead of the object going untracked until a
reading lands on floor seen clear (``pillars``, seed 1: a can seen at first from below, on floor
seen clear, was then seen from above, its face in a pillar's shadow, for 23 ticks untracked).
They start no tracker of their own: on floor the map knows nothing of, a face not claimed by the
tracker whose reach made it dynamic is as likely furniture never seen before.

An object the map held, moved while out of view (pushed by the robot's side or back: ``random(3)``,
``clutter``), left its place long before it is seen again on floor the map knew nothing of: its
old face was vacated then (``OccupancyGrid.vacated``), and the cells its first readings make
occupied are its own. ``unmapped_since`` asks whether the map held nothing around an endpoint when
a place was vacated; ``grounding.objects.motion.receding_readings`` then lets a reading recede past a place
vacated long ago, within ``MotionConfig.recede_unseen_reach`` (0.3 m, as ``through_reach``): a
push the robot gives an object it does not see moves it a few tens of centimetres, and farther
behind, what the beam meets is as likely something the object hid (``random(3)``, seed 2: the
recycle bin's face, first seen 0.32-0.42 m behind a place vacated in front of it, made a spurious
tracker at 0.4 m).
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["beside_dynamic", "near_trackers", "other_side", "unmapped_since"]


@numba.njit(cache=True, inline="always")
def _unknown(x, y, log_odds, ever_clear, threshold, xmin, ymin, res):
    """Whether (x, y) lies on a cell neither ever-clear nor by an occupied cell (its 3 x 3)."""
    nx, ny = log_odds.shape
    i = int(math.floor((x - xmin) / res))
    j = int(math.floor((y - ymin) / res))
    if i < 0 or j < 0 or i >= nx or j >= ny or ever_clear[i, j]:
        return False
    for ii in range(max(0, i - 1), min(nx, i + 2)):
        for jj in range(max(0, j - 1), min(ny, j + 2)):
            if log_odds[ii, jj] > threshold:
                return False
    return True


@numba.njit(cache=True, inline="always")
def unmapped_since(i, j, log_odds, since, occ_thr, stamp):
    """Whether the map held nothing at cell (i, j) when update ``stamp`` came (compiled, for the
    kernels): inside the grid, and every occupied cell of its 3 x 3 made occupied after it
    (``since``: ``OccupancyGrid.occupied_since``)."""
    nx, ny = log_odds.shape
    if i < 0 or j < 0 or i >= nx or j >= ny:
        return False
    for ii in range(max(0, i - 1), min(nx, i + 2)):
        for jj in range(max(0, j - 1), min(ny, j + 2)):
            if log_odds[ii, jj] > occ_thr and since[ii, jj] <= stamp:
                return False
    return True


@numba.njit(cache=True)
def _beside(points, ranges, range_max, dynamic, log_odds, ever_clear, threshold, xmin, ymin,
            res, gap, reach):  # fmt: skip
    n = ranges.shape[0]
    out = np.zeros(n, dtype=np.bool_)
    for b0 in range(n):
        if not dynamic[b0]:
            continue
        if not ((b0 > 0 and dynamic[b0 - 1]) or (b0 + 1 < n and dynamic[b0 + 1])):
            continue  # a lone dynamic reading is no face (a thin leg the map believes clear)
        for direction in (-1, 1):
            prev = b0
            b = b0 + direction
            while 0 <= b < n and not dynamic[b]:
                if not (0.0 < ranges[b] < range_max):
                    break
                step = math.hypot(points[b, 0] - points[prev, 0], points[b, 1] - points[prev, 1])
                if step > gap:
                    break
                if math.hypot(points[b, 0] - points[b0, 0], points[b, 1] - points[b0, 1]) > reach:
                    break
                if not _unknown(points[b, 0], points[b, 1], log_odds, ever_clear, threshold,
                                xmin, ymin, res):  # fmt: skip
                    break
                out[b] = True
                prev = b
                b += direction
    return out


def beside_dynamic(
    points: np.ndarray,
    ranges: np.ndarray,
    range_max: float,
    dynamic: np.ndarray,
    grid: object,
    gap: float = 0.1,
    reach: float = 0.3,
) -> np.ndarray:
    """Which readings continue a dynamic reading's surface onto floor the map knows nothing of.

    Args:
        points: the readings' endpoints in the map frame, (n, 2), m.
        ranges: float64[n], m.
        range_max: the no-return reading, m.
        dynamic: bool[n], the readings found dynamic this scan.
        grid: the map (``OccupancyGrid``: ``log_odds``, ``ever_clear``, ``origin``).
        gap: m; each reading within this of the last along the scan (the same surface).
        reach: m; and within this of the dynamic reading it continues (an object's extent).

    Returns:
        bool[n]: not dynamic, on a cell neither ever-clear nor by an occupied cell, joined to
        a dynamic reading along the scan.
    """
    n = len(ranges)
    dynamic = np.ascontiguousarray(dynamic, dtype=np.bool_)
    if not dynamic.any():
        return np.zeros(n, dtype=np.bool_)
    return _beside(
        *_readings(points, ranges, range_max), dynamic, *_floor(grid), float(gap), float(reach)
    )


@numba.njit(cache=True)
def _near(points, ranges, range_max, circles, log_odds, ever_clear, threshold, xmin, ymin, res):
    n = ranges.shape[0]
    out = np.zeros(n, dtype=np.bool_)
    for b in range(n):
        if not (0.0 < ranges[b] < range_max):
            continue
        for c in range(circles.shape[0]):
            dx = points[b, 0] - circles[c, 0]
            dy = points[b, 1] - circles[c, 1]
            if dx * dx + dy * dy <= circles[c, 2] * circles[c, 2]:
                out[b] = _unknown(points[b, 0], points[b, 1], log_odds, ever_clear, threshold,
                                  xmin, ymin, res)  # fmt: skip
                break
    return out


def near_trackers(
    points: np.ndarray,
    ranges: np.ndarray,
    range_max: float,
    circles: np.ndarray,
    grid: object,
) -> np.ndarray:
    """Which readings lie on floor the map knows nothing of within one of the circles: bool[n].

    Args:
        points: the readings' endpoints in the map frame, (n, 2), m.
        ranges: float64[n], m.
        range_max: the no-return reading, m.
        circles: (k, 3) ``cx, cy, r``, m: the live trackers' reach.
        grid: the map (``OccupancyGrid``).
    """
    n = len(ranges)
    circles = np.ascontiguousarray(circles, dtype=np.float64).reshape(-1, 3)
    if not len(circles):
        return np.zeros(n, dtype=np.bool_)
    return _near(*_readings(points, ranges, range_max), circles, *_floor(grid))


def other_side(
    points: np.ndarray,
    ranges: np.ndarray,
    range_max: float,
    circles: np.ndarray,
    grid: object,
    least: int = 2,
) -> np.ndarray:
    """Which readings are a tracked object's other side: on floor the map knows nothing of,
    within one of the circles (``near_trackers``), in runs of at least ``least`` consecutive
    beams (0 or less: none). bool[n]."""
    n = len(ranges)
    if least <= 0:
        return np.zeros(n, dtype=np.bool_)
    near = near_trackers(points, ranges, range_max, circles, grid)
    if least == 1 or not near.any():
        return near
    # runs of consecutive True: keep those at least ``least`` long
    edges = np.flatnonzero(np.diff(np.concatenate(([0], near.view(np.int8), [0]))))
    out = np.zeros(n, dtype=np.bool_)
    for start, stop in zip(edges[::2], edges[1::2], strict=True):
        if stop - start >= least:
            out[start:stop] = True
    return out


def _readings(points: np.ndarray, ranges: np.ndarray, range_max: float) -> tuple:
    """The kernels' first arguments: the endpoints (n, 2) and ranges, contiguous, and range_max."""
    return (
        np.ascontiguousarray(points, dtype=np.float64),
        np.ascontiguousarray(ranges, dtype=np.float64),
        float(range_max),
    )


def _floor(grid: object) -> tuple:
    """What the kernels read of the map: log-odds, ever-clear, the occupied threshold, the
    origin and the resolution."""
    xmin, ymin = grid.origin  # type: ignore[attr-defined]
    return (
        grid.log_odds,  # type: ignore[attr-defined]
        grid.ever_clear,  # type: ignore[attr-defined]
        float(grid.config.occupied_threshold),  # type: ignore[attr-defined]
        float(xmin),
        float(ymin),
        float(grid.resolution),  # type: ignore[attr-defined]
    )
