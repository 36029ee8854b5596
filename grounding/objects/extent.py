"""A new tracker's extent from the map: the outline the map lately vacated where its object was found.

An object the map held (there from the start, or standing long enough to be mapped) and then
pushed is found by the place it left: its old faces' cells are vacated (``OccupancyGrid.vacated``)
and the readings just behind them recede (``grounding.objects.motion.receding_readings``). The tracker
born then has seen only the part in view, often a corner a few centimetres across, and its size
(the largest radius of its snapshots) says the object is that small. Its claim reach, its
fragments' fit and the unknown floor kept out of the map around it when it leaves view all
follow that size, so when the object re-enters view 0.3-0.4 m from the corner, its readings are
not claimed, become brief second trackers, or are absorbed into the map (``random(2)``, seed 2:
a 0.6 x 0.4 m box tracked by a 3 cm corner).

The map knew more: the cells it released are the object's old outline, as far as the robot had
mapped it. ``released_outline`` takes the lately vacated cells (within ``ExtentConfig.ticks``
updates) connected (8-neighbours) to one within ``reach`` of the new snapshot's circle, no
farther than ``span`` from its centre, and returns the radius of their smallest enclosing circle
(grown by half a cell): a lower bound of the object's extent. The pipeline gives it to the
tracker born on that snapshot (``Trackers.grow``). Space the map never held (a person walking
in, an object put on seen floor) vacates nothing, so such trackers keep their own size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from kb.errors import ConfigurationError
from kb.ontology import Snapshot

__all__ = ["ExtentConfig", "released_outline"]

_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class ExtentConfig:
    """How a new tracker's extent is read from the cells the map released.

    Args:
        ticks: a cell counts when vacated within this many map updates (0 turns the rule
            off; as ``MotionConfig.recede_ticks``: a receding reading's witness).
        reach: m; the outline starts at a vacated cell within this of the snapshot's circle
            (``MotionConfig.recede_reach``: how far short of a receding reading its beam
            crossed the place left).
        span: m; and takes no cell farther than this from the snapshot's centre (twice the
            reach: the object's far corner, the push's length between).
    """

    ticks: int = 30
    reach: float = 0.4
    span: float = 0.8

    def __post_init__(self) -> None:
        if self.ticks < 0:
            raise ConfigurationError(f"ticks must be >= 0, actual value: {self.ticks}")
        if not (self.reach >= 0 and self.span >= 0):
            raise ConfigurationError(
                f"reach and span must be >= 0, actual values: {self.reach}, {self.span}"
            )


def released_outline(snapshot: Snapshot, grid: object, config: ExtentConfig | None = None) -> float:
    """The radius of the outline the map lately vacated beside a snapshot, m (0: none).

    Args:
        snapshot: the snapshot (a new tracker's first), in the map frame.
        grid: the map (``grounding.map.occupancy.OccupancyGrid``: ``vacated``, ``n_updates``,
            ``origin``, ``resolution``).
        config: the settings.
    """
    from grounding.objects.snapshots import min_enclosing_circle

    c = config if config is not None else ExtentConfig()
    if c.ticks <= 0:
        return 0.0
    vacated = grid.vacated  # type: ignore[attr-defined]
    now = int(grid.n_updates)  # type: ignore[attr-defined]
    res = float(grid.resolution)  # type: ignore[attr-defined]
    xmin, ymin = grid.origin  # type: ignore[attr-defined]
    (cx, cy), r = snapshot.center, snapshot.radius
    nx, ny = vacated.shape
    i0 = max(int(math.floor((cx - c.span - xmin) / res)), 0)
    i1 = min(int(math.floor((cx + c.span - xmin) / res)) + 1, nx)
    j0 = max(int(math.floor((cy - c.span - ymin) / res)), 0)
    j1 = min(int(math.floor((cy + c.span - ymin) / res)) + 1, ny)
    if i1 <= i0 or j1 <= j0:
        return 0.0
    stamps = vacated[i0:i1, j0:j1]
    lately = (stamps > 0) & (now - stamps <= c.ticks)
    if not lately.any():
        return 0.0
    ii, jj = np.nonzero(lately)
    x = xmin + (i0 + ii + 0.5) * res
    y = ymin + (j0 + jj + 0.5) * res
    d = np.hypot(x - cx, y - cy)
    lately[ii[d > c.span], jj[d > c.span]] = False
    seeds = (d <= r + c.reach) & (d <= c.span)
    if not seeds.any():
        return 0.0
    labels, _ = ndimage.label(lately, structure=_EIGHT)
    chosen = np.unique(labels[ii[seeds], jj[seeds]])
    keep = np.isin(labels[ii, jj], chosen[chosen > 0])
    pts = np.column_stack((x[keep], y[keep]))
    if len(pts) < 2:
        return 0.5 * res
    return min_enclosing_circle(pts)[2] + 0.5 * res
