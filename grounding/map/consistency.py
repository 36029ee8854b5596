"""Map consistency without truth: how many of a scan's static endpoints the map already explained.

A static reading is consistent when its endpoint lands within a cell of a cell the map held
occupied *before* that scan (a scan cannot agree with itself); the share over a run says how
static the static map is. ``ConsistencyMeter`` watches a grid through its observer hook.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from sim.sensors import Pose

if TYPE_CHECKING:
    from grounding.map.occupancy import OccupancyGrid

__all__ = ["ConsistencyMeter", "scan_consistency"]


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

    Attached to a grid (it joins ``grid.observers``), it sees every scan just before the grid
    integrates it, and counts with ``scan_consistency`` against the map *as it was before that
    scan*; the first scan (an empty map) is skipped. It also counts the readings with a return
    and those the caller flagged dynamic.

    >>> from grounding.map.occupancy import OccupancyGrid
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
        grid.observers.append(self)

    def before_update(
        self,
        pose: Pose,
        ranges: np.ndarray,
        bearings: np.ndarray,
        range_max: float,
        static: np.ndarray | None,
    ) -> None:
        """Counts one scan against the map as it is before the scan (``ScanObserver``)."""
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

    @property
    def consistency(self) -> float:
        """Share of static endpoints (scans 2..N) within ``cells`` of the map's occupied cells."""
        return self.consistent / self.counted if self.counted else 0.0

    @property
    def dynamic_share(self) -> float:
        """Share of readings with a return that were flagged dynamic."""
        return self.dynamic / self.returned if self.returned else 0.0
