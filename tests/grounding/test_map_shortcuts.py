"""The map side's shortcuts answer as the work they skip would: the flips' field update, and the
receding and through rules while no cell can qualify yet (issue 10, collection speed)."""

from __future__ import annotations

import numpy as np

from grounding.map.map_update import _stamp_occupied
from grounding.map.occupancy import OccupancyGrid
from grounding.objects.motion import MotionConfig, _receding, receding_readings
from grounding.objects.snapshots import endpoints
from grounding.objects.through import _through, ray_arguments, through_readings
from sim.sensors import RANGE_MAX, Pose

BEARINGS = np.radians(np.arange(-90.0, 90.5, 1.0))


def box_ranges(pose: Pose, half: float) -> np.ndarray:
    """Ranges from ``pose`` to the walls of the square room |x|, |y| <= half."""
    a = pose.theta + BEARINGS
    c, s = np.cos(a), np.sin(a)
    with np.errstate(divide="ignore"):
        tx = np.where(np.abs(c) > 1e-9, (np.sign(c) * half - pose.x) / c, np.inf)
        ty = np.where(np.abs(s) > 1e-9, (np.sign(s) * half - pose.y) / s, np.inf)
    return np.minimum(np.minimum(tx, ty), RANGE_MAX)


def mapped(updates: int) -> tuple[OccupancyGrid, Pose, np.ndarray]:
    """A grid after ``updates`` scans of the room from a robot turning in place."""
    grid = OccupancyGrid(center=(0.0, 0.0))
    pose = Pose(0.3, -0.2, 0.0)
    for k in range(updates):
        pose = Pose(0.3, -0.2, 0.05 * k)
        grid.update(pose, box_ranges(pose, 2.0), BEARINGS, RANGE_MAX)
    return grid, pose, box_ranges(pose, 2.0)


def _flips_by_numpy(grid: OccupancyGrid, field: np.ndarray, flips: np.ndarray):
    """The flips' update as it was written with numpy before it was compiled."""
    occ = grid.log_odds[flips[:, 0], flips[:, 1]] > grid.config.occupied_threshold
    added = np.ascontiguousarray(flips[occ])
    if len(added):
        _stamp_occupied(
            field, added, len(added), grid.config.resolution, grid.config.field_max_dist
        )
    removed = flips[~occ]
    if not len(removed):
        return None
    return (
        int(removed[:, 0].min()),
        int(removed[:, 0].max()) + 1,
        int(removed[:, 1].min()),
        int(removed[:, 1].max()) + 1,
    )


def test_the_compiled_flips_update_matches_numpy_bit_for_bit():
    grid, _, _ = mapped(5)
    rng = np.random.default_rng(7)
    nx, ny = grid.log_odds.shape
    walls = np.argwhere(grid.occupied())
    assert len(walls)
    for _ in range(20):
        free = np.column_stack((rng.integers(0, nx, 8), rng.integers(0, ny, 8)))
        flips = np.vstack((free, walls[rng.integers(0, len(walls), 4)]))
        flips = np.ascontiguousarray(rng.permutation(flips), dtype=np.int64)
        field = np.array(grid.likelihood_field())  # a copy, before either update
        want = _flips_by_numpy(grid, field, flips)
        grid._stale, grid._freed = None, []
        grid._apply_flips(flips)
        assert grid._field.tobytes() == field.tobytes()
        # the cells now free are kept for the field's redo near them (``refresh_freed``)
        kept = np.concatenate(grid._freed) if grid._freed else np.zeros((0, 2), np.int64)
        free = kept[grid.log_odds[kept[:, 0], kept[:, 1]] <= grid.config.occupied_threshold]
        box = None
        if len(free):
            box = (free[:, 0].min(), free[:, 0].max() + 1, free[:, 1].min(), free[:, 1].max() + 1)
        assert box == want


def test_through_and_receding_skip_only_while_no_cell_can_qualify():
    c = MotionConfig()
    grid, pose, ranges = mapped(c.through_held)  # n_updates == through_held: the last skipped
    assert grid.n_updates <= grid.config.vacated_after
    assert not grid.may_be_vacated and not grid.vacated.any()
    points = endpoints(pose, ranges, BEARINGS)
    went, crossed, since = through_readings(pose, points, ranges, RANGE_MAX, grid, c)
    # the kernel itself, asked anyway, finds nothing either
    xmin, ymin = grid.origin
    k_went, k_crossed, k_since = _through(
        *ray_arguments(pose, points, ranges, RANGE_MAX, None), grid.log_odds,
        grid.occupied_since, grid.reflections, int(grid.n_updates), int(c.through_held),
        float(grid.config.occupied_threshold), float(xmin), float(ymin), float(grid.resolution),
        float(c.through_margin), float(c.through_reach), float(c.through_offset),
        float(c.through_range), float(c.through_reflection), float(c.through_reflected),
        int(c.through_least), grid.moments, int(c.through_fresh),
    )  # fmt: skip
    assert went.tolist() == k_went.tolist() and not went.any()
    assert np.array_equal(crossed, k_crossed, equal_nan=True)
    assert since.tolist() == k_since.tolist()
    assert not receding_readings(pose, points, ranges, RANGE_MAX, grid, c).any()
    assert not _receding(
        *ray_arguments(pose, points, ranges, RANGE_MAX, None), grid.vacated, grid.occupied_since,
        int(grid.n_updates), int(c.recede_ticks), int(c.recede_hold), float(xmin), float(ymin),
        float(grid.resolution), float(c.recede_margin), float(c.recede_reach),
        float(c.recede_gap), int(c.recede_least), grid.log_odds,
        float(grid.config.occupied_threshold), int(c.recede_unseen_ticks),
        float(c.recede_unseen_reach), int(grid.config.vacated_after),
    ).any()  # fmt: skip
    grid.update(pose, ranges, BEARINGS, RANGE_MAX)  # one more: a cell may be vacated now
    assert grid.may_be_vacated
