"""No-return readings clear space up to a configured range, as weaker evidence (issue 12, item 1)."""

from __future__ import annotations

import numpy as np
import pytest

from grounding.map.occupancy import GridConfig, OccupancyGrid
from grounding.objects.motion import MotionConfig
from grounding.pipeline import PerceptionConfig
from kb.errors import ConfigurationError
from ontogeny.experiments.perception import run_perception
from sim.sensors import RANGE_MAX, Pose

BEARINGS = np.radians(np.arange(-90.0, 90.5, 1.0))
HERE = Pose(0.0, 0.0, 0.0)


def cell(grid: OccupancyGrid, x: float, y: float) -> tuple[int, int]:
    i, j = grid.world_to_cell(np.array([[x, y]]))[0]
    return int(i), int(j)


def test_a_no_return_clears_its_ray_up_to_the_range_weakly():
    grid = OccupancyGrid(center=(0.0, 0.0))
    nothing = np.full(BEARINGS.size, float(RANGE_MAX))
    grid.update(HERE, nothing, BEARINGS, RANGE_MAX)
    c = grid.config
    near = grid.log_odds[cell(grid, 3.0, 0.0)]
    assert near == pytest.approx(c.l_free_no_return)  # weaker than a return's l_free
    assert c.l_free < c.l_free_no_return < 0
    assert grid.log_odds[cell(grid, 6.9, 0.0)] < 0  # up to no_return_range (7 m)
    assert grid.log_odds[cell(grid, 7.3, 0.0)] == 0  # and no farther
    for _ in range(20):
        grid.update(HERE, nothing, BEARINGS, RANGE_MAX)
    assert grid.ever_clear_at(np.array([[2.0, 0.0], [1.2, 1.6]])).all()  # within dense range


def test_no_return_range_zero_turns_it_off():
    grid = OccupancyGrid(GridConfig(no_return_range=0.0), center=(0.0, 0.0))
    grid.update(HERE, np.full(BEARINGS.size, float(RANGE_MAX)), BEARINGS, RANGE_MAX)
    assert not grid.log_odds.any()


def test_dropouts_in_front_of_a_wall_do_not_wear_it_down():
    grid = OccupancyGrid(center=(0.0, 0.0))
    wall = np.where(np.cos(BEARINGS) > 0.5, 3.0 / np.maximum(np.cos(BEARINGS), 1e-9), RANGE_MAX)
    wall = np.minimum(wall, RANGE_MAX)
    for _ in range(10):
        grid.update(HERE, wall, BEARINGS, RANGE_MAX)
    ahead = cell(grid, 3.0, 0.0)
    assert grid.log_odds[ahead] > grid.config.occupied_threshold
    dropouts = wall.copy()
    dropouts[85:96] = RANGE_MAX  # the beams ahead return nothing, again and again
    for _ in range(200):
        grid.update(HERE, dropouts, BEARINGS, RANGE_MAX)
    assert grid.log_odds[ahead] > grid.config.occupied_threshold
    assert not grid.ever_clear[ahead]


def test_the_config_refuses_nonsense():
    with pytest.raises(ConfigurationError, match="no_return_range"):
        GridConfig(no_return_range=-1.0)
    with pytest.raises(ConfigurationError, match="l_free_no_return must be negative"):
        GridConfig(l_free_no_return=0.1)


@pytest.fixture(scope="module")
def hall_runs():
    off = PerceptionConfig(
        grid=GridConfig(no_return_range=0.0), motion=MotionConfig(no_return_range=0.0)
    )
    return run_perception("hall", 90.0, seed=0), run_perception("hall", 90.0, seed=0, config=off)


def test_objects_placed_in_open_space_are_tracked(hall_runs):
    # the hall's far walls lie beyond range from where the robot babbles: without the
    # no-returns, the open floor 4 to 7 m ahead is never seen clear and the objects placed
    # there join the static map
    on, off = hall_runs
    assert on.score.detection_pairs > 300
    assert on.score.detection_recall >= 0.95
    assert off.score.detection_recall < 0.5


def test_walls_beyond_range_stay_static(hall_runs):
    on, _ = hall_runs
    assert on.score.spurious_trackers == 0
    assert on.dynamic_share < 0.05  # the placed objects' readings, and nothing of the walls


@pytest.mark.parametrize(
    ("reading", "clears"),
    [
        (np.inf, True),  # REP 117: no return within range
        (float(RANGE_MAX), True),  # at range_max: the same
        (np.nan, False),  # an erroneous reading
        (-np.inf, False),  # too close to measure
        (0.0, False),  # a driver's "no reading", or the robot's own body
        (-1.0, False),
    ],
)
def test_rep117_a_reading_clears_only_when_it_is_a_no_return(reading: float, clears: bool):
    # The grid sees the raw reading: +inf and range_max clear their ray (weakly), NaN, -inf
    # and readings at most 0 neither clear nor mark.
    grid = OccupancyGrid(center=(0.0, 0.0))
    grid.update(HERE, np.full(BEARINGS.size, reading), BEARINGS, RANGE_MAX)
    ahead = grid.log_odds[cell(grid, 3.0, 0.0)]
    if clears:
        assert ahead == pytest.approx(grid.config.l_free_no_return)
    else:
        assert not grid.log_odds.any()
        assert not grid.ever_clear.any()


@pytest.mark.parametrize("raw", [np.nan, -np.inf, 0.0, 0.01])
def test_rep117_an_invalid_reading_after_cleaning_leaves_the_map_alone(raw: float):
    # The perceiver's path: the cleaned scan (0.01 m is below the laser's range_min).
    from grounding.scan import clean_ranges
    from sim.sensors import RANGE_MIN

    clean = clean_ranges(np.full(BEARINGS.size, raw), RANGE_MIN, RANGE_MAX)
    grid = OccupancyGrid(center=(0.0, 0.0))
    grid.update(HERE, clean, BEARINGS, RANGE_MAX)
    assert not grid.log_odds.any()


def test_rep117_an_invalid_beam_is_neither_a_return_nor_dynamic():
    from grounding.objects.snapshots import dynamic_readings, endpoints

    grid = OccupancyGrid(center=(0.0, 0.0))
    for _ in range(30):  # open floor all round, seen clear
        grid.update(HERE, np.full(BEARINGS.size, 2.5), BEARINGS, RANGE_MAX)
    ranges = np.full(BEARINGS.size, 1.0)  # something inside the clear floor ...
    ranges[:90] = 0.0  # ... and half the beams invalid (the laser's own position)
    points = endpoints(HERE, ranges, BEARINGS)
    dynamic = dynamic_readings(points, ranges, RANGE_MAX, grid)
    assert dynamic[100:170].all()
    assert not dynamic[:90].any()
