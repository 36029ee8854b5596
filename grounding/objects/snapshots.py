"""Snapshots: readings that violate the static map, clustered, each with its minimum enclosing circle.

A reading is *dynamic* when its endpoint falls where the map has been clear with high confidence
(the paper's "ever-clear" cells). A wall seen from a slightly wrong pose puts its endpoints in the
cell in front of it, which was ever clear; so a dynamic endpoint must also have no occupied cell
within ``margin_cells`` cells of it. Dynamic readings are then clustered in scan order (consecutive
dynamic beams whose endpoints are within a gap that widens with range, as beams spread), and
clusters whose points come within ``merge`` metres are joined (an object seen through a gap, or with
a beam lost). Each cluster is a ``kb.ontology.Snapshot``: its support (beam indices) and the
smallest circle enclosing its endpoints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from grounding.map.beam_model import BeamModelConfig, short_readings
from grounding.map.static_map import ClearView, StaticMap, SurfaceView
from grounding.objects.motion import (
    MotionConfig,
    RecentScans,
    _held,
    _moving,
    _receding,
    held_readings,
    receding_readings,
    through_readings,
)
from grounding.objects.through import _through
from kb.errors import ConfigurationError, PerceptionError
from kb.ontology import Snapshot
from sim.sensors import Pose


@dataclass(frozen=True)
class SnapshotConfig:
    """How dynamic readings are found and grouped.

    Args:
        gap: metres; consecutive dynamic endpoints closer than this belong to one cluster.
        gap_beams: the gap also grows with range: ``gap_beams * range * angle_increment`` (so
            that a missed beam on a far object does not split it).
        adjacent_gap: metres; the gap allowed between neighbouring beams (no beam between them):
            a face seen at a grazing angle spreads its readings far apart, and neighbouring
            beams that both hit something in once-clear space are likely one object.
        merge: metres; clusters whose closest points are within this are joined.
        margin_cells: an endpoint with an occupied cell within this many cells is static.
        cell: metres; the map's cell size, the step of the margin test.
        min_points: clusters with fewer readings are not snapshots.
        grazing_deg: a reading whose beam meets the surface through its neighbours' endpoints
            at less than this incidence (deg; 0 turns the test off) is *grazing* (a face seen
            edge-on: its readings spread along the beams, each consecutive pair further by
            nearly their spacing), and is dynamic only when every cell of the 3 x 3 around its
            cell has been seen (ever-clear, or crossed often enough that its log-odds fell to
            ``_UNSEEN``): a face never seen head-on was never mapped, the beams grazing
            past it cleared the floor in front of it, and a few millimetres of pose error put
            its readings on that floor (a pillar's face seen from 0.7 m; a box there from the
            start seen along its side).
        beam: the beam model's test (``grounding.map.beam_model``); with ``beam.on`` it
            replaces the ever-clear, margin and grazing test above: a reading is dynamic when
            it is much shorter than the map expects from wherever the pose's covariance says
            the robot may be.
    """

    gap: float = 0.1
    gap_beams: float = 2.5
    adjacent_gap: float = 0.25
    merge: float = 0.1
    margin_cells: int = 1
    cell: float = 0.05
    min_points: int = 1
    grazing_deg: float = 25.0
    beam: BeamModelConfig = BeamModelConfig()  # noqa: RUF009 (frozen, shared default is safe)

    def __post_init__(self) -> None:
        for name in ("gap", "merge", "cell"):
            value = getattr(self, name)
            if not value > 0:
                raise ConfigurationError(f"{name} must be positive, actual value: {value}")
        if self.margin_cells < 0:
            raise ConfigurationError(
                f"margin_cells must be >= 0, actual value: {self.margin_cells}"
            )
        if self.min_points < 1:
            raise ConfigurationError(f"min_points must be >= 1, actual value: {self.min_points}")
        if not 0.0 <= self.grazing_deg <= 90.0:
            raise ConfigurationError(
                f"grazing_deg must be in [0, 90], actual value: {self.grazing_deg}"
            )


def endpoints(pose: Pose, ranges: np.ndarray, bearings: np.ndarray) -> np.ndarray:
    """The readings' endpoints in the room frame, float64 (n, 2), m."""
    return _endpoints(
        float(pose[0]),
        float(pose[1]),
        float(pose[2]),
        np.ascontiguousarray(ranges, dtype=np.float64),
        np.ascontiguousarray(bearings, dtype=np.float64),
    )


@numba.njit(cache=True)
def _endpoints(
    x: float, y: float, theta: float, ranges: np.ndarray, bearings: np.ndarray
) -> np.ndarray:
    n = ranges.shape[0]
    out = np.empty((n, 2))
    for i in range(n):
        a = theta + bearings[i]
        out[i, 0] = x + ranges[i] * math.cos(a)
        out[i, 1] = y + ranges[i] * math.sin(a)
    return out


def dynamic_readings(
    points: np.ndarray,
    ranges: np.ndarray,
    range_max: float,
    grid: StaticMap,
    config: SnapshotConfig = SnapshotConfig(),  # noqa: B008 (frozen, shared default is safe)
) -> np.ndarray:
    """Which readings violate the static map: bool[n].

    A reading is dynamic when it returned (0 < range < range_max), its endpoint's cell is ever clear,
    and no cell within ``config.margin_cells`` of it is occupied; a grazing reading also needs
    no cell of its 3 x 3 never seen (``SnapshotConfig.grazing_deg``: on the compiled path, not
    ever-clear with log-odds above ``_UNSEEN``; through the two queries, not ever-clear). With a
    map that offers a ``clear_view`` (``grounding.map.occupancy.OccupancyGrid``) this runs in one
    compiled pass over the beams; any other map is asked through ``ever_clear_at`` and
    ``occupied_at``.
    """
    clear_view = getattr(grid, "clear_view", None)
    if clear_view is not None:
        return _dynamic(
            np.ascontiguousarray(points, dtype=np.float64),
            np.ascontiguousarray(ranges, dtype=np.float64),
            float(range_max),
            clear_view(),
            int(config.margin_cells),
            math.cos(math.radians(config.grazing_deg)) if config.grazing_deg > 0 else 2.0,
        )
    dynamic = (ranges > 0.0) & (ranges < range_max)
    candidates = np.flatnonzero(dynamic)
    if candidates.size:
        clear = grid.ever_clear_at(points[candidates])
        candidates = candidates[clear]
    if candidates.size and config.margin_cells:
        near = points[candidates]
        m = config.margin_cells
        blocked = np.zeros(candidates.size, dtype=bool)
        for dx in range(-m, m + 1):
            for dy in range(-m, m + 1):
                offset = np.array((dx * config.cell, dy * config.cell))
                blocked |= grid.occupied_at(near + offset)
        candidates = candidates[~blocked]
    if candidates.size and config.grazing_deg > 0:
        cos_max = math.cos(math.radians(config.grazing_deg))
        pts = np.ascontiguousarray(points, dtype=np.float64)
        rr = np.ascontiguousarray(ranges, dtype=np.float64)
        grazing = np.array(
            [_grazing(pts, rr, float(range_max), int(b), cos_max) for b in candidates]
        )
        if grazing.any():
            near = points[candidates[grazing]]
            c = config.cell
            unclear = np.zeros(len(near), dtype=bool)
            for dx in (-c, 0.0, c):
                for dy in (-c, 0.0, c):
                    unclear |= ~np.asarray(grid.ever_clear_at(near + (dx, dy)), dtype=bool)
            # (the protocol has no log-odds: every cell not ever-clear counts as never seen)
            keep = np.ones(candidates.size, dtype=bool)
            keep[np.flatnonzero(grazing)[unclear]] = False
            candidates = candidates[keep]
    out = np.zeros(ranges.shape[0], dtype=bool)
    out[candidates] = True
    return out


_UNSEEN = -1.0
"""Log-odds above which a cell that is not ever-clear counts as never seen, for the grazing test
(a pushed object's old face, seen clear many times since, does not: its beams crossed it)."""


@numba.njit(cache=True, inline="always")
def _grazing(points, ranges, range_max, b, cos_max):
    """Whether beam ``b`` meets its surface edge-on: each returned neighbour on the same surface
    (within 0.3 m) lies further along the beam by nearly their spacing (``|dr| > cos_max |dp|``,
    the spacing at least 2.5 cm, above the range noise), and it has one."""
    n = ranges.shape[0]
    found = False
    for q in (b - 1, b + 1):
        if q < 0 or q >= n or not (0.0 < ranges[q] < range_max):
            continue
        dp = math.hypot(points[q, 0] - points[b, 0], points[q, 1] - points[b, 1])
        if dp > 0.3:
            continue  # another surface
        if dp < 0.025 or abs(ranges[q] - ranges[b]) <= cos_max * dp:
            return False
        found = True
    return found


@numba.njit(cache=True)
def _dynamic(
    points: np.ndarray,
    ranges: np.ndarray,
    range_max: float,
    view: ClearView,
    margin: int,
    cos_max: float,
) -> np.ndarray:
    ever_clear = view.ever_clear
    log_odds = view.log_odds
    threshold = view.occ_thr
    xmin = view.xmin
    ymin = view.ymin
    res = view.res
    n = ranges.shape[0]
    nx, ny = ever_clear.shape
    out = np.zeros(n, dtype=np.bool_)
    for b in range(n):
        if not (0.0 < ranges[b] < range_max):
            continue
        i = int(math.floor((points[b, 0] - xmin) / res))
        j = int(math.floor((points[b, 1] - ymin) / res))
        if i < 0 or j < 0 or i >= nx or j >= ny or not ever_clear[i, j]:
            continue
        blocked = False
        for ii in range(max(0, i - margin), min(nx, i + margin + 1)):
            for jj in range(max(0, j - margin), min(ny, j + margin + 1)):
                if log_odds[ii, jj] > threshold:
                    blocked = True
        if not blocked and cos_max <= 1.0 and _grazing(points, ranges, range_max, b, cos_max):
            # a face seen edge-on may stand just beyond its cell: the floor must be clear round it
            for ii in range(i - 1, i + 2):
                for jj in range(j - 1, j + 2):
                    if ii < 0 or jj < 0 or ii >= nx or jj >= ny:
                        blocked = True
                    elif not ever_clear[ii, jj] and log_odds[ii, jj] > _UNSEEN:
                        blocked = True  # a cell the beams hardly ever crossed: never mapped
        out[b] = not blocked
    return out


@numba.njit(cache=True)
def _cluster(
    points: np.ndarray,
    ranges: np.ndarray,
    dynamic: np.ndarray,
    gap: float,
    spread: float,
    adjacent: float,
    merge: float,
) -> np.ndarray:
    n = points.shape[0]
    labels = np.full(n, -1, dtype=np.int64)
    count = 0
    prev = -1
    for i in range(n):
        if not dynamic[i]:
            continue
        if prev >= 0:
            limit = max(gap, spread * max(ranges[i], ranges[prev]))
            if i == prev + 1:
                limit = max(limit, adjacent)
            dx = points[i, 0] - points[prev, 0]
            dy = points[i, 1] - points[prev, 1]
            if dx * dx + dy * dy <= limit * limit:
                labels[i] = labels[prev]
                prev = i
                continue
        labels[i] = count
        count += 1
        prev = i
    if count < 2:
        return labels
    # Join clusters whose closest points are within `merge` (union-find over cluster labels).
    parent = np.arange(count)
    idx = np.flatnonzero(labels >= 0)
    m2 = merge * merge
    for a in range(idx.size):
        i = idx[a]
        for b in range(a + 1, idx.size):
            j = idx[b]
            if labels[i] == labels[j]:
                continue
            ri = labels[i]
            while parent[ri] != ri:
                ri = parent[ri]
            rj = labels[j]
            while parent[rj] != rj:
                rj = parent[rj]
            if ri == rj:
                continue
            dx = points[i, 0] - points[j, 0]
            dy = points[i, 1] - points[j, 1]
            if dx * dx + dy * dy <= m2:
                parent[max(ri, rj)] = min(ri, rj)
    # Relabel to roots, numbered in order of their first beam.
    root_label = np.full(count, -1, dtype=np.int64)
    next_label = 0
    for k in range(idx.size):
        i = idx[k]
        r = labels[i]
        while parent[r] != r:
            r = parent[r]
        if root_label[r] < 0:
            root_label[r] = next_label
            next_label += 1
        labels[i] = root_label[r]
    return labels


def cluster(
    points: np.ndarray,
    ranges: np.ndarray,
    dynamic: np.ndarray,
    config: SnapshotConfig = SnapshotConfig(),  # noqa: B008
    angle_increment: float = math.pi / 180,
) -> list[np.ndarray]:
    """Group the dynamic readings into clusters: a list of ascending beam-index arrays.

    Clusters are ordered by their first beam.
    """
    labels = _cluster(
        np.ascontiguousarray(points, dtype=np.float64),
        np.ascontiguousarray(ranges, dtype=np.float64),
        np.ascontiguousarray(dynamic, dtype=np.bool_),
        float(config.gap),
        float(config.gap_beams * angle_increment),
        float(config.adjacent_gap),
        float(config.merge),
    )
    k = int(labels.max()) + 1 if labels.size else 0
    return [np.flatnonzero(labels == c) for c in range(k)]


@numba.njit(cache=True)
def _circle2(ax: float, ay: float, bx: float, by: float) -> tuple[float, float, float]:
    cx = 0.5 * (ax + bx)
    cy = 0.5 * (ay + by)
    return cx, cy, math.hypot(ax - cx, ay - cy)


@numba.njit(cache=True)
def _circle3(
    ax: float, ay: float, bx: float, by: float, cx: float, cy: float
) -> tuple[float, float, float]:
    bxa = bx - ax
    bya = by - ay
    cxa = cx - ax
    cya = cy - ay
    d = 2.0 * (bxa * cya - bya * cxa)
    scale = max(bxa * bxa + bya * bya, cxa * cxa + cya * cya)
    if abs(d) <= 1e-12 * scale:
        # Collinear: the circle on the farthest pair encloses the third point.
        best = _circle2(ax, ay, bx, by)
        other = _circle2(ax, ay, cx, cy)
        if other[2] > best[2]:
            best = other
        other = _circle2(bx, by, cx, cy)
        if other[2] > best[2]:
            best = other
        return best
    b2 = bxa * bxa + bya * bya
    c2 = cxa * cxa + cya * cya
    ux = (cya * b2 - bya * c2) / d
    uy = (bxa * c2 - cxa * b2) / d
    return ax + ux, ay + uy, math.hypot(ux, uy)


@numba.njit(cache=True)
def _inside(x: float, y: float, cx: float, cy: float, r: float) -> bool:
    return math.hypot(x - cx, y - cy) <= r + 1e-9 + 1e-9 * r


@numba.njit(cache=True)
def _min_enclosing_circle(points: np.ndarray) -> tuple[float, float, float]:
    n = points.shape[0]
    # A fixed pseudo-random order keeps Welzl's expected linear time on scan-ordered arcs
    # (its worst case), and the result deterministic.
    order = np.arange(n)
    state = np.uint64(88172645463325252)
    for i in range(n - 1, 0, -1):
        state ^= state << np.uint64(13)
        state ^= state >> np.uint64(7)
        state ^= state << np.uint64(17)
        j = int(state % np.uint64(i + 1))
        order[i], order[j] = order[j], order[i]
    p = points[order]
    cx, cy, r = p[0, 0], p[0, 1], 0.0
    for i in range(1, n):
        if _inside(p[i, 0], p[i, 1], cx, cy, r):
            continue
        cx, cy, r = p[i, 0], p[i, 1], 0.0
        for j in range(i):
            if _inside(p[j, 0], p[j, 1], cx, cy, r):
                continue
            cx, cy, r = _circle2(p[i, 0], p[i, 1], p[j, 0], p[j, 1])
            for k in range(j):
                if _inside(p[k, 0], p[k, 1], cx, cy, r):
                    continue
                cx, cy, r = _circle3(p[i, 0], p[i, 1], p[j, 0], p[j, 1], p[k, 0], p[k, 1])
    return cx, cy, r


def min_enclosing_circle(points: np.ndarray) -> tuple[float, float, float]:
    """The smallest circle containing all ``points`` (k, 2): ``(cx, cy, r)`` (Welzl's algorithm).

    >>> min_enclosing_circle(np.array([[0.0, 0.0], [2.0, 0.0], [1.0, 0.5]]))
    (1.0, 0.0, 1.0)
    """
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
    if pts.shape[0] == 0:
        raise PerceptionError(
            "a minimum enclosing circle needs at least one point, actual count: 0"
        )
    cx, cy, r = _min_enclosing_circle(pts)
    return float(cx), float(cy), float(r)


def find_snapshots(
    t: float,
    pose: Pose,
    ranges: np.ndarray,
    bearings: np.ndarray,
    range_max: float,
    grid: StaticMap,
    config: SnapshotConfig = SnapshotConfig(),  # noqa: B008
    recent: RecentScans | None = None,
    held: np.ndarray | None = None,
    pose_sigma: float = 0.0,
    also: np.ndarray | None = None,
    points: np.ndarray | None = None,
    covariance: np.ndarray | None = None,
) -> tuple[tuple[Snapshot, ...], np.ndarray]:
    """The snapshots of one cleaned scan seen from ``pose``, and the dynamic mask (bool[n]).

    A reading is dynamic when it violates the static map (``dynamic_readings``), or, given the
    ``recent`` scans, when it lies in space one of them saw clear, or just behind a place the map
    held occupied and lately saw clear (or, on floor it knew nothing of then, long ago: an object
    moved out of view; ``grounding.objects.motion.receding_readings``), or beyond a surface
    the map has long held (``grounding.objects.motion.through_readings``, asked while ``pose_sigma``, the
    pose estimate's position deviation in m, is at most ``MotionConfig.through_sigma``), or
    within one of the ``held``
    circles ((k, 3) ``cx, cy, r``: where live trackers' objects were; ``grounding.objects.motion``),
    or marked in ``also`` (bool[n], found dynamic by the caller: ``grounding.objects.unseen_floor.
    other_side``). Snapshots are ordered by their first beam; their ``tracker`` is not set yet.
    ``points`` are the readings' endpoints (``endpoints(pose, ranges, bearings)``) when the
    caller has them. With ``config.beam.on`` (and a map with a ``clear_view``) the first test is
    the beam model's (``grounding.map.beam_model.short_readings``, over the pose's
    ``covariance``, 3 x 3) instead of ``dynamic_readings``.

    With the recent scans and a map that offers the motion rules' stamps
    (``grounding.map.occupancy.OccupancyGrid``), the rules, the clustering and the circles run in
    one compiled pass (``_snapshot_pass``: the same kernels in the same order, so the same bits).
    """
    if points is None:
        points = endpoints(pose, ranges, bearings)
    increment = float(bearings[1] - bearings[0]) if bearings.size > 1 else math.pi / 180
    if recent is not None and hasattr(grid, "vacated") and hasattr(grid, "clear_view"):
        return _fused(
            t, pose, points, ranges, bearings, range_max, grid, config, recent, held,
            pose_sigma, also, increment, covariance,
        )  # fmt: skip
    if config.beam.on and hasattr(grid, "clear_view"):
        dynamic = short_readings(
            grid.clear_view(), pose, ranges, bearings, range_max, covariance, config.beam
        )
    else:
        dynamic = dynamic_readings(points, ranges, range_max, grid, config)
    if recent is not None:
        dynamic |= recent.moving(points, ranges, bearings, range_max, grid, skip=dynamic)
        if hasattr(grid, "vacated"):
            recent.last_receding = receding_readings(
                pose, points, ranges, range_max, grid, recent.config, skip=dynamic
            )
            dynamic |= recent.last_receding
            recent.last_through = None
            if pose_sigma <= recent.config.through_sigma:
                recent.last_through = through_readings(
                    pose, points, ranges, range_max, grid, recent.config, skip=dynamic
                )
                dynamic |= recent.last_through[0]
        if held is not None and len(held):
            dynamic |= held_readings(points, ranges, range_max, held, grid, recent.config)
    if also is not None:
        dynamic |= also
    if not dynamic.any():
        return (), dynamic
    snapshots = []
    for support in cluster(points, ranges, dynamic, config, increment):
        if support.size < config.min_points:
            continue
        pts = points[support]
        cx, cy, r = min_enclosing_circle(pts)
        snapshots.append(
            Snapshot(
                t=t,
                support=tuple(support.tolist()),
                center=(cx, cy),
                radius=r,
                points=tuple(map(tuple, pts.tolist())),
            )
        )
    return tuple(snapshots), dynamic


_NO_MASK = np.zeros(0, dtype=np.bool_)
_NO_CIRCLES = np.zeros((0, 3))
_NO_PAST = np.zeros((0, 0))


def _pass_constants(config: SnapshotConfig, motion: MotionConfig, grid: object) -> tuple:
    """The settings ``_snapshot_pass`` takes after its per-tick arguments, in its order."""
    m, g = motion, grid.config  # type: ignore[attr-defined]
    return (
        float(g.occupied_threshold), float(g.resolution), int(config.margin_cells),
        math.cos(math.radians(config.grazing_deg)) if config.grazing_deg > 0 else 2.0,
        float(m.margin), float(m.range_margin), int(m.neighbours), float(m.no_return_range),
        float(m.max_reflection), int(m.margin_cells),
        int(m.recede_ticks), int(m.recede_hold), float(m.recede_margin), float(m.recede_reach),
        float(m.recede_gap), int(m.recede_least), int(m.recede_unseen_ticks),
        float(m.recede_unseen_reach), int(g.vacated_after),
        int(m.through_held), float(m.through_margin), float(m.through_reach),
        float(m.through_offset), float(m.through_range), float(m.through_reflection),
        float(m.through_reflected), int(m.through_least), int(m.through_fresh),
        float(g.planar), float(g.pinned_sigma) ** 2, float(m.hold_surface),
        float(config.gap), float(config.adjacent_gap), float(config.merge),
        int(config.min_points),
    )  # fmt: skip


def _fused(
    t: float,
    pose: Pose,
    points: np.ndarray,
    ranges: np.ndarray,
    bearings: np.ndarray,
    range_max: float,
    grid: object,
    config: SnapshotConfig,
    recent: RecentScans,
    held: np.ndarray | None,
    pose_sigma: float,
    also: np.ndarray | None,
    increment: float,
    covariance: np.ndarray | None = None,
) -> tuple[tuple[Snapshot, ...], np.ndarray]:
    """``find_snapshots`` on an ``OccupancyGrid`` with the recent scans: one compiled pass."""
    m = recent.config
    settings = (config, grid.config)  # type: ignore[attr-defined]
    cached = recent.pass_constants
    if cached is None or cached[0][0] is not config or cached[0][1] is not settings[1]:
        cached = recent.pass_constants = (settings, _pass_constants(config, m, grid))
    constants = cached[1]
    n = ranges.shape[0]
    points = np.ascontiguousarray(points, dtype=np.float64)
    ranges = np.ascontiguousarray(ranges, dtype=np.float64)
    range_max = float(range_max)
    xmin, ymin = grid.origin  # type: ignore[attr-defined]
    now = int(grid.n_updates)  # type: ignore[attr-defined]
    past = recent.moving_arguments(n, bearings, range_max)
    vacated = grid.may_be_vacated  # type: ignore[attr-defined]
    ask_receding = m.recede_reach > m.recede_margin and m.recede_ticks > 0 and vacated
    through_asked = pose_sigma <= m.through_sigma
    ask_through = through_asked and m.through_reach > m.through_margin and now > m.through_held
    circles = _NO_CIRCLES
    if held is not None and len(held):
        circles = np.ascontiguousarray(held, dtype=np.float64).reshape(-1, 3)
    base = _NO_MASK
    if config.beam.on:
        base = short_readings(
            grid.clear_view(),  # type: ignore[attr-defined]
            pose, ranges, bearings, range_max, covariance, config.beam,
        )  # fmt: skip
    dynamic, moving, receding, went, crossed, since, order, ends, starts, circle = _snapshot_pass(
        points, ranges, range_max, float(xmin), float(ymin), now,
        grid.ever_clear, grid.log_odds, grid.reflections,  # type: ignore[attr-defined]
        grid.vacated, grid.occupied_since, grid.moments,  # type: ignore[attr-defined]
        grid.surfaces, grid.surface_dirty,  # type: ignore[attr-defined]
        past is not None,
        *(past if past is not None else (range_max, _NO_PAST, _NO_PAST, 0, 0.0, 0.0)),
        ask_receding, float(pose[0]), float(pose[1]), ask_through, circles,
        _NO_MASK if also is None else np.ascontiguousarray(also, dtype=np.bool_),
        base,
        float(config.gap_beams * increment),
        *constants,
    )  # fmt: skip
    recent.last_moving = moving
    recent.last_receding = receding
    recent.last_through = (went, crossed, since) if through_asked else None
    if not len(starts):
        return (), dynamic
    beams = order.tolist()
    xy = ends.tolist()
    snapshots = []
    lo = 0
    for hi, (cx, cy, r) in zip(starts.tolist(), circle.tolist(), strict=True):
        snapshots.append(
            Snapshot(t, tuple(beams[lo:hi]), (cx, cy), r, tuple(map(tuple, xy[lo:hi])))
        )
        lo = hi
    return tuple(snapshots), dynamic


@numba.njit(cache=True)
def _snapshot_pass(points, ranges, range_max, xmin, ymin, now,
                   ever_clear, log_odds, reflect, vacated, since, moments, surfaces, dirty,
                   ask_moving, moving_max, past_poses, past_ranges, count, angle_min, increment,
                   ask_receding, x, y, ask_through, circles, also, base, spread,
                   occ_thr, res, margin, cos_max,
                   mv_margin, range_margin, neighbours, no_return_range, max_reflection,
                   mv_margin_cells,
                   r_ticks, r_hold, r_near, r_far, r_gap, r_least, r_unseen_ticks, r_unseen_far,
                   held_before,
                   t_held, t_near, t_far, t_offset, t_reach, t_lost, t_reflected, t_least,
                   t_fresh,
                   planar, pinned_var, hold_surface,
                   gap, adjacent, merge, min_points):  # fmt: skip
    """The dynamic-reading rules of ``find_snapshots`` in its order (each skipping what the ones
    before found), then the clusters and their circles: the beams of the kept clusters in
    cluster order (``order``) and their endpoints, each cluster's end in it (``starts``) and
    its circle. ``base`` (bool[n]), when given, is the first test's answer (the beam model's)
    instead of ``_dynamic``'s."""
    n = ranges.shape[0]
    if base.shape[0] == n:
        dynamic = base.copy()
    else:
        dynamic = _dynamic(points, ranges, range_max, ClearView(ever_clear, log_odds, occ_thr,
                           xmin, ymin, res), margin, cos_max)  # fmt: skip
    if ask_moving:
        moving = _moving(points, ranges, moving_max, dynamic, past_poses, past_ranges, count,
                         angle_min, increment, mv_margin, range_margin, neighbours,
                         no_return_range, log_odds, reflect, max_reflection, occ_thr, xmin,
                         ymin, res, mv_margin_cells)  # fmt: skip
        for b in range(n):
            dynamic[b] = dynamic[b] | moving[b]
    else:
        moving = np.zeros(n, dtype=np.bool_)
    if ask_receding:
        receding = _receding(x, y, points, ranges, range_max, dynamic, vacated, since, now,
                             r_ticks, r_hold, xmin, ymin, res, r_near, r_far, r_gap, r_least,
                             log_odds, occ_thr, r_unseen_ticks, r_unseen_far,
                             held_before)  # fmt: skip
        for b in range(n):
            dynamic[b] = dynamic[b] | receding[b]
    else:
        receding = np.zeros(n, dtype=np.bool_)
    if ask_through:
        went, crossed, crossed_since = _through(x, y, points, ranges, range_max, dynamic,
                                                log_odds, since, reflect, now, t_held, occ_thr,
                                                xmin, ymin, res, t_near, t_far, t_offset,
                                                t_reach, t_lost, t_reflected, t_least, moments,
                                                t_fresh)  # fmt: skip
        for b in range(n):
            dynamic[b] = dynamic[b] | went[b]
    else:
        went = np.zeros(n, dtype=np.bool_)
        crossed = np.full((n, 2), np.nan)
        crossed_since = np.zeros(n, dtype=np.int64)
    if circles.shape[0] > 0:
        view = SurfaceView(log_odds, moments, surfaces, dirty, occ_thr, planar, xmin, ymin, res,
                           pinned_var)  # fmt: skip
        kept = _held(points, ranges, range_max, circles, view, reflect, max_reflection,
                     mv_margin_cells, hold_surface)  # fmt: skip
        for b in range(n):
            dynamic[b] = dynamic[b] | kept[b]
    if also.shape[0] == n:
        for b in range(n):
            dynamic[b] = dynamic[b] | also[b]
    # the clusters (``cluster``), each kept one's beams ascending, and its enclosing circle
    labels = _cluster(points, ranges, dynamic, gap, spread, adjacent, merge)
    k = 0
    for b in range(n):
        if labels[b] + 1 > k:
            k = labels[b] + 1
    sizes = np.zeros(k, dtype=np.int64)
    for b in range(n):
        if labels[b] >= 0:
            sizes[labels[b]] += 1
    kept_clusters = 0
    total = 0
    for c in range(k):
        if sizes[c] >= min_points:
            kept_clusters += 1
            total += sizes[c]
    order = np.empty(total, dtype=np.int64)
    ends = np.empty((total, 2))
    starts = np.empty(kept_clusters, dtype=np.int64)
    circle = np.empty((kept_clusters, 3))
    at = 0
    q = 0
    for c in range(k):
        if sizes[c] < min_points:
            continue
        pts = np.empty((sizes[c], 2))
        e = 0
        for b in range(n):
            if labels[b] == c:
                order[at + e] = b
                pts[e, 0] = points[b, 0]
                pts[e, 1] = points[b, 1]
                e += 1
        ends[at : at + e] = pts
        cx, cy, r = _min_enclosing_circle(pts)
        circle[q, 0] = cx
        circle[q, 1] = cy
        circle[q, 2] = r
        at += e
        starts[q] = at
        q += 1
    return dynamic, moving, receding, went, crossed, crossed_since, order, ends, starts, circle
