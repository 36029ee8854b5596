"""What the perceiver's parts may ask of the static map: the ``StaticMap`` protocol and its views.

Numba kernels take the map through these named views (``ClearView``, ``FieldView``, ``SurfaceView``) instead of long
positional lists of its arrays, so a swapped argument cannot go unnoticed; the map builds them.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np


class ClearView(NamedTuple):
    """The map's ever-clear mark and occupancy, for the compiled test of dynamic readings.

    Args:
        ever_clear: bool (nx, ny), the cells ever believed clear.
        log_odds: float32 (nx, ny), the occupancy log-odds.
        occ_thr: a cell is occupied when its log-odds exceeds this.
        xmin: x of the lower-left corner of cell (0, 0), m.
        ymin: y of that corner, m.
        res: the cell side, m.
    """

    ever_clear: np.ndarray
    log_odds: np.ndarray
    occ_thr: float
    xmin: float
    ymin: float
    res: float


class FieldView(NamedTuple):
    """The map's likelihood field, for the field matchers.

    Args:
        field: float32 (nx, ny), each cell centre's distance to the nearest occupied cell, m.
        xmin: x of the lower-left corner of cell (0, 0), m.
        ymin: y of that corner, m.
        res: the cell side, m.
        dmax: the field's truncation distance, m.
    """

    field: np.ndarray
    xmin: float
    ymin: float
    res: float
    dmax: float


class SurfaceView(NamedTuple):
    """The map's sub-cell surface patches (``grounding.map.surfaces``), for point-to-line matching.

    Args:
        log_odds: float32 (nx, ny), the occupancy log-odds.
        moments: float32 (nx, ny, 7), each cell's static endpoint moments (``grounding.map.surfaces``).
        surfaces: float32 (nx, ny, 5), the cached patches (refitted lazily): mean u, mean v,
            normal x, normal y, spread (``grounding.map.surfaces.patch_spread``).
        dirty: bool (nx, ny), the patches to refit before use.
        occ_thr: a cell is occupied when its log-odds exceeds this.
        planar: a patch is a line when its endpoints' smaller spread is below this share.
        xmin: x of the lower-left corner of cell (0, 0), m.
        ymin: y of that corner, m.
        res: the cell side, m.
        pinned_var: the variance of a pose estimate the scan pins, m^2
            (``GridConfig.pinned_sigma`` squared): a patch mapped from poses that drifted by
            ``spread`` counts ``pinned_var / (pinned_var + spread)`` in the match.
    """

    log_odds: np.ndarray
    moments: np.ndarray
    surfaces: np.ndarray
    dirty: np.ndarray
    occ_thr: float
    planar: float
    xmin: float
    ymin: float
    res: float
    pinned_var: float = 1e-4


class StaticMap(Protocol):
    """What perception needs of the static map (``grounding.map.occupancy.OccupancyGrid`` provides it).

    Snapshots ask the two point queries (or, when the map has it, ``clear_view`` for one compiled
    pass); the localizer's matchers (``grounding.localization.matching``) and ``predict_scan`` ask for the field
    and surface views.
    """

    def ever_clear_at(self, xy: np.ndarray) -> np.ndarray: ...

    def occupied_at(self, xy: np.ndarray) -> np.ndarray: ...

    def field_view(self) -> FieldView: ...

    def surface_view(self) -> SurfaceView: ...
