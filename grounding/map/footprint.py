"""Footprint clearing: the cells under the robot's own body are free, as a costmap's footprint clears.

A laser sees only ahead (180 degrees on the default robot), so a robot that backs into an object
it mapped long ago pushes it out of view, and no beam ever crosses the place the object left: the
map keeps the old face there, occupied. Yet the robot's body has stood in those cells, and the
body is solid: nothing else was there. ROS costmaps clear the cells under the robot's footprint
for the same reason (``footprint_clearing_enabled``). Here each update clears the cells whose
centres lie within the body's radius (``LocalizerConfig.body_radius``, the robot's own
configuration, not the world's truth) less ``GridConfig.footprint_margin`` (a cell's half
diagonal and a pose error; a wall the robot touches stays whole) and less
``GridConfig.footprint_sigmas`` times the pose estimate's position deviation (in a corridor,
along the direction the scan does not pin, the footprint shrinks away): their log-odds go to the
lower clamp, they are marked ever-clear (a thin leg can hide between beams, not under the body),
and their reflection counts are forgotten. A cell the map had held occupied for at least
``GridConfig.vacated_after`` updates is stamped *vacated* (``OccupancyGrid.vacated``): what the
map held there has moved, and a reading just behind it, when the robot turns round and sees the
object again, recedes (``grounding.objects.motion.receding_readings``: ``random(4)``, seed 2, a cylinder
the robot backed into and pushed 15 cm out of view). A cell a reading of this scan ended in is
left alone.
"""

from __future__ import annotations

import math

import numba

from grounding.map.integration import GridCells, UpdateRules
from grounding.map.surfaces import flag_around

__all__ = ["clear_footprint", "footprint_radius"]


@numba.njit(cache=True)
def clear_footprint(
    cells: GridCells, rules: UpdateRules, x: float, y: float, radius: float, stamp: int, flips
) -> int:
    """Clears the cells whose centres lie within ``radius`` (m) of (x, y) (m, map frame) at
    update ``stamp``; returns how many cells changed their occupied state (``flips``, int64
    (cap, 2), receives them while there is room, as ``integrate_scan``'s)."""
    log_odds = cells.log_odds
    nx = log_odds.shape[0]
    ny = log_odds.shape[1]
    res = cells.res
    nflip = 0
    if not radius > 0.0:
        return nflip
    i0 = max(int(math.floor((x - radius - cells.xmin) / res)), 0)
    i1 = min(int(math.floor((x + radius - cells.xmin) / res)) + 1, nx)
    j0 = max(int(math.floor((y - radius - cells.ymin) / res)), 0)
    j1 = min(int(math.floor((y + radius - cells.ymin) / res)) + 1, ny)
    r2 = radius * radius
    for i in range(i0, i1):
        cx = cells.xmin + (i + 0.5) * res - x
        for j in range(j0, j1):
            cy = cells.ymin + (j + 0.5) * res - y
            if cx * cx + cy * cy > r2 or cells.hit_stamp[i, j] == stamp:
                continue
            before = log_odds[i, j]
            log_odds[i, j] = rules.l_min
            cells.ever_clear[i, j] = True
            cells.reflect[i, j, 0] = 0.0  # nothing reflects where the body stands
            cells.reflect[i, j, 2] = -1.0
            since = cells.occupied_since[i, j]
            if since > 0:
                if stamp - since >= rules.vacated_after:
                    cells.vacated[i, j] = stamp  # held occupied, and the body stood there
                cells.occupied_since[i, j] = 0
            if before > rules.occ_thr:
                for q in range(cells.moments.shape[2]):
                    cells.moments[i, j, q] = 0.0
                flag_around(cells.surface_dirty, i, j)
                if nflip < flips.shape[0]:
                    flips[nflip, 0] = i
                    flips[nflip, 1] = j
                nflip += 1
    return nflip


def footprint_radius(body_radius: float, margin: float, sigmas: float, pose_sigma: float) -> float:
    """The radius the footprint clears, m: the body's, less ``margin`` and ``sigmas`` times the
    pose estimate's position deviation ``pose_sigma`` (m); 0 when that leaves nothing."""
    return max(float(body_radius) - float(margin) - float(sigmas) * float(pose_sigma), 0.0)
