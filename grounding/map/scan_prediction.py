"""Scan prediction: the ranges a laser at a given pose would read on the map, with extra shapes.

Each beam is traversed through the occupancy grid (Amanatides-Woo, ``grounding.map.integration``'s
``ray_start``) to the first occupied cell; where that cell's surface patch is a line
(``grounding.map.surfaces``), the beam ends on the line, else on the cell's near boundary. Extra
geometry in the map frame (an object's shape as segments, circles or points) is cast exactly and
may cut a beam shorter. The planner simulates poses with it (what would the robot see there?).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from grounding.map.integration import ray_start
from grounding.map.static_map import StaticMap, SurfaceView
from grounding.map.surfaces import fit_surface
from kb.errors import PerceptionError
from sim.sensors import Pose

__all__ = ["PATIENCE", "Shapes", "predict_scan"]

PATIENCE = 6
"""Occupied cells a beam may traverse without crossing a surface patch before it ends at the first."""


class Shapes(NamedTuple):
    """Extra geometry for ``predict_scan``, in the map frame (or in an object's, see ``moved``).

    Args:
        segments: float64 (k, 4), rows x1, y1, x2, y2, m.
        circles: float64 (m, 3), rows cx, cy, r, m.
    """

    segments: np.ndarray
    circles: np.ndarray

    @classmethod
    def of(
        cls,
        segments: np.ndarray | None = None,
        circles: np.ndarray | None = None,
        points: np.ndarray | None = None,
        point_radius: float = 0.01,
    ) -> Shapes:
        """Shapes from segments, circles and points (each point a circle of ``point_radius``).

        Raises:
            PerceptionError: an array of the wrong shape, a non-finite value or a negative radius.
        """
        seg = _rows(segments, 4, "segments")
        circ = _rows(circles, 3, "circles")
        pts = _rows(points, 2, "points")
        if len(pts):
            if not (math.isfinite(point_radius) and point_radius > 0):
                raise PerceptionError(
                    f"point_radius must be positive, actual value: {point_radius}"
                )
            circ = np.vstack([circ, np.column_stack([pts, np.full(len(pts), point_radius)])])
        if (circ[:, 2] < 0).any():
            raise PerceptionError(
                f"a circle's radius must be >= 0, actual values: {circ[circ[:, 2] < 0, 2]}"
            )
        return cls(np.ascontiguousarray(seg), np.ascontiguousarray(circ))

    def moved(self, pose: Pose) -> Shapes:
        """These shapes, given in a frame whose pose in the map is ``pose``, in the map frame."""
        seg = np.column_stack(
            [pose.to_world(self.segments[:, :2]), pose.to_world(self.segments[:, 2:])]
        ).reshape(-1, 4)
        circ = np.column_stack([pose.to_world(self.circles[:, :2]), self.circles[:, 2]])
        return Shapes(np.ascontiguousarray(seg), np.ascontiguousarray(circ.reshape(-1, 3)))


def _rows(a: np.ndarray | None, width: int, name: str) -> np.ndarray:
    if a is None:
        return np.zeros((0, width))
    arr = np.asarray(a, dtype=np.float64)
    if arr.size == 0:
        return np.zeros((0, width))
    if arr.ndim != 2 or arr.shape[1] != width:
        raise PerceptionError(f"{name} must be an array (k, {width}), actual shape: {arr.shape}")
    if not np.isfinite(arr).all():
        raise PerceptionError(f"{name} must be finite, actual value: {arr.tolist()}")
    return arr


@numba.njit(cache=True)
def _cast_grid(sv: SurfaceView, ox, oy, heading, bearings, range_max, patience, out):
    """Per beam, where it first crosses the surface patch of an occupied cell it traverses.

    A planar patch (a line) ends the beam where the beam crosses it about the cell (half a cell
    of slack); a point-like patch ends it at the cell's near boundary. A beam that grazes a wall
    runs through several of its cells before it crosses the wall's line: after ``patience``
    occupied cells without a crossing it ends at the first one's near boundary.
    """
    log_odds = sv.log_odds
    nx = log_odds.shape[0]
    ny = log_odds.shape[1]
    res = sv.res
    gx0 = (ox - sv.xmin) / res
    gy0 = (oy - sv.ymin) / res
    for b in range(bearings.shape[0]):
        a = heading + bearings[b]
        ddx = math.cos(a)
        ddy = math.sin(a)
        out[b] = range_max
        i, j, step_i, step_j, t_max_x, t_max_y, t_dx, t_dy, n_steps = ray_start(
            gx0, gy0, ddx, ddy, range_max / res
        )
        t_in = 0.0  # where the ray entered cell (i, j), in cells
        first = -1.0  # the near boundary of the first occupied cell crossed, m
        passed = 0
        for k in range(n_steps + 1):
            # the laser's own cell is not an obstacle to it
            if k > 0 and 0 <= i < nx and 0 <= j < ny and log_odds[i, j] > sv.occ_thr:
                r_in = t_in * res
                if first < 0.0:
                    first = r_in
                cnt, mu, mv, nxx, nyy = fit_surface(
                    log_odds, sv.moments, sv.occ_thr, res, i, j, sv.planar
                )
                dn = nxx * ddx + nyy * ddy
                if cnt > 0.0 and nxx == 0.0 and nyy == 0.0:
                    out[b] = min(r_in, range_max)  # a point-like patch: a post, a corner
                    break
                if cnt > 0.0 and abs(dn) > 1e-9:
                    mx = sv.xmin + i * res + mu - ox
                    my = sv.ymin + j * res + mv - oy
                    t = (nxx * mx + nyy * my) / dn
                    r_out = min(t_max_x, t_max_y) * res
                    if r_in - 0.5 * res <= t <= r_out + 0.5 * res and t > 0.0:
                        out[b] = min(t, range_max)
                        break
                passed += 1
                if passed >= patience:
                    out[b] = min(first, range_max)
                    break
            if t_max_x < t_max_y:
                t_in = t_max_x
                t_max_x += t_dx
                i += step_i
            else:
                t_in = t_max_y
                t_max_y += t_dy
                j += step_j
            if t_in * res >= range_max:
                if first >= 0.0:
                    out[b] = min(first, range_max)
                break


@numba.njit(cache=True)
def _cast_shapes(ox, oy, heading, bearings, segments, circles, out):
    """Cuts each beam at the nearest segment or circle in front of the laser."""
    for b in range(bearings.shape[0]):
        a = heading + bearings[b]
        dx = math.cos(a)
        dy = math.sin(a)
        best = out[b]
        for k in range(segments.shape[0]):
            x1 = segments[k, 0] - ox
            y1 = segments[k, 1] - oy
            ex = segments[k, 2] - segments[k, 0]
            ey = segments[k, 3] - segments[k, 1]
            den = dx * ey - dy * ex
            if den == 0.0:
                continue
            t = (x1 * ey - y1 * ex) / den  # along the beam
            u = (x1 * dy - y1 * dx) / den  # along the segment
            if t > 0.0 and 0.0 <= u <= 1.0 and t < best:
                best = t
        for k in range(circles.shape[0]):
            cx = circles[k, 0] - ox
            cy = circles[k, 1] - oy
            r = circles[k, 2]
            along = cx * dx + cy * dy
            disc = along * along - (cx * cx + cy * cy - r * r)
            if disc < 0.0:
                continue
            root = math.sqrt(disc)
            t = along - root
            if t <= 0.0:
                t = along + root  # the laser inside the circle sees its far side
            if t > 0.0 and t < best:
                best = t
        out[b] = best


def predict_scan(
    static_map: StaticMap,
    pose: Pose,
    bearings: np.ndarray,
    range_max: float,
    extra: Shapes | None = None,
) -> np.ndarray:
    """The scan a laser at ``pose`` would read on this map, with ``extra`` shapes added.

    Args:
        static_map: the map (its occupied cells and surface patches, through ``surface_view``).
        pose: the laser's pose in the map frame.
        bearings: float64[n], each beam's bearing about the heading, rad.
        range_max: a beam that meets nothing within it reads ``range_max`` (a no-return), m.
        extra: more geometry in the map frame (an object's shape, ``Shapes.moved`` to its pose).

    Returns:
        float64[n] ranges, m, noise-free.

    Raises:
        PerceptionError: a non-finite pose or a range_max that is not positive.
    """
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(th)):
        raise PerceptionError(f"pose must be finite, actual value: {tuple(pose)}")
    range_max = float(range_max)
    if not (math.isfinite(range_max) and range_max > 0):
        raise PerceptionError(f"range_max must be positive, actual value: {range_max}")
    b = np.ascontiguousarray(bearings, dtype=np.float64).reshape(-1)
    out = np.empty(b.shape[0])
    _cast_grid(static_map.surface_view(), x, y, th, b, range_max, PATIENCE, out)
    if extra is not None and (len(extra.segments) or len(extra.circles)):
        seg = np.ascontiguousarray(extra.segments, dtype=np.float64).reshape(-1, 4)
        circ = np.ascontiguousarray(extra.circles, dtype=np.float64).reshape(-1, 3)
        _cast_shapes(x, y, th, b, seg, circ, out)
    return out
