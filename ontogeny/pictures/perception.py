"""Pictures of perception: the map with its ever-clear cells and paths, and a frame like Figure 1.

``save_map`` draws the occupancy grid (grey for occupied, light blue for the cells ever believed
clear), the robot's estimated path and, when known, its true path. ``save_frame`` draws one tick as
the paper's Figure 1: (a) the scan in the robot's frame, (b) the readings projected into the map,
the dynamic ones marked, each snapshot with its enclosing circle and tracker id. Both write a PNG
through the Agg canvas (no pyplot state), so they work headless.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Circle

EVER_CLEAR_COLOUR = "#cfe8ff"
OCCUPIED_COLOUR = "#303030"
ESTIMATE_COLOUR = "#1f77b4"
TRUE_COLOUR = "#111111"
STATIC_COLOUR = "#7f7f7f"
DYNAMIC_COLOUR = "#d62728"
SNAPSHOT_COLOUR = "#2ca02c"


def draw_grid(ax: Axes, grid: Any) -> None:
    """The map: ever-clear cells light blue, occupied cells dark, the rest (unknown) white."""
    occupied = grid.log_odds > grid.config.occupied_threshold
    image = np.zeros(grid.log_odds.shape, dtype=np.int8)
    image[grid.ever_clear] = 1
    image[occupied] = 2
    cmap = ListedColormap(["#ffffff", EVER_CLEAR_COLOUR, OCCUPIED_COLOUR])
    ax.imshow(
        image.T,
        origin="lower",
        extent=grid.extent,
        cmap=cmap,
        vmin=0,
        vmax=2,
        interpolation="nearest",
    )


def _zoom_to_known(ax: Axes, grid: Any, path: np.ndarray, pad: float = 0.3) -> None:
    """Limit the axes to the cells the map knows (ever clear or occupied) and the path."""
    known = grid.ever_clear | (grid.log_odds > grid.config.occupied_threshold)
    ii, jj = np.nonzero(known)
    xmin, _, ymin, _ = grid.extent
    res = grid.resolution
    xs = (
        np.concatenate((xmin + res * np.array([ii.min(), ii.max() + 1]), path[:, 0]))
        if ii.size
        else path[:, 0]
    )
    ys = (
        np.concatenate((ymin + res * np.array([jj.min(), jj.max() + 1]), path[:, 1]))
        if jj.size
        else path[:, 1]
    )
    ax.set_xlim(xs.min() - pad, xs.max() + pad)
    ax.set_ylim(ys.min() - pad, ys.max() + pad)


def _frame(ax: Axes, title: str) -> None:
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _save(fig: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=110)
    return path


def save_map(
    path: str | Path,
    grid: Any,
    estimated: np.ndarray,
    true: np.ndarray | None = None,
    title: str = "map",
) -> Path:
    """The map with its ever-clear cells, the estimated path and (when given) the true path.

    Args:
        path: the PNG to write.
        grid: a ``grounding.map.occupancy.OccupancyGrid``.
        estimated: (T, 2+) the estimated poses, m.
        true: (T, 2+) the true poses, m, or None (a recorded log).
        title: the picture's title.
    """
    fig = Figure(figsize=(7.5, 6.0))
    ax = fig.add_subplot()
    draw_grid(ax, grid)
    est = np.asarray(estimated)
    ax.plot(est[:, 0], est[:, 1], color=ESTIMATE_COLOUR, lw=1.2, label="estimated path")
    if true is not None and len(true):
        tru = np.asarray(true)
        ax.plot(tru[:, 0], tru[:, 1], color=TRUE_COLOUR, lw=0.8, ls="--", label="true path")
    ax.plot(est[:1, 0], est[:1, 1], "o", color=ESTIMATE_COLOUR, ms=5, label="start")
    _zoom_to_known(ax, grid, est)
    ax.legend(loc="upper right", fontsize=8, framealpha=0.8)
    _frame(ax, f"{title}: ever-clear cells (light blue), occupied (dark)")
    return _save(fig, Path(path))


def save_frame(
    path: str | Path,
    percepts: Any,
    bearings: np.ndarray,
    range_max: float,
    grid: Any | None = None,
    title: str = "frame",
) -> Path:
    """One tick as in the paper's Figure 1: the scan, its dynamic readings and the snapshots.

    Args:
        path: the PNG to write.
        percepts: a ``grounding.pipeline.Percepts``.
        bearings: float64[n], each beam's bearing about the heading, rad.
        range_max: readings at or above it are no-returns (not drawn), m.
        grid: the map to draw under panel (b), or None.
        title: the picture's title.
    """
    ranges = np.asarray(percepts.ranges)
    dynamic = np.asarray(percepts.dynamic)
    hit = (ranges > 0.0) & (ranges < range_max)  # returns (an invalid beam reads 0)
    fig = Figure(figsize=(12.0, 5.5))
    a = fig.add_subplot(1, 2, 1)
    # (a) The robot's own view: x ahead, y to its left.
    lx, ly = ranges * np.cos(bearings), ranges * np.sin(bearings)
    for i in np.flatnonzero(hit)[::3]:
        a.plot((0.0, lx[i]), (0.0, ly[i]), color="#e0e0e0", lw=0.5, zorder=1)
    a.scatter(lx[hit & ~dynamic], ly[hit & ~dynamic], s=4, color=STATIC_COLOUR, label="static")
    a.scatter(lx[dynamic], ly[dynamic], s=8, color=DYNAMIC_COLOUR, label="dynamic")
    a.add_patch(Circle((0.0, 0.0), 0.2, fill=False, color=ESTIMATE_COLOUR))
    a.legend(loc="upper right", fontsize=8)
    _frame(a, f"(a) the scan at t = {percepts.t:g} s, robot frame")
    a.set_xlabel("ahead (m)")
    a.set_ylabel("left (m)")
    b = fig.add_subplot(1, 2, 2)
    if grid is not None:
        draw_grid(b, grid)
    x, y, th = percepts.pose
    wx, wy = x + ranges * np.cos(th + bearings), y + ranges * np.sin(th + bearings)
    b.scatter(wx[hit & ~dynamic], wy[hit & ~dynamic], s=4, color=STATIC_COLOUR, label="static")
    b.scatter(wx[dynamic], wy[dynamic], s=8, color=DYNAMIC_COLOUR, label="dynamic")
    b.add_patch(Circle((x, y), 0.2, fill=False, color=ESTIMATE_COLOUR))
    b.plot((x, x + 0.35 * math.cos(th)), (y, y + 0.35 * math.sin(th)), color=ESTIMATE_COLOUR)
    for snap in percepts.snapshots:
        b.add_patch(
            Circle(snap.center, max(snap.radius, 0.03), fill=False, color=SNAPSHOT_COLOUR, lw=1.5)
        )
        label = "untracked" if snap.tracker is None else f"tau{snap.tracker}"
        b.annotate(
            label,
            (snap.center[0], snap.center[1] + snap.radius),
            color=SNAPSHOT_COLOUR,
            fontsize=9,
            ha="center",
            va="bottom",
        )
    if hit.any():
        xs, ys = np.append(wx[hit], x), np.append(wy[hit], y)
        pad = 0.3
        b.set_xlim(xs.min() - pad, xs.max() + pad)
        b.set_ylim(ys.min() - pad, ys.max() + pad)
    b.legend(loc="upper right", fontsize=8)
    _frame(b, "(b) readings in the map: dynamic ones form snapshots (circles)")
    fig.suptitle(title, fontsize=11)
    return _save(fig, Path(path))
