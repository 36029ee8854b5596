"""Navigation: A* over the map's free space inflated by the robot's radius, and a driver that follows the path.

The free space is the occupancy grid's (``grounding.map.occupancy.OccupancyGrid``), pooled to coarser
cells, with every occupied cell and every object to avoid grown by the robot's radius and a
clearance; cells never observed count as free (the laser has seen most of a room by then),
anything off the map as blocked. The path is networkx's A* over the 8-connected free cells,
shortened by line of sight. ``PathFollower`` drives it with the learned turn and drive actions'
control laws: turn in place towards the next waypoint, drive when facing it (adding the turn law,
scaled, to stay on the line), and at the end turn to the goal heading.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import networkx as nx
import numpy as np
from scipy import ndimage

from kb.ontology import Action, Behaviour, Point
from sim.sensors import MotorCommand, Pose, wrap_angle

ROBOT_RADIUS = 0.2
"""m: the Magellan Pro-like disc (DESIGN.md)."""
CLEARANCE = 0.05
"""m kept between the robot and anything, beyond touching."""
CELL = 0.1
"""m: the side of a navigation cell (two map cells)."""
SNAP = 0.5
"""m: a start or goal in blocked space is moved to the nearest free cell this near."""


@dataclass(frozen=True)
class FreeSpace:
    """Where the robot's centre may go: a boolean grid of navigation cells.

    Args:
        free: bool (nx, ny), True where the robot's centre may be.
        origin: (xmin, ymin) of cell (0, 0), m.
        cell: the side of a cell, m.
    """

    free: np.ndarray
    origin: tuple[float, float]
    cell: float = CELL

    @classmethod
    def from_grid(
        cls,
        grid: object,
        *,
        avoid: Iterable[tuple[Point, float]] = (),
        robot_radius: float = ROBOT_RADIUS,
        clearance: float = CLEARANCE,
        cell: float = CELL,
    ) -> FreeSpace:
        """Free space of an occupancy grid (``occupied()``, ``origin``, ``resolution``).

        Args:
            grid: the map.
            avoid: circles (centre, radius) to keep clear of as well (objects, m).
            robot_radius: grown around every obstacle, m.
            clearance: kept beyond touching, m.
            cell: the navigation cell's side, a whole multiple of the map's resolution, m.
        """
        occupied = np.asarray(grid.occupied(), dtype=bool)  # type: ignore[attr-defined]
        res = float(grid.resolution)  # type: ignore[attr-defined]
        k = max(1, round(cell / res))
        nx_, ny_ = occupied.shape
        px, py = -nx_ % k, -ny_ % k
        padded = np.pad(occupied, ((0, px), (0, py)))
        pooled = padded.reshape(padded.shape[0] // k, k, padded.shape[1] // k, k).any(axis=(1, 3))
        return cls.from_occupied(
            pooled, grid.origin, k * res, avoid=avoid, robot_radius=robot_radius,  # type: ignore[attr-defined]
            clearance=clearance,
        )  # fmt: skip

    @classmethod
    def from_occupied(
        cls,
        occupied: np.ndarray,
        origin: tuple[float, float],
        cell: float,
        *,
        avoid: Iterable[tuple[Point, float]] = (),
        robot_radius: float = ROBOT_RADIUS,
        clearance: float = CLEARANCE,
    ) -> FreeSpace:
        """Free space from a boolean occupancy of navigation cells (a hand-drawn map in tests)."""
        occupied = np.asarray(occupied, dtype=bool)
        # Distance from each cell centre to the nearest occupied cell's edge, roughly.
        dist = ndimage.distance_transform_edt(~occupied) * cell - cell / 2
        free = dist > robot_radius + clearance
        centres = _centres(occupied.shape, origin, cell)
        for (cx, cy), r in avoid:
            near = (
                np.hypot(centres[..., 0] - cx, centres[..., 1] - cy) <= r + robot_radius + clearance
            )
            free &= ~near
        return cls(free, (float(origin[0]), float(origin[1])), float(cell))

    def cell_of(self, xy: Point) -> tuple[int, int]:
        return (
            math.floor((xy[0] - self.origin[0]) / self.cell),
            math.floor((xy[1] - self.origin[1]) / self.cell),
        )

    def centre(self, ij: tuple[int, int]) -> Point:
        return (
            self.origin[0] + (ij[0] + 0.5) * self.cell,
            self.origin[1] + (ij[1] + 0.5) * self.cell,
        )

    def is_free(self, xy: Point) -> bool:
        i, j = self.cell_of(xy)
        nx_, ny_ = self.free.shape
        return 0 <= i < nx_ and 0 <= j < ny_ and bool(self.free[i, j])

    def snap(self, xy: Point, within: float = SNAP) -> tuple[int, int] | None:
        """The free cell nearest ``xy`` within ``within`` m, None when there is none."""
        if self.is_free(xy):
            return self.cell_of(xy)
        i, j = self.cell_of(xy)
        reach = math.ceil(within / self.cell)
        nx_, ny_ = self.free.shape
        best, best_d = None, math.inf
        for a in range(max(0, i - reach), min(nx_, i + reach + 1)):
            for b in range(max(0, j - reach), min(ny_, j + reach + 1)):
                if self.free[a, b]:
                    d = math.dist(self.centre((a, b)), xy)
                    if d < best_d and d <= within:
                        best, best_d = (a, b), d
        return best

    def line_free(self, a: Point, b: Point) -> bool:
        """Whether the segment a-b stays in free space (sampled at a quarter cell)."""
        n = max(2, math.ceil(math.dist(a, b) / (self.cell / 4)) + 1)
        return all(
            self.is_free((a[0] + (b[0] - a[0]) * s, a[1] + (b[1] - a[1]) * s))
            for s in np.linspace(0.0, 1.0, n)
        )


def _centres(shape: tuple[int, ...], origin: tuple[float, float], cell: float) -> np.ndarray:
    i, j = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
    return np.stack((origin[0] + (i + 0.5) * cell, origin[1] + (j + 0.5) * cell), axis=-1)


@dataclass(frozen=True)
class Path:
    """A way through free space: waypoints from the start to the goal, and its length, m."""

    waypoints: tuple[Point, ...]
    length: float


def find_path(space: FreeSpace, start: Point, goal: Point) -> Path | None:
    """The shortest 8-connected path from ``start`` to ``goal`` (A*), shortened by line of sight.

    A start or goal in blocked space (the robot against a wall or an object) is snapped to the
    nearest free cell within ``SNAP``. None when the goal cannot be reached.
    """
    s, g = space.snap(start), space.snap(goal)
    if s is None or g is None:
        return None
    graph = _graph(space)
    if s not in graph or g not in graph:
        return None
    try:
        cells = nx.astar_path(graph, s, g, heuristic=_octile, weight="weight")
    except nx.NetworkXNoPath:
        return None
    points = [start, *(space.centre(c) for c in cells[1:-1]), goal]
    points = _shortcut(space, points)
    length = sum(math.dist(a, b) for a, b in zip(points, points[1:], strict=False))
    return Path(tuple(points), length)


def _octile(a: tuple[int, int], b: tuple[int, int]) -> float:
    dx, dy = abs(a[0] - b[0]), abs(a[1] - b[1])
    return max(dx, dy) + (math.sqrt(2) - 1) * min(dx, dy)


def _graph(space: FreeSpace) -> nx.Graph:
    """The 8-connected graph of free cells; a diagonal step needs both side cells free too."""
    free = space.free
    nx_, ny_ = free.shape
    graph = nx.Graph()
    ii, jj = np.nonzero(free)
    cells = list(zip(ii.tolist(), jj.tolist(), strict=True))
    graph.add_nodes_from(cells)
    diagonal = math.sqrt(2)
    edges = []
    for i, j in cells:
        for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
            a, b = i + di, j + dj
            if not (0 <= a < nx_ and 0 <= b < ny_ and free[a, b]):
                continue
            if di and dj:
                if not (free[a, j] and free[i, b]):
                    continue
                edges.append(((i, j), (a, b), diagonal))
            else:
                edges.append(((i, j), (a, b), 1.0))
    graph.add_weighted_edges_from(edges)
    return graph


def _shortcut(space: FreeSpace, points: list[Point]) -> list[Point]:
    if len(points) <= 2:
        return points
    out = [points[0]]
    i = 0
    while i < len(points) - 1:
        j = len(points) - 1
        while j > i + 1 and not space.line_free(points[i], points[j]):
            j -= 1
        out.append(points[j])
        i = j
    return out


FRONTIER_CELLS = 6
"""Map cells a frontier must span to be worth a look (a gap of 0.3 m at the map's 5 cm)."""
HIDING_CELLS = 36
"""Map cells of floor never observed that could hide an object (0.3 m x 0.3 m at 5 cm): a
smaller hole in the map is not worth a look."""


@dataclass(frozen=True)
class Frontier:
    """Where seen free floor meets floor never observed: its middle, its size, and the direction
    from it into the unknown (rad)."""

    centre: Point
    cells: int
    towards: float


def frontiers(grid: object, min_cells: int = FRONTIER_CELLS) -> list[Frontier]:
    """The map's frontiers: cells seen free (log-odds below zero, not occupied) beside floor
    never observed (log-odds zero, never believed clear, in a region of at least
    ``HIDING_CELLS``), grouped 8-connected (scipy's ``ndimage.label``), the groups of at least
    ``min_cells`` cells, largest first."""
    log_odds = np.asarray(grid.log_odds)  # type: ignore[attr-defined]
    occupied = np.asarray(grid.occupied(), dtype=bool)  # type: ignore[attr-defined]
    unknown = (log_odds == 0.0) & ~np.asarray(grid.ever_clear, dtype=bool)  # type: ignore[attr-defined]
    holes, count = ndimage.label(unknown)
    sizes = ndimage.sum(unknown, holes, index=np.arange(1, count + 1))
    unknown = np.isin(holes, 1 + np.flatnonzero(sizes >= HIDING_CELLS))
    seen_free = (log_odds < 0.0) & ~occupied
    # Cells beside an occupied cell are the walls' own margins, not a way into the unknown.
    near_wall = ndimage.binary_dilation(occupied, iterations=2)
    edge = seen_free & ndimage.binary_dilation(unknown) & ~near_wall
    labels, n = ndimage.label(edge, structure=np.ones((3, 3), dtype=bool))
    out = []
    res = float(grid.resolution)  # type: ignore[attr-defined]
    ox, oy = grid.origin  # type: ignore[attr-defined]
    for k in range(1, n + 1):
        ii, jj = np.nonzero(labels == k)
        if len(ii) < min_cells:
            continue
        cx, cy = ox + (ii.mean() + 0.5) * res, oy + (jj.mean() + 0.5) * res
        ui, uj = np.nonzero(
            unknown[max(0, ii.min() - 2) : ii.max() + 3, max(0, jj.min() - 2) : jj.max() + 3]
        )
        ux = ox + (ui.mean() + max(0, ii.min() - 2) + 0.5) * res if len(ui) else cx
        uy = oy + (uj.mean() + max(0, jj.min() - 2) + 0.5) * res if len(uj) else cy
        out.append(Frontier((float(cx), float(cy)), int(len(ii)), math.atan2(uy - cy, ux - cx)))
    return sorted(out, key=lambda f: -f.cells)


@dataclass(frozen=True)
class Laws:
    """The learned control laws navigation drives with: a turn in place and a forward drive.

    Args:
        turn: rad/s of the strongest turn-in-place law (its sign is irrelevant: mirrors exist).
        turn_epsilon: rad: the turn action's epsilon, the scale of s(g) when turning.
        drive: m/s of the forward law.
        drive_epsilon: m: the drive action's epsilon, the scale of s(g) when driving.
        back: m/s (< 0) of a backward law, 0 when none was learned.
        turn_action, drive_action: the actions the laws come from (for the trace).
    """

    turn: float
    turn_epsilon: float
    drive: float
    drive_epsilon: float
    back: float = 0.0
    turn_action: Action | None = None
    drive_action: Action | None = None

    @classmethod
    def from_actions(cls, actions: Sequence[Action]) -> Laws | None:
        """The laws among ``actions``: angle up/down by turning in place, dist down by driving;
        None when either is missing (the robot cannot navigate with what it learned)."""
        turns = [
            a for a in actions
            if a.description.percept == "angle" and a.description.behaviour in (Behaviour.UP, Behaviour.DOWN)
            and a.control_law.drive == 0.0 and a.control_law.turn != 0.0
        ]  # fmt: skip
        drives = [
            a for a in actions
            if a.description.percept == "dist" and a.description.behaviour is Behaviour.DOWN
            and a.control_law.drive > 0.0
        ]  # fmt: skip
        backs = [
            a for a in actions
            if a.description.percept == "dist" and a.description.behaviour is Behaviour.UP
            and a.control_law.drive < 0.0
        ]  # fmt: skip
        if not turns or not drives:
            return None
        t = max(turns, key=lambda a: (a.utility, abs(a.control_law.turn)))
        d = max(drives, key=lambda a: (a.utility, a.control_law.drive))
        back = max(backs, key=lambda a: a.utility).control_law.drive if backs else 0.0
        # angle's epsilon is in beam-index degrees per hold: the heading's change, in radians.
        return cls(abs(t.control_law.turn), math.radians(t.description.epsilon), d.control_law.drive,
                   d.description.epsilon, back, t, d)  # fmt: skip


TURN_FIRST = 0.35
"""rad: beyond this heading error the follower turns in place before driving."""
REVERSE_WITHIN = 0.6
"""m: a waypoint behind the robot and this near is reached backwards."""
REACHED = 0.08
"""m: a waypoint this near is reached."""
FINAL_HEADING = 0.03
"""rad: the final heading is reached within this."""


@dataclass
class PathFollower:
    """A driver along a path to a pose: turn towards each waypoint, drive, then turn to the heading.

    ``command(pose)`` returns the next command; ``done`` tells when the pose is reached.
    ``arrive`` is the epsilon of Eq 21's scaling on the way into the last waypoint (default the
    drive action's): a staging point that only its done band must hold (a standoff the robot
    docks from) is driven into at full output until this near the band.
    """

    waypoints: Sequence[Point]
    heading: float | None
    laws: Laws
    index: int = 1
    done: bool = False
    driven: float = field(default=0.0)
    arrive: float | None = None
    reach: float = REACHED / 2
    """m: the last waypoint is reached this near (a staging point on a push's line: nearer)."""
    turn_arrive: float | None = None
    """rad: the epsilon of Eq 21's scaling on the final turn (default the turn action's): at a
    staging point that docking steers from, the turn need not creep into its band."""

    def command(self, pose: Pose) -> MotorCommand:
        laws = self.laws
        while self.index < len(self.waypoints):
            wp = self.waypoints[self.index]
            last = self.index == len(self.waypoints) - 1
            if math.dist(wp, (pose.x, pose.y)) > (self.reach if last else REACHED):
                break
            self.index += 1
        if self.index >= len(self.waypoints):
            if self.heading is None:
                self.done = True
                return MotorCommand()
            error = wrap_angle(self.heading - pose.theta)
            if abs(error) <= FINAL_HEADING:
                self.done = True
                return MotorCommand()
            # Eq 21's scaling aims at the edge of the done band, not at its centre: short of the
            # band the robot would only creep.
            epsilon = laws.turn_epsilon if self.turn_arrive is None else self.turn_arrive
            scale = _s(max(0.0, abs(error) - FINAL_HEADING), epsilon)
            return MotorCommand(0.0, math.copysign(laws.turn * scale, error))
        wp = self.waypoints[self.index]
        dx, dy = wp[0] - pose.x, wp[1] - pose.y
        error = wrap_angle(math.atan2(dy, dx) - pose.theta)
        last = self.index == len(self.waypoints) - 1
        remaining = math.hypot(dx, dy)
        speed = laws.drive
        if laws.back < 0.0 and remaining <= REVERSE_WITHIN and abs(error) > math.pi / 2:
            # A waypoint a little behind: back up to it with the backward law, not turn twice.
            error = wrap_angle(error - math.pi)
            speed = laws.back
        turn = math.copysign(laws.turn * _s(error, laws.turn_epsilon), error)
        if abs(error) > TURN_FIRST:
            return MotorCommand(0.0, turn)
        epsilon = laws.drive_epsilon if self.arrive is None else self.arrive
        drive = speed * (_s(max(0.0, remaining - self.reach), epsilon) if last else 1.0)
        return MotorCommand(drive, turn)

    def to_go(self, pose: Pose) -> float:
        """m the robot still has to go: along the path from ``pose`` to its end, then the final
        turn as the arc its rim (``RIM``) sweeps."""
        if self.index >= len(self.waypoints):
            if self.heading is None:
                return 0.0
            return RIM * abs(wrap_angle(self.heading - pose.theta))
        rest = [(pose.x, pose.y), *self.waypoints[self.index :]]
        turn = 0.0 if self.heading is None else abs(wrap_angle(self.heading - pose.theta))
        return sum(math.dist(a, b) for a, b in zip(rest, rest[1:], strict=False)) + RIM * min(
            turn, math.pi
        )


RIM = 0.2
"""m: the robot's radius, the arc length its rim sweeps per radian of a turn in place."""
NAV_STALL = 10.0
"""s: a drive along a path that gets no ``NAV_PROGRESS`` nearer its end for this long is stuck
(turning to and fro or backing into an object the map does not hold): it ends at once, not at
the segment bound (60 s), so that a goal that cannot be met ends soon after it is known."""
NAV_PROGRESS = 0.03
"""m of ``PathFollower.to_go`` that counts as progress."""


@dataclass
class Progress:
    """Watches a ``PathFollower``: ``stuck(t, pose)`` is True once ``NAV_STALL`` s passed without
    ``NAV_PROGRESS`` m of progress (never with ``--ablate nav-stall``)."""

    follower: PathFollower
    best: float = math.inf
    since: float | None = None

    def stuck(self, t: float, pose: Pose) -> bool:
        from planner.ablation import off

        left = self.follower.to_go(pose)
        if self.since is None or left < self.best - NAV_PROGRESS:
            self.best, self.since = left, t
        return t - self.since >= NAV_STALL and not off("nav-stall")


S_MIN = 0.1
"""The least share of a law's output near its goal: below it the robot would only creep."""


def _s(remaining: float, epsilon: float) -> float:
    """Eq 21: s = min(1, |remaining| / epsilon), kept above ``S_MIN``."""
    if epsilon <= 0:
        return 1.0
    return max(S_MIN, min(1.0, abs(remaining) / epsilon))
