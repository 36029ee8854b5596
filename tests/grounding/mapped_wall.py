"""A test fixture: the map of a wall along x = 0, seen from (1, 0) facing it."""

from __future__ import annotations

import numpy as np

from grounding.map.occupancy import OccupancyGrid
from sim.sensors import Pose

BEARINGS = np.radians(np.arange(-90.0, 90.5, 1.0))
"""The default laser's 181 one-degree beams."""


def wall_at_x0(updates: int = 5) -> OccupancyGrid:
    """A map of a wall along x = 0, seen ``updates`` times from (1, 0) facing it (the beams that
    miss it no-returns at 8 m)."""
    grid = OccupancyGrid(center=(1.0, 0.0))
    a = np.pi + BEARINGS
    ranges = np.where(np.cos(a) < -0.2, -1.0 / np.minimum(np.cos(a), -1e-9), 8.0)
    for _ in range(updates):
        grid.update(Pose(1.0, 0.0, np.pi), np.minimum(ranges, 8.0), BEARINGS, 8.0)
    return grid
