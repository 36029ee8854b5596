"""The occupancy grid's settings: how the map is built and updated (``GridConfig``).

Its own module, below the grid (``grounding.map.occupancy``) and the integration kernels
(``grounding.map.integration``), which both read it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from kb.errors import ConfigurationError

__all__ = ["GridConfig"]


@dataclass(frozen=True)
class GridConfig:
    """How the occupancy grid is built and updated.

    Args:
        resolution: cell side, m.
        l_occ: log-odds added to a static endpoint's cell.
        l_free: log-odds added to each cell a beam crosses (negative).
        l_min: lower clamp of the log-odds (keeps a cleared cell able to fill again).
        l_max: upper clamp of the log-odds.
        occupied_threshold: a cell is occupied when its log-odds exceeds this.
        clear_threshold: a cell is marked ever-clear when its log-odds falls below this
            (the paper's "believed clear with high confidence"; -3 is p < 0.05).
        max_reflection: a cell is marked ever-clear only while at most this share of the beams
            that recently observed it ended in it (see ``reflection_memory``). The log-odds
            treat a cell as wholly full or empty, but a chair leg (2 cm) fills a fraction of a
            5 cm cell: the beams passing beside it drive its log-odds down although it keeps
            reflecting, and once ever-clear its readings would be dynamic, never again integrated
            as hits. A cell of free space reflects nothing. 1 turns the test off.
        reflection_memory: the reflection counts forget with factor ``1 - 1 / reflection_memory``
            per observation of the cell (about that many recent beams count), so the cells of an
            object taken away do become ever-clear once enough beams have crossed them.
        min_spread: a cell farther than ``dense_range`` from the laser is marked ever-clear only
            once beams crossed it along two lines at least this far apart in direction, rad:
            there the beams lie far apart (7 cm at 4 m for 1-degree beams), and a leg between
            two of them, or a face seen edge-on, may hide in a cell they cross.
            0 turns it off.
        dense_spacing: m; within ``dense_range``, the range at which the laser's neighbouring
            beams lie this far apart (``dense_range``: this over the angle between them), one
            line suffices (so a robot standing still sees the space around it clear): there no
            chair leg (4 cm) hides between two beams. The default, 3.93 cm, is where 1-degree
            beams lie at 2.25 m (the range measured before it was derived from the laser). At
            4 m a leg 3.2 m from a robot standing still at the start hid so, its cells turned
            ever-clear and, seen from 0.7 m later on, it became a tracker (``clutter``, seed 1).
        sweep_bins: ... or, beyond ``dense_range``, once passing beams crossed each of this many
            strips across the cell (perpendicular offset from its centre; at most 30, 0 turns
            it off): a robot that turns sweeps its beams across the far floor, and a thin leg
            stops the beams of its strip, so its cell is never swept.
        hit_margin: a static beam clears its ray up to this far short of its endpoint, m,
            plus ``grazing_cells * resolution / sin(incidence)`` (at most ``max_margin``), where
            the incidence is the angle between the beam and the surface through its
            neighbours' endpoints: a shallow beam would otherwise erase the surface it hits.
        grazing_cells: see ``hit_margin``.
        max_margin: see ``hit_margin``, m.
        dynamic_margin: a dynamic beam clears its ray up to this far short of its endpoint, m.
        no_return_range: a no-return clears its ray up to this, m (0 turns it off).
        no_return_margin: ... but no nearer than this to ``range_max``, m (a wall just within
            range reads a no-return now and then).
        l_free_no_return: log-odds added to each cell a no-return crosses (negative, weaker
            than ``l_free``: a no-return is also what a dropout or a black surface gives).
        vacated_reflection: a cell once held occupied is stamped vacated when its log-odds
            fall below ``clear_threshold`` while no cell of its 3 x 3 recently reflected more
            than this share of its beams (a thin leg keeps reflecting; the place a pushed box
            left does not); see ``OccupancyGrid.vacated``.
        vacated_after: ... and only when it was held occupied for at least this many updates
            before (an object that stood there; not a cell a pose error filled a moment). 60,
            not 50: with the corridor's localization rules, 50 let loop5's pose errors vacate
            cells (1.2 % of its readings dynamic; 0.21 % from 55 up).
        footprint_margin: the robot's body clears the cells under it (``grounding.map.footprint``):
            those whose centres lie within its radius (``LocalizerConfig.body_radius``) less
            this, m (a cell's half diagonal, 3.5 cm, and 4.5 cm of pose error: a wall the robot
            touches keeps its cells), ...
        footprint_sigmas: ... and less this many times the pose estimate's position deviation
            (the footprint shrinks where the pose is uncertain; a margin of at least the body's
            radius turns footprint clearing off).
        initial_size: (width, height) of the first grid, m, centred on ``center``.
        grow_margin: extra room added around what a scan needs when the grid grows, m.
        extent: a fixed (xmin, xmax, ymin, ymax), m; growth is off when set.
        max_cells: the grid never holds more than this many cells. Where growing would pass
            it, the grid *rolls*: it becomes the largest square within it (158 m at 5 cm, 0.66
            GB) centred on the scan, keeping what it knew there and dropping the cells beyond
            (as a ROS costmap's rolling window; ``OccupancyGrid.rolls`` and ``dropped_cells``
            count it, and ``ontogeny perceive`` says so). A first grid larger is an error.
        field_max_dist: the likelihood field is the distance to the nearest occupied cell,
            truncated at this, m.
        max_count: a cell's endpoint moments are halved when their count reaches this, so
            the surface's position follows recent evidence.
        planar: a cell's surface patch is a line (with a normal, for point-to-line matching)
            when its endpoints' smaller spread is below this share of the larger.
        pinned_sigma: the spread of a pose estimate the scan pins, m. A static endpoint counts
            in its cell's moments with weight ``pinned_sigma^2 / (pinned_sigma^2 + var (n .
            u)^2)`` when the scan was taken at a pose known less well along ``u`` by ``var``
            (``OccupancyGrid.update``'s ``weak``; ``n`` the surface's normal): the patch is then
            the inverse-variance mean of where its endpoints were seen from. In a corridor an
            end wall seen again while odometry has drifted along it would otherwise be mapped
            anew where the drifted estimate puts it, and the map follows the drift.
    """

    resolution: float = 0.05
    l_occ: float = 0.85
    l_free: float = -0.4
    l_min: float = -4.0
    l_max: float = 4.0
    occupied_threshold: float = 0.0
    clear_threshold: float = -3.0
    max_reflection: float = 0.05
    reflection_memory: float = 20.0
    min_spread: float = 0.1
    dense_spacing: float = 2.25 * math.pi / 180.0
    sweep_bins: int = 4
    hit_margin: float = 0.05
    grazing_cells: float = 1.5
    max_margin: float = 1.0
    dynamic_margin: float = 0.1
    no_return_range: float = 7.0
    no_return_margin: float = 0.5
    l_free_no_return: float = -0.2
    vacated_reflection: float = 0.25
    vacated_after: int = 60
    footprint_margin: float = 0.08
    footprint_sigmas: float = 2.0
    initial_size: tuple[float, float] = (16.0, 16.0)
    grow_margin: float = 4.0
    extent: tuple[float, float, float, float] | None = None
    max_cells: int = 10_000_000
    field_max_dist: float = 0.5
    max_count: float = 256.0
    planar: float = 0.2
    pinned_sigma: float = 0.01

    def __post_init__(self) -> None:
        if not (self.resolution > 0 and math.isfinite(self.resolution)):
            raise ConfigurationError(
                f"resolution must be positive, actual value: {self.resolution}"
            )
        if not self.l_occ > 0:
            raise ConfigurationError(f"l_occ must be positive, actual value: {self.l_occ}")
        if not self.l_free < 0:
            raise ConfigurationError(f"l_free must be negative, actual value: {self.l_free}")
        if not self.l_min < self.clear_threshold < self.occupied_threshold < self.l_max:
            raise ConfigurationError(
                "the log-odds levels must satisfy l_min < clear_threshold < occupied_threshold "
                f"< l_max, actual values: {self.l_min}, {self.clear_threshold}, "
                f"{self.occupied_threshold}, {self.l_max}"
            )
        if not 0.0 <= self.max_reflection <= 1.0:
            raise ConfigurationError(
                f"max_reflection must be in [0, 1], actual value: {self.max_reflection}"
            )
        if not 0.0 <= self.vacated_reflection <= 1.0:
            raise ConfigurationError(
                f"vacated_reflection must be in [0, 1], actual value: {self.vacated_reflection}"
            )
        if not self.reflection_memory >= 1.0:
            raise ConfigurationError(
                f"reflection_memory must be >= 1, actual value: {self.reflection_memory}"
            )
        if not (self.dense_spacing >= 0 and math.isfinite(self.dense_spacing)):
            raise ConfigurationError(
                f"dense_spacing must be >= 0 and finite, actual value: {self.dense_spacing}"
            )
        if not 0 <= self.sweep_bins <= 30:
            raise ConfigurationError(
                f"sweep_bins must be in [0, 30], actual value: {self.sweep_bins}"
            )
        if self.hit_margin < 0 or self.dynamic_margin < 0:
            raise ConfigurationError(
                "hit_margin and dynamic_margin must be >= 0, actual values: "
                f"{self.hit_margin}, {self.dynamic_margin}"
            )
        if not (self.no_return_range >= 0 and self.no_return_margin >= 0):
            raise ConfigurationError(
                "no_return_range and no_return_margin must be >= 0, actual values: "
                f"{self.no_return_range}, {self.no_return_margin}"
            )
        if not self.l_free_no_return < 0:
            raise ConfigurationError(
                f"l_free_no_return must be negative, actual value: {self.l_free_no_return}"
            )
        if not (self.footprint_margin >= 0 and self.footprint_sigmas >= 0):
            raise ConfigurationError(
                "footprint_margin and footprint_sigmas must be >= 0, actual values: "
                f"{self.footprint_margin}, {self.footprint_sigmas}"
            )
        if not (self.pinned_sigma > 0 and math.isfinite(self.pinned_sigma)):
            raise ConfigurationError(
                f"pinned_sigma must be positive, actual value: {self.pinned_sigma}"
            )
        if self.field_max_dist <= 0:
            raise ConfigurationError(
                f"field_max_dist must be positive, actual value: {self.field_max_dist}"
            )
        if self.extent is not None:
            xmin, xmax, ymin, ymax = self.extent
            if not (xmax > xmin and ymax > ymin):
                raise ConfigurationError(
                    f"extent must be (xmin, xmax, ymin, ymax) with xmax > xmin and ymax > ymin, "
                    f"actual value: {self.extent}"
                )

    def dense_range(self, increment: float) -> float:
        """The range within which beams ``increment`` rad apart lie at most ``dense_spacing``
        apart, m (0 for a laser of one beam, ``increment`` 0: no neighbour to lie between)."""
        increment = abs(float(increment))
        return self.dense_spacing / increment if increment > 0 else 0.0
