"""Dynamic readings, their clusters and minimum enclosing circles, on hand-made maps and scans."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from grounding.objects.snapshots import (
    SnapshotConfig,
    cluster,
    dynamic_readings,
    endpoints,
    find_snapshots,
    min_enclosing_circle,
)
from sim.sensors import Pose

RES = 0.05


class BoxGrid:
    """A hand-made map: cells inside ``clear`` (xmin, xmax, ymin, ymax) were ever clear; walls at
    the given x columns are occupied (one cell thick)."""

    def __init__(self, clear: tuple[float, float, float, float], wall_x: tuple[float, ...] = ()):
        self.clear = clear
        self.wall_cells = {math.floor(x / RES) for x in wall_x}

    def ever_clear_at(self, xy: np.ndarray) -> np.ndarray:
        cells = np.floor(np.asarray(xy) / RES)
        x0, x1, y0, y1 = (math.floor(v / RES) for v in self.clear)
        return (cells[:, 0] >= x0) & (cells[:, 0] < x1) & (cells[:, 1] >= y0) & (cells[:, 1] < y1)

    def occupied_at(self, xy: np.ndarray) -> np.ndarray:
        cells = np.floor(np.asarray(xy)[:, 0] / RES).astype(int)
        return np.isin(cells, list(self.wall_cells))


BEARINGS = np.radians(np.arange(181) - 90.0)


def wall_scan(x_wall: float, pose: Pose) -> np.ndarray:
    """Ranges from ``pose`` to a wall at x = x_wall (no return where the beam points away)."""
    c = np.cos(pose.theta + BEARINGS)
    with np.errstate(divide="ignore"):
        r = (x_wall - pose.x) / c
    return np.where((c > 1e-9) & (r < 8.0), r, 8.0)


def test_readings_on_the_mapped_wall_are_static_even_from_a_slightly_wrong_pose() -> None:
    # The wall's cell column starts at x = 2.0; clear space ends there.
    grid = BoxGrid(clear=(-3.0, 2.0, -3.0, 3.0), wall_x=(2.0,))
    true = Pose(0.0, 0.0, 0.0)
    ranges = wall_scan(2.01, true)
    for belief in (true, Pose(-0.03, 0.0, 0.0), Pose(0.0, 0.02, 0.01)):
        pts = endpoints(belief, ranges, BEARINGS)
        dyn = dynamic_readings(pts, ranges, 8.0, grid)
        assert not dyn.any()
    # Without the margin, the same pose error puts endpoints in ever-clear cells.
    pts = endpoints(Pose(-0.03, 0.0, 0.0), ranges, BEARINGS)
    assert dynamic_readings(pts, ranges, 8.0, grid, SnapshotConfig(margin_cells=0)).any()


def test_a_reading_in_open_space_is_dynamic_and_no_returns_never_are() -> None:
    grid = BoxGrid(clear=(-3.0, 2.0, -3.0, 3.0), wall_x=(2.0,))
    ranges = np.full(181, 8.0)
    ranges[85:96] = 1.0  # an object 1 m ahead
    ranges[10] = 8.0
    pts = endpoints(Pose(0.0, 0.0, 0.0), ranges, BEARINGS)
    dyn = dynamic_readings(pts, ranges, 8.0, grid)
    assert np.flatnonzero(dyn).tolist() == list(range(85, 96))


def reference_cluster(points, ranges, dynamic, gap, spread, merge, adjacent=0.25):
    """Plain-Python version of the clustering rule."""
    groups: list[list[int]] = []
    prev = None
    for i in range(len(points)):
        if not dynamic[i]:
            continue
        limit = max(gap, spread * max(ranges[i], ranges[prev])) if prev is not None else 0
        if prev is not None and i == prev + 1:
            limit = max(limit, adjacent)
        if prev is not None and math.dist(points[i], points[prev]) <= limit:
            groups[-1].append(i)
        else:
            groups.append([i])
        prev = i
    joined = True
    while joined:
        joined = False
        for a, b in itertools.combinations(range(len(groups)), 2):
            if min(math.dist(points[i], points[j]) for i in groups[a] for j in groups[b]) <= merge:
                groups[a] = sorted(groups[a] + groups[b])
                del groups[b]
                joined = True
                break
    return sorted(groups, key=lambda g: g[0])


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_clustering_agrees_with_the_plain_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 40
    points = rng.uniform(0, 1.0, (n, 2))
    ranges = rng.uniform(0.5, 6.0, n)
    dynamic = rng.random(n) < 0.6
    config = SnapshotConfig(gap=0.15, merge=0.08, gap_beams=2.5, adjacent_gap=0.3)
    fast = [c.tolist() for c in cluster(points, ranges, dynamic, config)]
    slow = reference_cluster(points, ranges, dynamic, 0.15, 2.5 * math.pi / 180, 0.08, 0.3)
    assert fast == slow


def test_two_objects_apart_are_two_clusters_and_a_lost_beam_does_not_split_one() -> None:
    ranges = np.full(181, 8.0)
    ranges[40:50] = 2.0  # object A
    ranges[100:112] = 1.5  # object B
    ranges[105] = 8.0  # a dropout on B
    pts = endpoints(Pose(0.0, 0.0, 0.0), ranges, BEARINGS)
    dynamic = ranges < 8.0
    groups = [c.tolist() for c in cluster(pts, ranges, dynamic)]
    assert groups == [list(range(40, 50)), [i for i in range(100, 112) if i != 105]]


def test_a_face_at_a_grazing_angle_stays_one_cluster() -> None:
    # A face along y = 0.3, seen from the origin almost edge-on: readings 5 to 15 cm apart.
    bearings = np.radians(np.arange(181) - 90.0)
    ranges = np.full(181, 8.0)
    idx = np.arange(99, 106)
    ranges[idx] = 0.3 / np.sin(bearings[idx])
    pts = endpoints(Pose(0.0, 0.0, 0.0), ranges, bearings)
    steps = np.hypot(*np.diff(pts[idx], axis=0).T)
    assert steps.max() > 0.15  # beyond the ordinary gap
    groups = cluster(pts, ranges, ranges < 8.0)
    assert [g.tolist() for g in groups] == [idx.tolist()]


def test_depth_step_splits_adjacent_beams() -> None:
    ranges = np.full(181, 8.0)
    ranges[80:90] = 1.0
    ranges[90:100] = 2.0  # same bearings neighbourhood, 1 m further: another object
    pts = endpoints(Pose(0.0, 0.0, 0.0), ranges, BEARINGS)
    groups = cluster(pts, ranges, ranges < 8.0)
    assert [g.tolist() for g in groups] == [list(range(80, 90)), list(range(90, 100))]


def brute_force_circle(points: np.ndarray) -> float:
    """The least radius over the circles on every pair and triple that enclose all points."""
    best = math.inf
    pts = [tuple(p) for p in points]
    if len(pts) == 1:
        return 0.0
    candidates = []
    for a, b in itertools.combinations(pts, 2):
        candidates.append(((a[0] + b[0]) / 2, (a[1] + b[1]) / 2))
    for a, b, c in itertools.combinations(pts, 3):
        d = 2 * (a[0] * (b[1] - c[1]) + b[0] * (c[1] - a[1]) + c[0] * (a[1] - b[1]))
        if abs(d) < 1e-12:
            continue
        ux = (
            (a[0] ** 2 + a[1] ** 2) * (b[1] - c[1])
            + (b[0] ** 2 + b[1] ** 2) * (c[1] - a[1])
            + (c[0] ** 2 + c[1] ** 2) * (a[1] - b[1])
        ) / d
        uy = (
            (a[0] ** 2 + a[1] ** 2) * (c[0] - b[0])
            + (b[0] ** 2 + b[1] ** 2) * (a[0] - c[0])
            + (c[0] ** 2 + c[1] ** 2) * (b[0] - a[0])
        ) / d
        candidates.append((ux, uy))
    for cx, cy in candidates:
        r = max(math.dist((cx, cy), p) for p in pts)
        best = min(best, r)
    return best


@settings(max_examples=80, deadline=None)
@given(st.integers(1, 12), st.integers(0, 2**32 - 1))
def test_min_enclosing_circle_matches_brute_force(n: int, seed: int) -> None:
    points = np.random.default_rng(seed).normal(size=(n, 2))
    cx, cy, r = min_enclosing_circle(points)
    assert np.all(np.hypot(points[:, 0] - cx, points[:, 1] - cy) <= r + 1e-7)
    assert r == pytest.approx(brute_force_circle(points), abs=1e-7)


def test_min_enclosing_circle_of_an_arc_of_a_scan() -> None:
    # Points on a half circle of radius 0.3 (the side of a bin facing the robot): the circle is
    # the one on the arc's chord ends, radius 0.3, centre the bin's centre.
    phi = np.linspace(-math.pi / 2, math.pi / 2, 90)
    pts = np.column_stack((2.0 - 0.3 * np.cos(phi), 1.0 + 0.3 * np.sin(phi)))
    cx, cy, r = min_enclosing_circle(pts)
    assert (cx, cy, r) == pytest.approx((2.0, 1.0, 0.3), abs=1e-9)
    # Collinear and repeated points.
    assert min_enclosing_circle(np.array([[0, 0], [1, 0], [3, 0], [1, 0]])) == pytest.approx(
        (1.5, 0.0, 1.5)
    )
    assert min_enclosing_circle(np.array([[1.0, 2.0]])) == (1.0, 2.0, 0.0)


def test_find_snapshots_gives_support_circle_and_points() -> None:
    grid = BoxGrid(clear=(-3.0, 2.0, -3.0, 3.0), wall_x=(2.0,))
    pose = Pose(0.0, 0.0, 0.0)
    ranges = wall_scan(2.01, pose)
    ranges[88:93] = 1.0
    snaps, dyn = find_snapshots(2.5, pose, ranges, BEARINGS, 8.0, grid)
    assert np.flatnonzero(dyn).tolist() == [88, 89, 90, 91, 92]
    assert len(snaps) == 1
    s = snaps[0]
    assert s.t == 2.5 and s.support == (88, 89, 90, 91, 92) and s.tracker is None
    assert len(s.points) == 5 and s.points[2] == pytest.approx((1.0, 0.0))
    # The circle spans the two outer endpoints, 2 degrees either side at 1 m.
    assert s.radius == pytest.approx(math.sin(math.radians(2.0)), rel=1e-6)
    assert s.center[0] == pytest.approx(math.cos(math.radians(2.0)))


def test_config_rules() -> None:
    with pytest.raises(ValueError, match="gap must be positive, actual value: 0"):
        SnapshotConfig(gap=0)
    with pytest.raises(ValueError, match="min_points must be >= 1, actual value: 0"):
        SnapshotConfig(min_points=0)


class ProtocolOnly:
    """An occupancy grid seen only through the two queries of the ``StaticMap`` protocol."""

    def __init__(self, grid) -> None:
        self.grid = grid

    def ever_clear_at(self, xy):
        return self.grid.ever_clear_at(xy)

    def occupied_at(self, xy):
        return self.grid.occupied_at(xy)


def test_compiled_dynamic_test_agrees_with_the_protocol_queries() -> None:
    from grounding.map.occupancy import OccupancyGrid

    grid = OccupancyGrid(center=(0.0, 0.0))
    rng = np.random.default_rng(5)
    pose = Pose(0.0, 0.0, 0.0)
    for _ in range(20):
        ranges = wall_scan(2.01, pose) + rng.normal(0, 0.01, 181)
        grid.update(pose, np.minimum(ranges, 8.0), BEARINGS, 8.0)
    for _ in range(20):
        ranges = np.where(rng.random(181) < 0.1, 8.0, rng.uniform(0.1, 3.0, 181))
        pts = endpoints(pose, ranges, BEARINGS)
        # (the grazing test reads log-odds, which the two queries do not offer)
        plain = SnapshotConfig(grazing_deg=0.0)
        fast = dynamic_readings(pts, ranges, 8.0, grid, plain)
        slow = dynamic_readings(pts, ranges, 8.0, ProtocolOnly(grid), plain)
        assert np.array_equal(fast, slow)
        assert 0 < fast.sum() < 181
