"""The object's own way to a place goal: refused up front when the target is inside furniture or
no way exists, else planned over the map grown by the object's size and pushed leg by leg.

``blocked_target`` says why the object cannot stand at the target: the map's occupied cells lie
within the object's radius of it, or no free floor joins the target to the object over the map
grown by the object's radius, floor never observed counted free (the inside of a bench or a shelf
seen only from its front, its gaps to the walls narrower than the object), or the target lies on
floor never observed that rays from it leave only through occupied cells (``ENCLOSED_RAYS``
of eight within ``REACH``: a shadow behind a pillar opens onto seen floor). ``object_route`` is networkx's A*
(``planner.navigate.find_path``) over the free space of the object's centre (every occupied cell
grown by the object's radius and ``ROUTE_CLEARANCE``, room left for the robot behind it); a route
with corners is pushed as one place goal per corner (``legs``), each within ``LEG_BAND``, the
planner repositioning between them, then the goal itself.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
from scipy import ndimage

from kb.ontology import PerceptGoal, Point
from planner.ablation import off
from planner.navigate import SNAP, FreeSpace, Path, find_path

ROUTE_CLEARANCE = 0.25
"""m kept between the pushed object and anything on its way, beyond touching."""
LEG_BAND = 0.15
"""m: a corner of the object's route is reached when loc(tau) is this near it."""
REACH = 1.0
"""m: a ray from a target on floor never observed that meets occupied cells this near..."""
ENCLOSED_RAYS = 6
"""... in at least this many of ``_RAYS`` directions: the target is inside furniture."""
_RAYS = tuple(k * math.pi / 4 for k in range(8))
MIN_RADIUS = 0.1
"""m: the smallest object radius assumed (an object of unknown size)."""


def blocked_target(grid: object, target: Point, radius: float, loc: Point | None = None) -> str:
    """Why an object of ``radius`` (m) cannot stand at ``target`` on the map ('' when it may).

    The map is looked at as the object would meet it: its occupied cells grown by the object's
    radius (``_grown``), so a face seen with gaps narrower than the object is a closed outline.
    """
    if off("furniture"):
        return ""
    radius = max(radius, MIN_RADIUS)
    occupied = np.asarray(grid.occupied(), dtype=bool)  # type: ignore[attr-defined]
    res = float(grid.resolution)  # type: ignore[attr-defined]
    ox, oy = grid.origin  # type: ignore[attr-defined]
    nx_, ny_ = occupied.shape
    i, j = math.floor((target[0] - ox) / res), math.floor((target[1] - oy) / res)
    if not (0 <= i < nx_ and 0 <= j < ny_):
        return f"the target {_fmt(target)} is off the robot's map"
    ii, jj = np.meshgrid(np.arange(nx_), np.arange(ny_), indexing="ij")
    near = np.hypot(ox + (ii + 0.5) * res - target[0], oy + (jj + 0.5) * res - target[1]) <= radius
    hits = int((occupied & near).sum())
    if hits:
        return (
            f"the target {_fmt(target)} is inside furniture or a wall: {hits} of the map's occupied "
            f"cells lie within the object's radius {radius:.2f} m of it"
        )
    clear = observed_clear(grid)
    grown = _grown(occupied, radius / res)
    if not clear[i, j]:
        walled = sum(_meets_occupied(grown, clear, i, j, a, REACH / res) for a in _RAYS)
        if walled >= ENCLOSED_RAYS:
            return (
                f"the target {_fmt(target)} is inside furniture: floor never observed, enclosed by the "
                f"map's occupied cells ({walled} of {len(_RAYS)} rays from it meet one, grown by the "
                f"object's radius {radius:.2f} m, within {REACH:g} m)"
            )
    if loc is None:
        return ""
    # Floor the object cannot reach from where it is, over the map grown by its radius (floor
    # never observed counted free, within the floor observed: a wall never seen is no way out
    # of the room): the inside of furniture, its gaps narrower than the object.
    free = ~grown & _within_observed(clear)
    a = math.floor((loc[0] - ox) / res), math.floor((loc[1] - oy) / res)
    start = _snap(free, a, round(SNAP / res))
    if start is None or free[i, j] and _joined(free, start, (i, j)):
        return ""
    return (
        f"the target {_fmt(target)} is inside furniture: no free floor there joins the object's "
        f"at {_fmt(loc)} for an object of radius {radius:.2f} m (the map's occupied cells enclose it)"
    )


def observed_clear(grid: object) -> np.ndarray:
    """The map's cells observed clear: ever clear with high confidence, or believed clear now
    (floor far from the laser is crossed by few beams and stays below high confidence)."""
    clear = np.asarray(grid.ever_clear, dtype=bool)  # type: ignore[attr-defined]
    return clear | (np.asarray(grid.log_odds) < 0.0)  # type: ignore[attr-defined]


def _grown(occupied: np.ndarray, cells: float) -> np.ndarray:
    """The occupied cells grown by ``cells`` (a disc): where an object's centre cannot be."""
    return ndimage.distance_transform_edt(~occupied) <= cells


def _within_observed(clear: np.ndarray) -> np.ndarray:
    """The cells inside the bounding box of the floor ever observed clear (the room as seen)."""
    inside = np.zeros_like(clear)
    xs, ys = np.nonzero(clear)
    if len(xs):
        inside[xs.min() : xs.max() + 1, ys.min() : ys.max() + 1] = True
    return inside


def _snap(free: np.ndarray, ij: tuple[int, int], reach: int) -> tuple[int, int] | None:
    """The free cell nearest ``ij`` within ``reach`` cells (the object's estimate against a wall)."""
    i, j = ij
    if not (0 <= i < free.shape[0] and 0 <= j < free.shape[1]):
        return None
    if free[i, j]:
        return ij
    lo_i, lo_j = max(0, i - reach), max(0, j - reach)
    window = free[lo_i : i + reach + 1, lo_j : j + reach + 1]
    cells = np.argwhere(window)
    if not len(cells):
        return None
    best = cells[np.argmin(np.hypot(cells[:, 0] + lo_i - i, cells[:, 1] + lo_j - j))]
    return int(best[0] + lo_i), int(best[1] + lo_j)


def _meets_occupied(
    grown: np.ndarray, clear: np.ndarray, i: int, j: int, angle: float, cells: float
) -> bool:
    """A ray from cell (i, j) meets the grown occupied cells before floor observed clear."""
    for k in range(1, math.ceil(cells) + 1):
        a, b = round(i + k * math.cos(angle)), round(j + k * math.sin(angle))
        if not (0 <= a < grown.shape[0] and 0 <= b < grown.shape[1]) or grown[a, b]:
            return True
        if clear[a, b]:
            return False
    return False


def _joined(free: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> bool:
    regions, _ = ndimage.label(free, structure=np.ones((3, 3), dtype=bool))
    return bool(regions[a] and regions[a] == regions[b])


def blocked_way(grid: object, loc: Point, target: Point, radius: float) -> str:
    """Where the straight way from ``loc`` to ``target`` runs into the map's occupied cells within
    the object's radius ('' when it is clear): named in a failed place goal's reason."""
    occupied = np.asarray(grid.occupied(), dtype=bool)  # type: ignore[attr-defined]
    res = float(grid.resolution)  # type: ignore[attr-defined]
    ox, oy = grid.origin  # type: ignore[attr-defined]
    reach = math.ceil(max(radius, MIN_RADIUS) / res)
    n = max(2, math.ceil(math.dist(loc, target) / res))
    i, j = math.floor((loc[0] - ox) / res), math.floor((loc[1] - oy) / res)
    if (
        not (0 <= i < occupied.shape[0] and 0 <= j < occupied.shape[1])
        or occupied[max(0, i - reach) : i + reach + 1, max(0, j - reach) : j + reach + 1].any()
    ):
        return ""  # the object's estimate off the map or in a wall: nothing to say of its way
    for k in range(n + 1):
        x, y = loc[0] + (target[0] - loc[0]) * k / n, loc[1] + (target[1] - loc[1]) * k / n
        i, j = math.floor((x - ox) / res), math.floor((y - oy) / res)
        near = occupied[max(0, i - reach) : i + reach + 1, max(0, j - reach) : j + reach + 1]
        if near.any():
            return (
                f"the way from {_fmt(loc)} to {_fmt(target)} runs into the map's occupied cells at "
                f"{_fmt((x, y))}: an obstacle or furniture stands between the object and the target"
            )
    return ""


def object_route(grid: object, loc: Point, target: Point, radius: float) -> Path | None:
    """The object's shortest way from ``loc`` to ``target`` over the map grown by its size (None:
    there is none)."""
    space = FreeSpace.from_grid(
        grid, robot_radius=max(radius, MIN_RADIUS), clearance=ROUTE_CLEARANCE
    )
    # Not out through a wall never seen and round the room's outside: within the floor observed.
    clear = observed_clear(grid)
    xs, ys = np.nonzero(clear)
    if len(xs):
        res = float(grid.resolution)  # type: ignore[attr-defined]
        ox, oy = grid.origin  # type: ignore[attr-defined]
        lo, hi = (
            space.cell_of((ox + xs.min() * res, oy + ys.min() * res)),
            space.cell_of((ox + (xs.max() + 1) * res - 1e-9, oy + (ys.max() + 1) * res - 1e-9)),
        )
        inside = np.zeros_like(space.free)
        inside[max(0, lo[0]) : hi[0] + 1, max(0, lo[1]) : hi[1] + 1] = True
        space = FreeSpace(space.free & inside, space.origin, space.cell)
    return find_path(space, loc, target)


def legs(goal: PerceptGoal, path: Path) -> list[PerceptGoal]:
    """One place goal per corner of the route (each within ``LEG_BAND``), the goal itself last."""
    corners = path.waypoints[1:-1]
    band = max(goal.tolerance, LEG_BAND)
    return [replace(goal, target=c, tolerance=band) for c in corners] + [goal]


def route_legs(actor: Any, goal: PerceptGoal) -> list[PerceptGoal]:
    """A place goal's corners on the object's route (``planner.route``), refused up front
    (``Stop``) when the target is inside furniture or no route exists; [] for other goals."""
    from planner.outcome import Outcome, Stop
    from planner.trace import fmt

    s = actor.now()
    grid = getattr(actor.loop.perception, "grid", None)
    if goal.percept != "loc" or not isinstance(goal.target, tuple) or s.loc is None or grid is None:
        return []
    why = blocked_target(grid, goal.target, actor.observer.size, s.loc)
    path = None if why else object_route(grid, s.loc, goal.target, actor.observer.size)
    if path is None:
        why = why or (
            f"no way exists for the object from {fmt(s.loc)} to {fmt(goal.target)} over the map "
            f"grown by its radius {actor.observer.size:.2f} m (an obstacle closes it)"
        )
        raise Stop(
            Outcome.FAILED, why, actor.trace.add("fail", why, parent=actor.root, t_start=s.t)
        )
    if len(path.waypoints) > 2:
        actor.trace.add(
            "decide", f"the object's route round the obstacles: {' -> '.join(fmt(w) for w in path.waypoints)}",
            parent=actor.root, t_start=s.t, data={"route": [list(w) for w in path.waypoints]},
        )  # fmt: skip
    return legs(goal, path)[:-1]


def _fmt(xy: Point) -> str:
    return f"({xy[0]:.2f}, {xy[1]:.2f})"
