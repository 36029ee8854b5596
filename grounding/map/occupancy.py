"""The static map: a log-odds occupancy grid that also marks every cell ever believed clear.

The grid follows Thrun, Burgard & Fox (2005): each beam clears the cells it crosses and, when it is
a static reading, makes its endpoint cell more likely occupied. Beside the usual log-odds it keeps
the paper's mark (Modayil & Kuipers, "Formation of Trackers"): a boolean per cell, set once the
cell's log-odds falls below a strong threshold and never reset. A reading whose endpoint lands in
such a cell violates the static world and is dynamic.

Log-odds assume a cell is wholly full or empty and its beams independent. A 2 cm chair leg fills
part of a 5 cm cell, beams passing beside it drive its log-odds down while others keep ending on
it, and at a few metres a leg can fall between two beams; a face seen edge-on hides along the beams
that graze it. Once such a cell was ever-clear, the readings on it were dynamic, never again
integrated as hits, and the leg became a tracker for good (README: the clutter figures). So the
mark asks for more than low log-odds:

- no cell of its 3 x 3 reflects: at most ``max_reflection`` of the beams that recently observed
  each ended in it (Thrun et al.'s reflection rate, with forgetting, so the cells of an object
  taken away do become ever-clear once beams cross them);
- beyond ``dense_range``, where beams lie far apart, it was seen free along two lines at least
  ``min_spread`` apart (not only edge-on, not only between the same two beams), or passing beams
  crossed it through each of ``sweep_bins`` strips of its width (1.25 cm for 4 strips of a 5 cm
  cell): a robot turning in place sweeps its beams across a far cell along one line, and a leg
  (2 cm) in the cell stops every beam of the strip it stands in, so that strip is never passed
  and the cell never swept; nearer, one line suffices, so a robot standing still sees the space
  around it clear.

From one spot, a cell crossed beside a thin leg between two beams is no different from clear
floor, and the experimenter may put an object on floor seen so. ``dense_range`` is where the
laser's neighbouring beams lie ``dense_spacing`` apart (3.9 cm, a little under a chair leg's 4 cm:
2.25 m for 1-degree beams, 4.5 m for half-degree ones), so nearer no leg hides between two;
farther, floor seen from one spot is marked clear only by the recent scans' witness
(``grounding.objects.motion``: an object put where beams had just passed) or once swept.

Frames and indexing: cell ``(i, j)`` covers ``[xmin + i*res, xmin + (i+1)*res) x
[ymin + j*res, ymin + (j+1)*res)``; arrays are indexed ``[i, j]`` (x first), so draw them with
``imshow(a.T, origin="lower", extent=grid.extent)``. Cell boundaries lie on the global lattice
``k * res``, so the grid can grow by whole cells without resampling.

Extent and memory: by default the grid starts as ``initial_size`` metres around ``center`` and grows
(by ``grow_margin`` beyond what a scan needs) whenever a scan reaches outside it; its per-cell
arrays are listed in ``OccupancyGrid`` (README: the memory of the sim's room and of loop5).
``max_cells`` bounds it: past it the grid rolls, keeping a square window around the robot (see
``GridConfig.max_cells``). A fixed ``extent`` turns growth off; readings beyond it are then ignored.

Beams that read ``range_max`` or more (+inf too) are no-returns: nothing within range along them. They never
mark, and clear their ray up to ``no_return_range`` (at most ``no_return_margin`` short of
``range_max``) by ``l_free_no_return``, weaker evidence than a return's (as ROS costmaps'
``raytrace_range`` with ``inf_is_valid``): so the open floor of a hall whose far walls lie beyond
range is seen clear, and an object placed there violates the map. The ray stops at the first cell
with an occupied cell around it (a dropout in front of a wall must not wear the wall down), and
walls beyond ``no_return_range`` are never touched. The cells under the robot's own body are free (``clear_footprint``, ``grounding.map.footprint``:
a costmap's footprint clearing). Dynamic readings clear their ray up to
``dynamic_margin`` short of the endpoint and never mark it occupied, so an object never enters the
static map. Static readings mark their endpoint's cell and clear their ray up to a margin short of
it that grows as the beam meets the surface more obliquely (see ``GridConfig.hit_margin``): a
grazing beam runs inside the wall's cells for a long way and would otherwise erase the wall, whose
cells would then be ever-clear and its readings dynamic. A cell hit by a scan is not cleared by
that scan's other beams.

For matching below the cell size, each cell keeps the moments of the static endpoints that fell in
it and a surface patch (``grounding.map.surfaces``). Observers (``OccupancyGrid.observers``, e.g.
``grounding.map.consistency.ConsistencyMeter``) see each scan just before it is integrated.
"""

from __future__ import annotations

import math
from typing import Protocol

import numba
import numpy as np
from scipy import ndimage

from grounding.map.grid_config import GridConfig
from grounding.map.integration import GridCells, UpdateRules, pack_rules
from grounding.map.map_update import (
    apply_flips,
    field_offsets,
    footprint_cells,
    refresh_freed,
    update_cells,
)
from grounding.map.static_map import ClearView, FieldView, SurfaceView
from kb.errors import PerceptionError
from sim.sensors import Pose

__all__ = ["GridConfig", "OccupancyGrid", "ScanObserver"]

_AROUND = np.array([(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1)], dtype=np.int64)


# ---------------------------------------------------------------------------------------------
# Hot loops of the point queries (the updates' and the field's: ``grounding.map.map_update``)


@numba.njit(cache=True)
def _near_occupied(xy, log_odds, occ_thr, xmin, ymin, res, cells):
    """Per point: is a cell within ``cells`` (Chebyshev) of its cell occupied? Only the blocks
    around the points are read (the whole grid is 0.6 M cells on loop5)."""
    nx = log_odds.shape[0]
    ny = log_odds.shape[1]
    out = np.zeros(xy.shape[0], dtype=np.bool_)
    for k in range(xy.shape[0]):
        ci = int(math.floor((xy[k, 0] - xmin) / res))
        cj = int(math.floor((xy[k, 1] - ymin) / res))
        for i in range(max(ci - cells, 0), min(ci + cells + 1, nx)):
            for j in range(max(cj - cells, 0), min(cj + cells + 1, ny)):
                if log_odds[i, j] > occ_thr:
                    out[k] = True
    return out


# ---------------------------------------------------------------------------------------------


class ScanObserver(Protocol):
    """Sees each scan an ``OccupancyGrid`` integrates, just before (the map as it was before it)."""

    def before_update(
        self,
        pose: Pose,
        ranges: np.ndarray,
        bearings: np.ndarray,
        range_max: float,
        static: np.ndarray,
    ) -> None: ...


class OccupancyGrid:
    """A growing log-odds occupancy grid with the ever-clear mark and a likelihood field.

    Args:
        config: how the grid is built; the defaults suit the simulator and loop5.
        center: where the first grid is centred, m (the robot's start).

    >>> grid = OccupancyGrid(center=(3.0, 2.0))
    >>> grid.resolution
    0.05
    """

    def __init__(
        self, config: GridConfig | None = None, center: tuple[float, float] = (0.0, 0.0)
    ) -> None:
        self.config = config if config is not None else GridConfig()
        res = self.config.resolution
        if self.config.extent is not None:
            xmin, xmax, ymin, ymax = self.config.extent
        else:
            w, h = self.config.initial_size
            xmin, xmax = center[0] - w / 2, center[0] + w / 2
            ymin, ymax = center[1] - h / 2, center[1] + h / 2
        # integer lattice indices of the lower-left cell and the size, so growth is exact
        self._i0 = math.floor(xmin / res)
        self._j0 = math.floor(ymin / res)
        nx = max(1, math.ceil(xmax / res) - self._i0)
        ny = max(1, math.ceil(ymax / res) - self._j0)
        self._check_size(nx, ny)
        self.log_odds = np.zeros((nx, ny), dtype=np.float32)
        self.ever_clear = np.zeros((nx, ny), dtype=np.bool_)
        self._hit_stamp = np.zeros((nx, ny), dtype=np.int32)
        self.moments = np.zeros((nx, ny, 7), dtype=np.float32)
        """Per cell: count, sums of u, v, u^2, uv, v^2 of its static endpoints (u, v: offsets
        from the cell's lower-left corner, m), each weighted (``GridConfig.pinned_sigma``), and
        the weighted sum of the variance along the surface's normal of the poses they were
        seen from (m^2, ``grounding.map.surfaces.patch_spread``); where in the cell the surface
        lies, and how well that is known."""
        self.surfaces = np.full((nx, ny, 5), np.nan, dtype=np.float32)
        """Per cell: the surface patch fitted to the endpoints of the occupied 3 x 3 around it
        (mean u, mean v, normal x, normal y, spread); a zero normal is a point-like patch (see
        ``fit_surface``), a NaN mean no patch. Refitted lazily: read it through ``surface_of``."""
        self.surface_dirty = np.zeros((nx, ny), dtype=np.bool_)
        self.reflections = np.zeros((nx, ny, 4), dtype=np.float32)
        """Per cell: the forgetting counts of the static endpoints in it and of all beams that
        observed it (endpoints plus passes), each multiplied by ``1 - 1 / reflection_memory`` at
        every observation (their ratio is the cell's recent reflection rate); the lines it
        was seen free along: 0 none yet, 1 + the first line's direction (mod pi, rad), or -1
        once a second line at least ``min_spread`` away crossed it, or beams passed through all
        its strips, or it was crossed within ``dense_range``; and the bit mask of the
        ``sweep_bins`` strips passing beams crossed (beyond ``dense_range``)."""
        self.occupied_since = np.zeros((nx, ny), dtype=np.int32)
        """Per cell: the update at which a static endpoint first made it occupied since it was
        last vacated (0: not since)."""
        self.vacated = np.zeros((nx, ny), dtype=np.int32)
        """Per cell: the update (``n_updates``) at which it was last *vacated*: held occupied,
        then seen clear with high confidence, or stood in by the robot's body
        (``clear_footprint``) (0: never). The static world's assumption broke
        there: what the map held moved (``grounding.objects.motion.receding_readings``)."""
        self._field = np.full((nx, ny), self.config.field_max_dist, dtype=np.float32)
        self.rolls = 0
        """How often the grid rolled: it would have grown past ``max_cells``, so it kept the
        window around the robot and dropped the cells beyond (``GridConfig.max_cells``)."""
        self.dropped_cells = 0
        """The known cells (not unknown log-odds, or ever-clear) the rolls dropped."""
        self._flips = np.zeros((4096, 2), dtype=np.int64)
        self._stale: tuple[int, int, int, int] | None = None  # cell box whose field needs a redo
        self._freed: list[np.ndarray] = []  # cells freed since the field's last redo (k, 2)
        self._offsets = field_offsets(self.config.resolution, self.config.field_max_dist)
        self.n_updates = 0
        self._rules = UpdateRules.of(self.config)
        self._rules_a = pack_rules(self._rules)
        self._reach_box = np.zeros(4)  # a scan's box, when the grid must grow for it
        self._box = np.zeros(4, dtype=np.int64)  # the cells an update freed (the field's redo)
        self._pack()
        self.observers: list[ScanObserver] = []
        """Called with each scan just before it is integrated, in order (``ScanObserver``)."""

    # -- geometry --------------------------------------------------------------------------

    @property
    def resolution(self) -> float:
        return self.config.resolution

    @property
    def shape(self) -> tuple[int, int]:
        return self.log_odds.shape  # type: ignore[return-value]

    @property
    def origin(self) -> tuple[float, float]:
        """(xmin, ymin), the lower-left corner of cell (0, 0), m."""
        return self._origin

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax), m."""
        res = self.config.resolution
        nx, ny = self.log_odds.shape
        return self._i0 * res, (self._i0 + nx) * res, self._j0 * res, (self._j0 + ny) * res

    def world_to_cell(self, xy: np.ndarray) -> np.ndarray:
        """The cell (i, j) of each point (int64 (k, 2)); cells may lie outside the grid."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        xmin, ymin = self.origin
        return np.floor((xy - (xmin, ymin)) / self.config.resolution).astype(np.int64)

    def cell_centers(self, cells: np.ndarray) -> np.ndarray:
        """The centre (x, y) of each cell (float64 (k, 2)), m."""
        xmin, ymin = self.origin
        return (np.asarray(cells, dtype=np.float64) + 0.5) * self.config.resolution + (xmin, ymin)

    def _lookup(self, array: np.ndarray, xy: np.ndarray) -> np.ndarray:
        cells = self.world_to_cell(xy)
        nx, ny = array.shape
        inside = (cells[:, 0] >= 0) & (cells[:, 0] < nx) & (cells[:, 1] >= 0) & (cells[:, 1] < ny)
        out = np.zeros(len(cells), dtype=np.bool_)
        out[inside] = array[cells[inside, 0], cells[inside, 1]]
        return out

    def occupied(self) -> np.ndarray:
        """The occupied cells, bool (nx, ny)."""
        return self.log_odds > self.config.occupied_threshold

    def mark_ever_clear(self, xy: np.ndarray) -> None:
        """Mark the cells of the points (k, 2) ever-clear, inside the grid: where another witness
        than the log-odds (the last few scans, ``grounding.objects.motion``) saw them clear before an
        object moved in, so that its readings stay dynamic after its tracker has ended."""
        cells = self.world_to_cell(xy)
        nx, ny = self.ever_clear.shape
        inside = (cells[:, 0] >= 0) & (cells[:, 0] < nx) & (cells[:, 1] >= 0) & (cells[:, 1] < ny)
        self.ever_clear[cells[inside, 0], cells[inside, 1]] = True

    def release(self, xy: np.ndarray, held_since: int | None = None) -> None:
        """Let go of the cells of the points (k, 2), inside the grid: an object the map held
        there has been seen to move (``grounding.objects.motion.receding_readings``), so each point's
        cell and the 3 x 3 around it are occupied no longer (log-odds at most 0, the unknown
        level) and the point's cell is ever-clear: the object's readings there stay dynamic.
        Cells held occupied since before update ``held_since`` are kept (a wall the object was
        pushed against)."""
        cells = self.world_to_cell(xy)
        nx, ny = self.log_odds.shape
        inside = (cells[:, 0] >= 0) & (cells[:, 0] < nx) & (cells[:, 1] >= 0) & (cells[:, 1] < ny)
        cells = cells[inside]
        if not len(cells):
            return
        self.ever_clear[cells[:, 0], cells[:, 1]] = True
        around = (cells[:, None, :] + _AROUND[None, :, :]).reshape(-1, 2)
        around = np.clip(around, 0, (nx - 1, ny - 1))
        threshold = min(0.0, self.config.occupied_threshold)
        held = self.log_odds[around[:, 0], around[:, 1]] > threshold
        if held_since is not None:
            since = self.occupied_since[around[:, 0], around[:, 1]]
            held &= (since == 0) | (since >= held_since)
        if held.any():
            flipped = np.unique(around[held], axis=0)
            self.log_odds[flipped[:, 0], flipped[:, 1]] = threshold
            self.occupied_since[flipped[:, 0], flipped[:, 1]] = 0
            self.moments[flipped[:, 0], flipped[:, 1]] = 0.0
            dirty = np.clip(
                (flipped[:, None, :] + _AROUND[None]).reshape(-1, 2), 0, (nx - 1, ny - 1)
            )
            self.surface_dirty[dirty[:, 0], dirty[:, 1]] = True
            self._apply_flips(np.ascontiguousarray(flipped, dtype=np.int64))

    @property
    def may_be_vacated(self) -> bool:
        """Whether some cell may be vacated (``vacated``): a cell is vacated only by an update
        ``vacated_after`` or more after the one (at least the first) that made it occupied, so
        within the first ``vacated_after`` updates none is."""
        return self.n_updates > self.config.vacated_after

    def ever_clear_at(self, xy: np.ndarray) -> np.ndarray:
        """Whether each point's cell was ever believed clear (bool[k]); outside the grid: False."""
        return self._lookup(self.ever_clear, xy)

    def occupied_at(self, xy: np.ndarray) -> np.ndarray:
        """Whether each point's cell is occupied now (bool[k]); outside the grid: False."""
        return self._lookup(self.occupied(), xy)

    def near_occupied_at(self, xy: np.ndarray, cells: int = 1) -> np.ndarray:
        """Whether an occupied cell lies within ``cells`` cells (Chebyshev) of each point's cell."""
        xy = np.ascontiguousarray(np.asarray(xy, dtype=np.float64).reshape(-1, 2))
        xmin, ymin = self.origin
        return _near_occupied(
            xy, self.log_odds, self.config.occupied_threshold, xmin, ymin, self.resolution, cells
        )

    def _pack(self) -> None:
        """Keeps what the compiled updates take, as plain arrays and tuples (numba types a named
        tuple's fields one by one in Python at every call): the cells, the extent, the field's
        truncation; and the origin and the views the other stages read (``_views``). The arrays
        are replaced only when the grid grows (``_ensure``), which calls it."""
        res = self.config.resolution
        self._origin = (self._i0 * res, self._j0 * res)
        self._packed = tuple(self.cells())
        self._extent_a = np.array(self.extent, dtype=np.float64)
        self._max_dist = float(self.config.field_max_dist)
        self._clear_view, self._field_view, self._surface_view = self._views()

    def cells(self) -> GridCells:
        """The per-cell arrays as ``integrate_scan`` writes them (valid until the grid grows)."""
        xmin, ymin = self.origin
        return GridCells(
            self.log_odds, self.ever_clear, self._hit_stamp, self.moments, self.surface_dirty,
            self.reflections, float(xmin), float(ymin), float(self.config.resolution),
            self.occupied_since, self.vacated,
        )  # fmt: skip

    def clear_view(self) -> ClearView:
        """The ever-clear mark and occupancy for the snapshots' compiled test (until it grows)."""
        return self._clear_view

    def field_view(self) -> FieldView:
        """The likelihood field for the matchers (``StaticMap``; valid until the next update)."""
        self.likelihood_field()  # brought up to date in place
        return self._field_view

    def surface_view(self) -> SurfaceView:
        """The surface patches for the matchers (``StaticMap``; valid until the next update)."""
        return self._surface_view

    def _views(self) -> tuple[ClearView, FieldView, SurfaceView]:
        """The views of ``clear_view``, ``field_view`` and ``surface_view``, built anew when the
        grid grows (their arrays change in place otherwise)."""
        xmin, ymin = self.origin
        c = self.config
        clear = ClearView(
            self.ever_clear, self.log_odds, float(c.occupied_threshold),
            float(xmin), float(ymin), float(c.resolution),
        )  # fmt: skip
        field = FieldView(
            self._field, float(xmin), float(ymin), float(self.resolution),
            float(c.field_max_dist),
        )  # fmt: skip
        surface = SurfaceView(
            self.log_odds, self.moments, self.surfaces, self.surface_dirty,
            float(c.occupied_threshold), float(c.planar), float(xmin), float(ymin),
            float(c.resolution), float(c.pinned_sigma) ** 2,
        )  # fmt: skip
        return clear, field, surface

    # -- updating --------------------------------------------------------------------------

    def _check_size(self, nx: int, ny: int) -> None:
        if nx * ny > self.config.max_cells:
            raise PerceptionError(
                f"the occupancy grid may hold at most max_cells={self.config.max_cells} cells, "
                f"actual value: {nx * ny} ({nx} x {ny})"
            )

    def _ensure(self, xlo: float, xhi: float, ylo: float, yhi: float) -> None:
        """Grows the grid so that it covers the box, with ``grow_margin`` to spare."""
        if self.config.extent is not None:
            return
        gxmin, gxmax, gymin, gymax = self.extent
        if xlo >= gxmin and xhi < gxmax and ylo >= gymin and yhi < gymax:
            return
        m = self.config.grow_margin
        i0, i1, j0, j1 = self._grown_box(xlo, xhi, ylo, yhi, m, m)
        if (i1 - i0) * (j1 - j0) > self.config.max_cells:
            i0, i1, j0, j1 = self._rolled_box(xlo, xhi, ylo, yhi)
        self._resize(i0, i1, j0, j1)

    def _grown_box(
        self, xlo: float, xhi: float, ylo: float, yhi: float, mx: float, my: float
    ) -> tuple[int, int, int, int]:
        """The lattice box (i0, i1, j0, j1) of the grid grown to cover the box (m), with
        ``mx`` and ``my`` m to spare beyond each side that grows."""
        res = self.config.resolution
        gxmin, gxmax, gymin, gymax = self.extent
        nx_old, ny_old = self.log_odds.shape
        i0 = min(self._i0, math.floor((xlo - mx) / res)) if xlo < gxmin else self._i0
        j0 = min(self._j0, math.floor((ylo - my) / res)) if ylo < gymin else self._j0
        i1 = self._i0 + nx_old
        i1 = max(i1, math.ceil((xhi + mx) / res)) if xhi >= gxmax else i1
        j1 = self._j0 + ny_old
        j1 = max(j1, math.ceil((yhi + my) / res)) if yhi >= gymax else j1
        return i0, i1, j0, j1

    def _rolled_box(self, xlo: float, xhi: float, ylo: float, yhi: float) -> tuple[int, ...]:
        """The lattice box (i0, i1, j0, j1) of the rolling window: the largest square of at
        most ``max_cells`` cells, centred on the scan's box (xlo..xhi, ylo..yhi, m); a scan
        whose box (with ``grow_margin``) does not fit in it is an error."""
        res, m = self.config.resolution, self.config.grow_margin
        side = math.isqrt(self.config.max_cells)
        need_i = math.ceil((xhi + m) / res) - math.floor((xlo - m) / res)
        need_j = math.ceil((yhi + m) / res) - math.floor((ylo - m) / res)
        if need_i > side or need_j > side:
            raise PerceptionError(
                f"one scan spans {need_i} x {need_j} cells with its margin, more than the "
                f"occupancy grid's rolling window of max_cells={self.config.max_cells} "
                f"({side} x {side}) holds"
            )
        ci = math.floor((xlo + xhi) / 2 / res)
        cj = math.floor((ylo + yhi) / 2 / res)
        return ci - side // 2, ci - side // 2 + side, cj - side // 2, cj - side // 2 + side

    def _resize(self, i0: int, i1: int, j0: int, j1: int) -> None:
        """The grid covers the lattice box (i0, i1, j0, j1) now: what it held there is kept,
        the rest is new (unknown); cells outside the box are dropped (a roll: counted in
        ``rolls`` and ``dropped_cells``)."""
        nx, ny = i1 - i0, j1 - j0
        self._check_size(nx, ny)
        nx_old, ny_old = self.log_odds.shape
        # the old cells' range inside the new box, in the old grid's indices
        a0, a1 = max(i0 - self._i0, 0), min(i1 - self._i0, nx_old)
        b0, b1 = max(j0 - self._j0, 0), min(j1 - self._j0, ny_old)
        if (a0, a1, b0, b1) != (0, nx_old, 0, ny_old):
            known = (self.log_odds != 0) | self.ever_clear
            kept = int(known[a0:a1, b0:b1].sum()) if a1 > a0 and b1 > b0 else 0
            self.dropped_cells += int(known.sum()) - kept
            self.rolls += 1
        di, dj = self._i0 - i0, self._j0 - j0
        for name, fill in (
            ("log_odds", 0.0),
            ("ever_clear", False),
            ("_hit_stamp", 0),
            ("moments", 0.0),
            ("surfaces", np.nan),
            ("surface_dirty", False),
            ("reflections", 0.0),
            ("occupied_since", 0),
            ("vacated", 0),
        ):
            old = getattr(self, name)
            new = np.full((nx, ny, *old.shape[2:]), fill, dtype=old.dtype)
            new[a0 + di : a1 + di, b0 + dj : b1 + dj] = old[a0:a1, b0:b1]
            setattr(self, name, new)
        old = self._field
        self._field = np.full((nx, ny), self.config.field_max_dist, dtype=np.float32)
        self._field[a0 + di : a1 + di, b0 + dj : b1 + dj] = old[a0:a1, b0:b1]
        if self._freed:
            freed = np.concatenate(self._freed) + (di, dj)
            inside = (freed >= 0).all(axis=1) & (freed[:, 0] < nx) & (freed[:, 1] < ny)
            self._freed = [np.ascontiguousarray(freed[inside])]
        if self._stale is not None:
            a, b, c, d = self._stale
            a, b = max(a + di, 0), min(b + di, nx)
            c, d = max(c + dj, 0), min(d + dj, ny)
            self._stale = (a, b, c, d) if a < b and c < d else None
        if (a0, a1, b0, b1) != (0, nx_old, 0, ny_old):
            # the field near the cut saw occupied cells that are gone: recompute it there
            self._stale = (0, nx, 0, ny)
            self.surface_dirty[:] = True
        self._i0, self._j0 = i0, j0
        self._pack()

    def update(
        self,
        pose: Pose,
        ranges: np.ndarray,
        bearings: np.ndarray,
        range_max: float,
        static: np.ndarray | None = None,
        weak: tuple[float, float, float] | None = None,
    ) -> None:
        """Integrates one scan taken at ``pose``.

        Args:
            pose: the laser's pose in the map frame (the localizer's estimate).
            ranges: float64[n], m; a reading at or above ``range_max`` (+inf too) is a
                no-return (it clears, weakly); NaN, -inf or one at most 0 is invalid (neither
                clears nor marks: ``grounding.scan``).
            bearings: float64[n], rad about the heading.
            range_max: readings at or above it are no-returns, m.
            static: bool[n], False for readings classified dynamic; all static when None.
            weak: (ux, uy, var): the pose is known less well along the unit direction (ux, uy)
                by the variance var, m^2 (the localizer's drift along its weak direction); the
                endpoints are weighted by it (``GridConfig.pinned_sigma``). None: pinned.
        """
        ranges = np.ascontiguousarray(ranges, dtype=np.float64)
        bearings = np.ascontiguousarray(bearings, dtype=np.float64)
        if ranges.shape != bearings.shape or ranges.ndim != 1:
            raise PerceptionError(
                "ranges and bearings must be 1-D of the same length, actual shapes: "
                f"{ranges.shape}, {bearings.shape}"
            )
        if static is None:
            static = np.ones(ranges.shape, dtype=np.bool_)
        else:
            static = np.ascontiguousarray(static, dtype=np.bool_)
            if static.shape != ranges.shape:
                raise PerceptionError(
                    f"static must have one flag per beam ({ranges.size}), actual shape: "
                    f"{static.shape}"
                )
        x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(th)):
            raise PerceptionError(f"pose must be finite, actual value: {tuple(pose)}")
        range_max = float(range_max)
        ux, uy, var = (0.0, 0.0, 0.0) if weak is None else map(float, weak)
        if not (math.isfinite(ux) and math.isfinite(uy) and var >= 0 and math.isfinite(var)):
            raise PerceptionError(f"weak must be finite with var >= 0, actual value: {weak}")
        for observer in self.observers:
            observer.before_update(pose, ranges, bearings, range_max, static)
        # one compiled call: grow first when the scan reaches outside (``beams_box``), then
        # integrate (``integrate_scan``) and apply the flips to the field (``apply_flips``)
        stamp = self.n_updates + 1
        grow = self.config.extent is None
        for _ in range(2):
            nflip = update_cells(
                self._packed, self._field, self._extent_a, self._max_dist, self._rules_a,
                x, y, th, ranges, bearings, range_max, static, ux, uy, var, stamp, self._flips,
                grow, self._reach_box, self._box,
            )  # fmt: skip
            if nflip >= 0:
                break
            self._ensure(*self._reach_box.tolist())
            grow = False
        self.n_updates = stamp
        self._flipped_to_stale(nflip)

    def clear_footprint(self, x: float, y: float, radius: float) -> None:
        """The robot's body stands at (x, y), m: the cells whose centres lie within ``radius``
        (m) are free (``grounding.map.footprint``), but those a reading of the last update ended in."""
        if not radius > 0.0:
            return
        nflip = footprint_cells(
            self._packed, self._field, self._max_dist, self._rules_a, float(x), float(y),
            float(radius), self.n_updates, self._flips, self._box,
        )  # fmt: skip
        self._flipped_to_stale(nflip)

    def _flipped_to_stale(self, nflip: int) -> None:
        """After a compiled update's ``nflip`` flips (the field lowered already): the box of the
        cells it freed (``_box``) joins the field's stale box; more flips than ``_flips`` holds
        make the whole field stale and every patch dirty."""
        if nflip > self._flips.shape[0]:
            self._stale = (0, self.log_odds.shape[0], 0, self.log_odds.shape[1])
            self.surface_dirty[:] = True
        elif nflip and self._box[1] > 0:
            self._freed.append(self._flips[:nflip].copy())

    def _apply_flips(self, flips: np.ndarray) -> None:
        c = self.config
        i0, i1, j0, j1 = apply_flips(
            self._field,
            self.log_odds,
            flips,
            np.float32(c.occupied_threshold),
            float(c.resolution),
            float(c.field_max_dist),
        )  # fmt: skip (the threshold in float32, as numpy compares the float32 log-odds)
        if i1 > 0:
            self._freed.append(flips)

    # -- the likelihood field ----------------------------------------------------------------

    def likelihood_field(self) -> np.ndarray:
        """The distance from each cell's centre to the nearest occupied cell's, truncated, m.

        float32 (nx, ny), indexed like ``log_odds``; at most ``field_max_dist``. Cells that
        become occupied lower it at once (exactly, in ``update``); cells that stop being
        occupied are recomputed here, by a distance transform over the box they touch.
        """
        if self._stale is not None:
            self._refresh(*self._stale)
            self._stale = None
            self._freed.clear()
        elif self._freed:
            # only near the cells freed (a distance transform over their box costs the box,
            # which a long-range laser's scattered flips make large)
            freed = np.concatenate(self._freed) if len(self._freed) > 1 else self._freed[0]
            self._freed.clear()
            c = self.config
            refresh_freed(
                self._field,
                self.log_odds,
                freed,
                np.float32(c.occupied_threshold),
                self._offsets[0],
                self._offsets[1],
                float(c.resolution),
                float(c.field_max_dist),
            )  # fmt: skip (the threshold in float32, as numpy compares the float32 log-odds)
        return self._field

    def _refresh(self, i0: int, i1: int, j0: int, j1: int) -> None:
        res, dmax = self.config.resolution, self.config.field_max_dist
        rad = int(math.ceil(dmax / res))
        nx, ny = self._field.shape
        # the field in the box dilated by rad depends only on cells within 2 rad of the box
        oi0, oi1 = max(0, i0 - 2 * rad), min(nx, i1 + 2 * rad)
        oj0, oj1 = max(0, j0 - 2 * rad), min(ny, j1 + 2 * rad)
        fi0, fi1 = max(0, i0 - rad), min(nx, i1 + rad)
        fj0, fj1 = max(0, j0 - rad), min(ny, j1 + rad)
        occ = self.log_odds[oi0:oi1, oj0:oj1] > self.config.occupied_threshold
        if occ.any():
            dist = ndimage.distance_transform_edt(~occ, sampling=res)
        else:
            dist = np.full(occ.shape, dmax)
        self._field[fi0:fi1, fj0:fj1] = np.minimum(
            dist[fi0 - oi0 : fi1 - oi0, fj0 - oj0 : fj1 - oj0], dmax
        )
