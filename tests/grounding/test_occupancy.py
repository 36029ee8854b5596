"""Tests of the occupancy grid: traversal against plain Python, the ever-clear mark, the field."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from grounding.map.consistency import ConsistencyMeter, scan_consistency
from grounding.map.occupancy import GridConfig, OccupancyGrid
from grounding.map.surfaces import fit_surface
from kb.errors import ConfigurationError
from sim.lidar import cast_rays
from sim.sensors import Pose

BEARINGS = -math.pi / 2 + math.pi / 180 * np.arange(181)
ROOM = np.array([[0, 0, 6, 0], [6, 0, 6, 4], [6, 4, 0, 4], [0, 4, 0, 0]], dtype=np.float64)
NO_CIRCLES = np.zeros((0, 3))


def room_scan(pose: Pose, circles=NO_CIRCLES, rng=None, segments=ROOM):
    ranges, hit = cast_rays(pose.x, pose.y, pose.theta, BEARINGS, segments, circles, 8.0)
    if rng is not None:
        ranges = np.where(ranges < 8.0, ranges + rng.normal(0.0, 0.01, ranges.size), 8.0)
    return ranges, hit


def random_pose(rng) -> Pose:
    return Pose(1.0 + 4.0 * rng.random(), 0.8 + 2.4 * rng.random(), rng.uniform(-math.pi, math.pi))


# ---------------------------------------------------------------------------------------------
# Plain-Python references


def sampled_cells(gx0, gy0, dx, dy, length, n=20000):
    """The cells a segment crosses, by dense sampling (independent of Amanatides-Woo)."""
    t = np.linspace(0.0, length, n)
    cells = np.floor(np.column_stack((gx0 + dx * t, gy0 + dy * t))).astype(int)
    return {tuple(c) for c in cells}


def traversal(gx0, gy0, dx, dy, length):
    """Amanatides-Woo, written plainly: the cells from (gx0, gy0) to the point ``length`` on."""
    i, j = math.floor(gx0), math.floor(gy0)
    i_end, j_end = math.floor(gx0 + dx * length), math.floor(gy0 + dy * length)
    step_i, step_j = (1 if dx > 0 else -1), (1 if dy > 0 else -1)
    t_max_x = ((i + (dx > 0)) - gx0) / dx if dx else math.inf
    t_max_y = ((j + (dy > 0)) - gy0) / dy if dy else math.inf
    t_dx = abs(1 / dx) if dx else math.inf
    t_dy = abs(1 / dy) if dy else math.inf
    cells = []
    for _ in range(abs(i_end - i) + abs(j_end - j) + 1):
        cells.append((i, j))
        if t_max_x < t_max_y:
            t_max_x += t_dx
            i += step_i
        else:
            t_max_y += t_dy
            j += step_j
    return cells


def reference_update(
    lo, ever, moments, reflect, cfg, xmin, ymin, pose, ranges, static, range_max=8.0
):
    """The grid's documented update rule in plain Python (every scan from a new pose)."""
    res = cfg.resolution
    x, y, th = pose
    n = len(ranges)
    d = [(math.cos(th + b), math.sin(th + b)) for b in BEARINGS[:n]]
    valid = [0 < r < range_max for r in ranges]
    ends = [(x + d[b][0] * ranges[b], y + d[b][1] * ranges[b]) for b in range(n)]
    ok = [valid[b] and static[b] for b in range(n)]
    margins = []
    for b in range(n):
        m = cfg.max_margin
        nb = [k for k in (b - 1, b + 1) if 0 <= k < n and ok[k]]
        nb = [k for k in nb if math.dist(ends[k], ends[b]) <= 0.3]
        if ok[b] and nb:
            lo_k, hi_k = (
                (nb[0], nb[-1]) if len(nb) == 2 else ((nb[0], b) if nb[0] < b else (b, nb[0]))
            )
            tx, ty = ends[hi_k][0] - ends[lo_k][0], ends[hi_k][1] - ends[lo_k][1]
            tn = math.hypot(tx, ty)
            if tn > 0:
                s = abs(d[b][0] * ty - d[b][1] * tx) / tn
                m = min(cfg.hit_margin + cfg.grazing_cells * res / max(s, 1e-6), cfg.max_margin)
        margins.append(m)

    decay = 1.0 - 1.0 / cfg.reflection_memory

    def quiet(ci, cj):
        block = reflect[max(ci - 1, 0) : ci + 2, max(cj - 1, 0) : cj + 2]
        return bool((block[..., 0] <= cfg.max_reflection * block[..., 1]).all())

    def bump(i, j, delta, line=None, beam=None):
        after = min(max(float(lo[i, j]) + delta, cfg.l_min), cfg.l_max)
        if lo[i, j] > cfg.occupied_threshold >= after:
            moments[i, j] = 0.0
        lo[i, j] = after  # a float32 array, as the grid's: the clamp is reached alike
        after = float(lo[i, j])
        if line is None:  # a hit
            reflect[i, j, :2] = decay * reflect[i, j, :2] + 1.0
            return
        reflect[i, j, 0] *= decay
        reflect[i, j, 1] = decay * reflect[i, j, 1] + 1.0
        if math.dist((x, y), (xmin + (i + 0.5) * res, ymin + (j + 0.5) * res)) <= cfg.dense_range(
            BEARINGS[1] - BEARINGS[0]
        ):
            reflect[i, j, 2] = -1.0
        elif reflect[i, j, 2] >= 0:
            if reflect[i, j, 2] == 0:
                reflect[i, j, 2] = line + 1.0
            else:
                d = abs(line + 1.0 - reflect[i, j, 2])
                if min(d, math.pi - d) > cfg.min_spread:
                    reflect[i, j, 2] = -1.0
            # the strip of the cell's width the beam passed through
            ci, cj = i + 0.5 - (x - xmin) / res, j + 0.5 - (y - ymin) / res
            strip = math.floor((ci * beam[1] - cj * beam[0] + 0.5) * cfg.sweep_bins)
            if cfg.sweep_bins and 0 <= strip < cfg.sweep_bins:
                reflect[i, j, 3] = int(reflect[i, j, 3]) | (1 << strip)
                if reflect[i, j, 3] == 2**cfg.sweep_bins - 1:
                    reflect[i, j, 2] = -1.0
        if after < cfg.clear_threshold and reflect[i, j, 2] < 0 and quiet(i, j):
            ever[i, j] = True

    hit_cells = set()
    for b in range(n):
        if ok[b]:
            i, j = math.floor((ends[b][0] - xmin) / res), math.floor((ends[b][1] - ymin) / res)
            hit_cells.add((i, j))
            u, v = ends[b][0] - (xmin + i * res), ends[b][1] - (ymin + j * res)
            moments[i, j] += (1.0, u, v, u * u, u * v, v * v, 0.0)  # pinned: weight 1
            bump(i, j, cfg.l_occ)
    reach = min(cfg.no_return_range, range_max - cfg.no_return_margin)
    for b in range(n):
        line = (th + BEARINGS[b]) % math.pi
        if not valid[b]:
            # a no-return clears up to reach, weakly, and stops before an occupied 3 x 3
            if reach <= 0:
                continue
            for i, j in traversal(
                (x - xmin) / res, (y - ymin) / res, d[b][0], d[b][1], reach / res
            ):
                if not (0 <= i < lo.shape[0] and 0 <= j < lo.shape[1]):
                    continue  # outside the grid: nothing to clear
                if lo[i, j] > cfg.l_min:
                    block = lo[max(i - 1, 0) : i + 2, max(j - 1, 0) : j + 2]
                    if (block > cfg.occupied_threshold).any():
                        break
                loud = reflect[i, j, 0] > cfg.max_reflection * reflect[i, j, 1]
                if (i, j) not in hit_cells and (lo[i, j] > cfg.l_min or not ever[i, j] or loud):
                    bump(i, j, cfg.l_free_no_return, line, d[b])
            continue
        length = ranges[b] - (margins[b] if static[b] else cfg.dynamic_margin)
        if length <= 0:
            continue
        for i, j in traversal((x - xmin) / res, (y - ymin) / res, d[b][0], d[b][1], length / res):
            loud = reflect[i, j, 0] > cfg.max_reflection * reflect[i, j, 1]
            if (i, j) not in hit_cells and (lo[i, j] > cfg.l_min or not ever[i, j] or loud):
                bump(i, j, cfg.l_free, line, d[b])


# ---------------------------------------------------------------------------------------------


def test_a_beam_clears_exactly_the_cells_it_crosses():
    rng = np.random.default_rng(3)
    cfg = GridConfig(extent=(-2.0, 2.0, -2.0, 2.0), dynamic_margin=0.0, l_free=-0.1)
    for _ in range(40):
        grid = OccupancyGrid(cfg)
        a = rng.uniform(-math.pi, math.pi)
        r = rng.uniform(0.05, 1.9)
        ox, oy = rng.uniform(-0.1, 0.1, 2)
        grid.update(Pose(ox, oy, a), np.array([r]), np.array([0.0]), 8.0, np.array([False]))
        cleared = {tuple(c) for c in np.argwhere(grid.log_odds < 0)}
        xmin, ymin = grid.origin
        expected = sampled_cells(
            (ox - xmin) / 0.05, (oy - ymin) / 0.05, math.cos(a), math.sin(a), r / 0.05, 4000
        )
        # sampling may miss a corner the segment barely clips, or add the cell a sample lands
        # in exactly at the end: a cell either way, never a stretch of the ray
        assert len(expected - cleared) <= 1 and len(cleared - expected) <= 1
        assert len(cleared) >= math.floor(r / 0.05)
        assert not grid.occupied().any()


def test_numba_update_agrees_with_plain_python():
    rng = np.random.default_rng(7)
    cfg = GridConfig(extent=(-1.0, 7.0, -1.0, 5.0))
    grid = OccupancyGrid(cfg)
    lo = np.zeros(grid.shape, dtype=np.float32)
    ever = np.zeros(grid.shape, dtype=bool)
    moments = np.zeros((*grid.shape, 7))
    reflect = np.zeros((*grid.shape, 4))
    box = np.array([[3.2, 2.0, 0.3]])
    for k in range(40):
        pose = random_pose(rng)
        ranges, hit = room_scan(pose, box, rng)
        ranges[rng.random(181) < 0.02] = 8.0
        static = hit < 4 if k % 3 else np.ones(181, bool)  # the box reflects sometimes
        grid.update(pose, ranges, BEARINGS, 8.0, static)
        reference_update(lo, ever, moments, reflect, cfg, *grid.origin, pose, ranges, static)
    assert ever.any() and not ever.all()
    np.testing.assert_allclose(grid.log_odds, lo, atol=1e-4)
    np.testing.assert_array_equal(grid.ever_clear, ever)
    np.testing.assert_allclose(grid.moments, moments, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(grid.reflections[..., :2], reflect[..., :2], rtol=1e-4, atol=1e-5)
    np.testing.assert_array_equal(grid.reflections[..., 2] < 0, reflect[..., 2] < 0)


def build_room_map(n=300, seed=0, circles=NO_CIRCLES, static_circles=True):
    rng = np.random.default_rng(seed)
    grid = OccupancyGrid(center=(3.0, 2.0))
    for _ in range(n):
        pose = random_pose(rng)
        ranges, hit = room_scan(pose, circles, rng)
        static = np.ones(181, bool) if static_circles else hit < len(ROOM)
        grid.update(pose, ranges, BEARINGS, 8.0, static)
    return grid


def test_walls_stay_occupied_and_never_ever_clear_while_free_space_does():
    grid = build_room_map()
    along = np.linspace(0.1, 5.9, 117)
    walls = np.concatenate(
        [
            np.column_stack((along, np.full_like(along, 0.001))),
            np.column_stack((along, np.full_like(along, 3.999))),
            np.column_stack((np.full(60, 0.001), np.linspace(0.1, 3.9, 60))),
            np.column_stack((np.full(60, 5.999), np.linspace(0.1, 3.9, 60))),
        ]
    )
    assert not grid.ever_clear_at(walls).any()
    assert grid.near_occupied_at(walls, 0).mean() > 0.95
    inside = np.column_stack((np.linspace(0.5, 5.5, 50), np.linspace(0.5, 3.5, 50)))
    assert grid.ever_clear_at(inside).all()
    assert not grid.occupied_at(inside).any()


def test_the_ever_clear_mark_never_resets_and_dynamic_readings_are_not_obstacles():
    grid = build_room_map(150)
    post = np.array([[3.0, 2.0, 0.2]])
    probe = np.array([[2.81, 2.0], [3.0, 1.81]])  # where the post's surface will be
    assert grid.ever_clear_at(probe).all()
    rng = np.random.default_rng(5)
    poses = [Pose(1.0, 2.0, 0.0), Pose(3.0, 0.7, math.pi / 2)]
    # seen as dynamic: never marked occupied
    for k in range(20):
        ranges, hit = room_scan(poses[k % 2], post, rng)
        grid.update(poses[k % 2], ranges, BEARINGS, 8.0, hit < len(ROOM))
    assert not grid.occupied_at(probe).any()
    # then integrated as static (say the classifier was told so): occupied, yet still ever-clear
    for k in range(20):
        ranges, _ = room_scan(poses[k % 2], post, rng)
        grid.update(poses[k % 2], ranges, BEARINGS, 8.0)
    assert grid.occupied_at(probe).all()
    assert grid.ever_clear_at(probe).all()


def test_no_returns_neither_clear_nor_mark():
    grid = build_room_map(100)
    before = grid.log_odds.copy()
    ranges = np.full(181, 8.0)
    grid.update(Pose(3.0, 2.0, 0.0), ranges, BEARINGS, 8.0)
    np.testing.assert_array_equal(grid.log_odds, before)


def test_a_dynamic_beam_clears_up_to_its_margin_only():
    cfg = GridConfig(extent=(-1.0, 3.0, -1.0, 1.0), dynamic_margin=0.2)
    grid = OccupancyGrid(cfg)
    grid.update(Pose(0.0, 0.01, 0.0), np.array([2.0]), np.array([0.0]), 8.0, np.array([False]))
    i, j = grid.world_to_cell([[1.75, 0.01]])[0]
    assert grid.log_odds[i, j] < 0
    i0, j0 = grid.world_to_cell([[1.85, 0.01]])[0]
    assert grid.log_odds[i0:, j0].max() == 0.0


def test_the_grid_grows_keeping_what_it_knew():
    cfg = GridConfig(initial_size=(2.0, 2.0), grow_margin=1.0)
    grid = OccupancyGrid(cfg, center=(0.0, 0.0))
    grid.update(Pose(0.0, 0.0, 0.0), np.full(181, 0.8), BEARINGS, 8.0)
    probe = np.array([[0.425, 0.025], [0.325, 0.325], [0.775, 0.025]])  # cell centres
    clear, occ = grid.ever_clear_at(probe), grid.occupied_at(probe)
    field_before = grid.likelihood_field()[tuple(grid.world_to_cell(probe).T)]
    before = grid.log_odds.copy()
    grid.update(Pose(-5.0, 3.0, math.pi), np.full(181, 0.5), BEARINGS, 8.0)
    xmin, xmax, ymin, ymax = grid.extent
    assert xmin <= -6.5 and ymax >= 4.5 and (ymin, xmax) == pytest.approx((-1.0, 1.0))
    assert grid.log_odds.shape[0] > before.shape[0] and grid.log_odds.shape[1] > before.shape[1]
    assert abs(xmin / 0.05 - round(xmin / 0.05)) < 1e-9  # still on the global lattice
    np.testing.assert_array_equal(grid.ever_clear_at(probe), clear)
    np.testing.assert_array_equal(grid.occupied_at(probe), occ)
    field_after = grid.likelihood_field()[tuple(grid.world_to_cell(probe).T)]
    np.testing.assert_array_equal(field_after, field_before)
    assert grid.occupied_at([[-5.5, 3.0], [-5.0, 3.5]]).all()


def test_past_max_cells_the_grid_rolls_keeping_the_window_around_the_robot():
    # 200 x 200 cells at most (10 m): a first grid of 4 m, then a drive 30 m along a corridor
    cfg = GridConfig(initial_size=(4.0, 4.0), grow_margin=1.0, max_cells=40_000)
    grid = OccupancyGrid(cfg, center=(0.0, 0.0))
    corridor = np.array([[-3, -1.01, 40, -1.01], [-3, 1.01, 40, 1.01], [-3, -2, -3, 2]], float)
    x = -2.5
    while x < 30.0:
        ranges, _ = room_scan(Pose(x, 0.0, 0.0), segments=corridor)
        grid.update(Pose(x, 0.0, 0.0), np.minimum(ranges, 3.0), BEARINGS, 3.0)
        assert grid.log_odds.size <= 40_000
        # what the robot saw lately is kept: the walls beside it and those it passed
        assert grid.occupied_at([[x + 0.5, -1.01], [x + 0.5, 1.01], [x, 1.01]]).all()
        assert x < 0.0 or grid.occupied_at([[x - 2.0, 1.01], [x - 2.0, -1.01]]).all()
        if x == 0.0:
            assert grid.occupied_at([[-1.0, 1.01]]).all() and grid.rolls == 0
        x += 0.5
    assert grid.rolls >= 1 and grid.dropped_cells > 0
    assert not grid.occupied_at([[-1.0, 1.01]]).any()  # dropped with the far end
    xmin, xmax, _, _ = grid.extent
    assert xmin <= x - 4.0 and xmax >= x + 2.0 and xmax - xmin == pytest.approx(10.0)
    assert abs(xmin / 0.05 - round(xmin / 0.05)) < 1e-9  # still on the global lattice
    dmax = grid.config.field_max_dist
    fresh = np.minimum(ndimage.distance_transform_edt(~grid.occupied(), sampling=0.05), dmax)
    np.testing.assert_allclose(grid.likelihood_field(), fresh, atol=1e-6)
    with pytest.raises(ValueError, match="one scan spans .* rolling window of max_cells=40000"):
        grid.update(Pose(x, 0.0, 0.0), np.full(181, 7.0), BEARINGS, 8.0)


def test_the_field_is_redone_near_the_cells_freed_as_a_distance_transform_would():
    from grounding.map.map_update import field_offsets, refresh_freed

    grid = build_room_map(40)
    grid.likelihood_field()
    # two corners of the room let go of, 6 m apart: only the cells near them are redone
    freed = np.array([[0.0, 0.0], [6.0, 4.0], [3.0, 0.0]])
    grid.release(freed)
    assert grid._stale is None and grid._freed  # the redo near the freed cells, not a box
    dmax = grid.config.field_max_dist
    fresh = np.minimum(ndimage.distance_transform_edt(~grid.occupied(), sampling=0.05), dmax)
    np.testing.assert_array_equal(grid.likelihood_field(), fresh.astype(np.float32))
    # the kernel alone, on a random map, against the plain distance transform
    rng = np.random.default_rng(5)
    log_odds = np.where(rng.random((60, 50)) < 0.02, 1.0, -1.0).astype(np.float32)
    field = np.minimum(ndimage.distance_transform_edt(log_odds <= 0, sampling=0.05), 0.5)
    field = field.astype(np.float32)
    cells = np.argwhere(log_odds > 0)[::3]
    log_odds[cells[:, 0], cells[:, 1]] = -1.0
    offsets, dist = field_offsets(0.05, 0.5)
    refresh_freed(field, log_odds, cells, np.float32(0.0), offsets, dist, 0.05, 0.5)
    fresh = np.minimum(ndimage.distance_transform_edt(log_odds <= 0, sampling=0.05), 0.5)
    np.testing.assert_array_equal(field, fresh.astype(np.float32))


def test_outside_the_grid_nothing_is_known():
    grid = OccupancyGrid(GridConfig(extent=(0.0, 1.0, 0.0, 1.0)))
    grid.update(Pose(0.5, 0.5, 0.0), np.full(181, 0.3), BEARINGS, 8.0)
    far = np.array([[5.0, 5.0], [-3.0, 0.5]])
    assert not grid.ever_clear_at(far).any() and not grid.occupied_at(far).any()


def test_the_incremental_likelihood_field_equals_a_fresh_distance_transform():
    rng = np.random.default_rng(11)
    grid = build_room_map(60, circles=np.array([[2.0, 2.0, 0.3]]))
    for _ in range(60):  # the post is gone: its cells clear and the field must follow
        pose = random_pose(rng)
        ranges, _ = room_scan(pose, NO_CIRCLES, rng)
        grid.update(pose, ranges, BEARINGS, 8.0)
    dmax = grid.config.field_max_dist
    fresh = np.minimum(ndimage.distance_transform_edt(~grid.occupied(), sampling=0.05), dmax)
    np.testing.assert_allclose(grid.likelihood_field(), fresh, atol=1e-6)


def test_surface_patches_agree_with_numpy():
    grid = build_room_map(80)
    rng = np.random.default_rng(2)
    occ = np.argwhere(grid.occupied() & (grid.moments[:, :, 0] > 0))
    xmin, ymin = grid.origin
    lines = 0
    for i, j in occ[rng.choice(len(occ), 40, replace=False)]:
        n, mu, mv, nx, ny = fit_surface(grid.log_odds, grid.moments, 0.0, 0.05, i, j, 0.2)
        w, s1, s2 = 0.0, np.zeros(2), np.zeros((2, 2))
        for a in range(i - 1, i + 2):
            for b in range(j - 1, j + 2):
                m = grid.moments[a, b].astype(np.float64)
                if m[0] > 0 and grid.log_odds[a, b] > 0:
                    o = np.array([(a - i) * 0.05, (b - j) * 0.05])
                    first = m[1:3]
                    second = np.array([[m[3], m[4]], [m[4], m[5]]])
                    w += m[0]
                    s1 += first + m[0] * o
                    s2 += second + np.outer(first, o) + np.outer(o, first) + m[0] * np.outer(o, o)
        mean = s1 / w
        evals, evecs = np.linalg.eigh(s2 / w - np.outer(mean, mean))
        assert n == pytest.approx(w, rel=1e-5)
        assert (mu, mv) == pytest.approx(tuple(mean), abs=1e-5)
        is_line = w >= 3 and evals[1] > 1e-6 and evals[0] < 0.2 * evals[1]
        assert bool(nx or ny) == is_line
        if is_line:
            lines += 1
            assert abs(np.dot((nx, ny), evecs[:, 0])) == pytest.approx(1.0, abs=1e-4)
            x, y = xmin + (i + 0.5) * 0.05, ymin + (j + 0.5) * 0.05
            if 0.3 < x < 5.7 and 0.3 < y < 3.7:
                continue
            if min(x, 6 - x) > 0.3 or min(y, 4 - y) > 0.3:
                # a wall patch away from the corners: perpendicular to the (axis-aligned) wall
                assert min(abs(nx), abs(ny)) < 0.1
    assert lines > 20


def test_scan_consistency_counts_static_endpoints_near_the_map():
    grid = build_room_map(100)
    rng = np.random.default_rng(4)
    pose = Pose(2.5, 1.5, 0.4)
    ranges, _ = room_scan(pose, NO_CIRCLES, rng)
    ranges[:5] = 8.0
    good, counted = scan_consistency(grid, pose, ranges, BEARINGS, 8.0)
    assert counted == 176 and good == counted
    good, _ = scan_consistency(grid, Pose(2.7, 1.7, 0.5), ranges, BEARINGS, 8.0)
    assert good < 0.5 * counted
    static = np.ones(181, bool)
    static[10:30] = False
    assert scan_consistency(grid, pose, ranges, BEARINGS, 8.0, static)[1] == 156


def test_the_consistency_meter_scores_each_scan_against_the_map_before_it():
    rng = np.random.default_rng(8)
    grid = OccupancyGrid(center=(3.0, 2.0))
    meter = ConsistencyMeter(grid)
    shadow = OccupancyGrid(center=(3.0, 2.0))
    expected_good = expected_n = returned = dynamic = 0
    for k in range(30):
        pose = random_pose(rng)
        ranges, _ = room_scan(pose, NO_CIRCLES, rng)
        ranges[rng.random(181) < 0.05] = 8.0
        static = rng.random(181) > 0.1
        if k:
            good, n = scan_consistency(shadow, pose, ranges, BEARINGS, 8.0, static)
            expected_good, expected_n = expected_good + good, expected_n + n
        returned += int((ranges < 8.0).sum())
        dynamic += int(((ranges < 8.0) & ~static).sum())
        shadow.update(pose, ranges, BEARINGS, 8.0, static)
        grid.update(pose, ranges, BEARINGS, 8.0, static)
    assert meter.scans == 30
    assert (meter.consistent, meter.counted) == (expected_good, expected_n)
    assert meter.consistency == expected_good / expected_n > 0.9
    assert meter.dynamic_share == dynamic / returned
    np.testing.assert_array_equal(grid.log_odds, shadow.log_odds)  # it only watches


def test_observers_see_each_scan_before_it_is_integrated_and_the_update_is_not_patched():
    rng = np.random.default_rng(9)
    grid = OccupancyGrid(center=(3.0, 2.0))
    seen = []

    class Watcher:
        def before_update(self, pose, ranges, bearings, range_max, static):
            seen.append((grid.n_updates, int(grid.occupied().sum()), static.dtype))

    grid.observers.append(Watcher())
    ConsistencyMeter(grid)
    assert grid.update.__func__ is OccupancyGrid.update  # a hook, not a monkeypatch
    for _ in range(3):
        pose = random_pose(rng)
        grid.update(pose, room_scan(pose, NO_CIRCLES, rng)[0], BEARINGS, 8.0)
    assert [n for n, _, _ in seen] == [0, 1, 2]  # each before the grid counted the scan
    assert seen[0][1] == 0 and seen[1][1] > 0 and seen[0][2] == np.bool_


def test_a_swapped_structure_fails_loudly():
    from numba.core.errors import TypingError

    from grounding.map.integration import PosedScan, UpdateRules, integrate_scan

    grid = OccupancyGrid()
    scan = PosedScan(0.0, 0.0, 0.0, np.ones(3), np.zeros(3), 8.0, np.ones(3, np.bool_))
    flips = np.zeros((8, 2), np.int64)
    with pytest.raises(TypingError):
        integrate_scan(UpdateRules.of(grid.config), grid.cells(), scan, 1, flips)


def test_bad_configuration_and_input_are_clear_errors():
    with pytest.raises(ValueError, match=r"^resolution must be positive, actual value: 0.0$"):
        GridConfig(resolution=0.0)
    with pytest.raises(ValueError, match=r"l_free must be negative, actual value: 0.1"):
        GridConfig(l_free=0.1)
    with pytest.raises(ValueError, match="max_cells=100 cells, actual value: 102400"):
        OccupancyGrid(GridConfig(max_cells=100))
    grid = OccupancyGrid()
    with pytest.raises(ValueError, match=r"static must have one flag per beam \(181\)"):
        grid.update(Pose(0, 0, 0), np.ones(181), BEARINGS, 8.0, np.ones(3, bool))
    with pytest.raises(ValueError, match="ranges and bearings must be 1-D of the same length"):
        grid.update(Pose(0, 0, 0), np.ones(180), BEARINGS, 8.0)
    with pytest.raises(ValueError, match=r"^pose must be finite, actual value: \(0.0, nan, 0.0\)$"):
        grid.update(Pose(0.0, math.nan, 0.0), np.ones(181), BEARINGS, 8.0)


def test_unusable_readings_are_no_returns():
    grid = build_room_map(50)
    before = grid.log_odds.copy()
    bad = np.array([np.nan, np.inf, -np.inf, -1.0, 0.0, 8.0, 9.0] * 26)[:181]
    grid.update(Pose(3.0, 2.0, 0.0), bad, BEARINGS, 8.0)
    np.testing.assert_array_equal(grid.log_odds, before)


@pytest.mark.parametrize("distance", [4.5, 3.2])
def test_a_far_thin_post_between_two_beams_never_turns_ever_clear(distance: float):
    # At 4.5 m, beams lie 7.9 cm apart: a 2 cm post half way between two is missed while the two
    # beams cross the cells it stands in. A robot standing still casts those rays again and again
    # (one line only: beyond dense_range that is not enough); then it moves and sees the post
    # from everywhere: none of its readings may be dynamic. At 3.2 m (5.6 cm apart) a chair leg
    # in ``clutter``, seed 1, was so missed from the start pose, within the old dense_range of
    # 4 m; seen from 0.7 m at t = 162 s its readings were dynamic and a tracker sat on it.
    from grounding.objects.snapshots import SnapshotConfig, dynamic_readings, endpoints

    a = math.radians(0.5)
    post = np.array([[1.0 + distance * math.cos(a), 2.0 + distance * math.sin(a), 0.02]])
    rng = np.random.default_rng(1)
    grid = OccupancyGrid(center=(3.0, 2.0))
    still = Pose(1.0, 2.0, 0.0)
    for _ in range(30):
        ranges, hit = room_scan(still, post, rng)
        assert (hit < len(ROOM)).all()  # the post is never hit from here
        grid.update(still, ranges, BEARINGS, 8.0)
    block = grid.world_to_cell(post[:, :2])[0]
    i, j = block
    assert not grid.ever_clear[i - 1 : i + 2, j - 1 : j + 2].any()
    on_post = 0
    for _ in range(300):
        pose = random_pose(rng)
        ranges, hit = room_scan(pose, post, rng)
        dyn = dynamic_readings(
            endpoints(pose, ranges, BEARINGS), ranges, 8.0, grid, SnapshotConfig()
        )
        on_post += int((hit == len(ROOM)).sum())
        assert not dyn[hit == len(ROOM)].any()
        grid.update(pose, ranges, BEARINGS, 8.0, ~dyn)
    assert on_post > 100


def test_an_object_taken_away_leaves_ever_clear_space_in_time():
    post = np.array([[3.0, 2.0, 0.25]])
    grid = build_room_map(200, circles=post)
    surface = np.array([[2.76, 2.0], [3.24, 2.0], [3.0, 1.76], [3.0, 2.24]])
    assert not grid.ever_clear_at(surface).any()
    rng = np.random.default_rng(9)
    for _ in range(400):
        pose = random_pose(rng)
        ranges, _ = room_scan(pose, NO_CIRCLES, rng)
        grid.update(pose, ranges, BEARINGS, 8.0)
    assert grid.ever_clear_at(surface).all()


def test_dense_range_follows_the_lasers_beam_spacing():
    # the range within which neighbouring beams lie at most dense_spacing apart: 2.25 m for the
    # default 1-degree laser (the value it had as a constant), twice that for half-degree beams
    cfg = GridConfig()
    assert cfg.dense_range(math.pi / 180) == 2.25
    assert cfg.dense_range(math.pi / 360) == pytest.approx(4.5)
    assert cfg.dense_range(0.0) == 0.0
    with pytest.raises(ConfigurationError, match="dense_spacing"):
        GridConfig(dense_spacing=-1.0)
    # a robot standing still sees floor 3 m ahead along one line only: beyond a 1-degree laser's
    # dense range that is not enough to mark it ever-clear, within a half-degree laser's it is
    for beams, marked in ((181, False), (361, True)):
        bearings = np.linspace(-math.pi / 2, math.pi / 2, beams)
        grid = OccupancyGrid(GridConfig(extent=(-1.0, 5.0, -3.0, 3.0)))
        for _ in range(20):
            grid.update(Pose(0.0, 0.013, 0.0), np.full(beams, 3.6), bearings, 8.0)
        assert bool(grid.ever_clear_at(np.array([[3.0, 0.013]]))[0]) is marked
