"""Localization where the scan constrains only some directions: a long corridor (issue 12, item 2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.localization.constraint import covariance, weak_direction
from grounding.localization.localizer import LocalizerConfig
from grounding.pipeline import PerceptionConfig
from kb.errors import ConfigurationError, PerceptionError
from ontogeny.experience import Experience
from ontogeny.experiments.perception import run_perception


def test_the_weak_direction_of_an_information_matrix():
    # side walls along x: information across (y) and in heading, next to none along x
    info = np.diag((5.0, 4e4, 2e3))
    assert np.allclose(np.abs(weak_direction(info, 2000.0)), (1.0, 0.0))
    assert weak_direction(np.diag((3e4, 4e4, 2e3)), 2000.0) is None
    # a heading coupled to x: what x is worth once the heading fits best (Schur complement)
    coupled = np.array([[3e4, 0.0, 7.7e3], [0.0, 4e4, 0.0], [7.7e3, 0.0, 2e3]])
    assert weak_direction(coupled, 2000.0) is not None
    cov = covariance(info, 1000.0, 100.0)
    assert cov[0, 0] > 30 * cov[1, 1]  # wide along the corridor: the prior alone holds it


def test_the_config_refuses_nonsense():
    with pytest.raises(ConfigurationError, match="min_information must be positive"):
        LocalizerConfig(min_information=0.0)


def test_in_a_corridor_the_estimate_says_it_leans_on_odometry_along_it():
    experience = Experience.in_world("corridor", seed=0)
    localizer = experience.perception.localizer
    weak, wide = [], []
    for _frame, _percepts, _truth in experience.run(20.0):
        if localizer.weak_direction is not None:
            weak.append(abs(localizer.weak_direction[0]))
            wide.append(localizer.covariance[0, 0] > 10 * localizer.covariance[1, 1])
    assert len(weak) > 50
    assert np.median(weak) > 0.95  # along the corridor, x
    assert np.mean(wide) > 0.9


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 2])
def test_leaning_on_odometry_keeps_the_corridor_error_down(seed):
    off = PerceptionConfig(localizer=LocalizerConfig(min_information=1e-9))
    on = run_perception("corridor", 120.0, seed=seed).score
    without = run_perception("corridor", 120.0, seed=seed, config=off).score
    # the match alone pulls the estimate back to where the map's endpoints were seen from
    assert without.loc_err_max_m > 0.4
    assert on.loc_err_max_m < 0.5 * without.loc_err_max_m
    assert on.loc_err_median_m < 0.1


def test_leaning_on_odometry_never_drives_the_estimate_into_a_mapped_wall():
    from grounding.localization.localizer import Localizer
    from sim.sensors import Pose
    from tests.grounding.mapped_wall import wall_at_x0

    grid = wall_at_x0()  # a wall at x = 0 seen from x = 1, facing it
    localizer = Localizer(Pose(0.3, 0.0, 0.0))
    # odometry says the robot backed 25 cm, through the wall's footprint margin
    got = localizer._clear_of_walls(grid, Pose(0.05, 0.0, 0.0), Pose(0.3, 0.0, 0.0))
    assert 0.14 <= got.x <= 0.3
    free = localizer._clear_of_walls(grid, Pose(0.6, 0.0, 0.1), Pose(0.8, 0.0, 0.0))
    assert free == Pose(0.6, 0.0, 0.1)  # away from walls, odometry as it is


# ---------------------------------------------------------------------------------------------
# Scripted corridor drives against the simulator's truth (the test reads truth; the pipeline never)


def corridor_x_errors(config, seed, command, ticks):
    """Drive the pipeline in ``corridor`` by ``command(k)``; the estimate's |x error| per tick
    (x runs along the corridor)."""
    from grounding.pipeline import Perception
    from sim.world import World

    world = World("corridor", seed=seed)
    frame = world.reset(seed=seed)
    perception = Perception(world.truth().robot, PerceptionConfig(localizer=config))
    errors = []
    for k in range(ticks):
        pose = perception.update(frame).pose
        errors.append(abs(pose[0] - world.truth().robot.x))
        frame = world.step(command(k))
    return np.array(errors)


@pytest.mark.parametrize("seed", [0, 1])
def test_standing_then_driving_along_the_corridor_the_estimate_follows(seed):
    from sim.sensors import MotorCommand

    def command(k):
        # 2 s still (the map's first patches: the same beams, again and again), 3 s ahead
        return MotorCommand(0.2 if 20 <= k < 50 else 0.0, 0.0)

    on = corridor_x_errors(LocalizerConfig(), seed, command, 60)
    # counting the grazing patches' tilted normals, the scan seems to pin x: the estimate
    # stayed where it stood while the robot drove 0.6 m (0.59 and 0.45 m measured)
    off = corridor_x_errors(LocalizerConfig(lines_only=False), seed, command, 60)
    assert on.max() < 0.05
    assert off.max() > 0.3


def test_the_covariance_along_the_corridor_grows_with_the_distance_driven():
    from grounding.pipeline import Perception
    from sim.sensors import MotorCommand
    from sim.world import World

    world = World("corridor", seed=0)
    frame = world.reset(seed=0)
    perception = Perception(world.truth().robot)
    localizer = perception.localizer
    spread = []
    for k in range(60):
        perception.update(frame)
        spread.append(localizer.covariance[0, 0])
        frame = world.step(MotorCommand(0.2 if k < 40 else 0.0, 0.0))
    # 0.8 m driven along x: odometry's drift, 15 % of each tick's motion, adds up
    assert localizer.weak_direction is not None
    assert localizer.drift == pytest.approx(40 * (0.15 * 0.02) ** 2, rel=0.3)
    assert spread[39] > spread[10] > spread[1]
    assert spread[-1] == pytest.approx(spread[41], rel=0.2)  # standing still, it stays


@pytest.mark.parametrize("seed", [0, 1])
def test_sliding_along_a_side_wall_the_estimate_slows_with_the_robot(seed):
    from sim.sensors import MotorCommand

    def command(k):
        # turn to about -45 degrees, then drive into the side wall and slide along it
        return MotorCommand(0.0, -0.4) if k < 20 else MotorCommand(0.2, 0.0)

    on = corridor_x_errors(LocalizerConfig(), seed, command, 160)
    off = corridor_x_errors(LocalizerConfig(blocked_min=1e9), seed, command, 160)
    # measured 0.08 / 0.10 m with the slide, 0.23 / 0.22 m taking the wheels' motion as it is
    assert on.max() < 0.12
    assert on.max() < 0.5 * off.max()


@pytest.mark.parametrize("seed", [0, 1])
def test_turning_in_place_in_the_corridor_does_not_walk_the_estimate_along_it(seed):
    from sim.sensors import MotorCommand

    def command(k):
        return MotorCommand(0.0, 0.4 if (k // 10) % 2 == 0 else -0.4)

    on = corridor_x_errors(LocalizerConfig(), seed, command, 200)
    off = corridor_x_errors(LocalizerConfig(turn_translation=0.0), seed, command, 200)
    assert on.max() < 0.01
    assert off.max() > 2 * on.max() + 0.01


def test_motion_along_the_weak_direction_when_blocked():
    from grounding.localization.localizer import motion_along
    from grounding.localization.matching import Prior
    from sim.sensors import Pose

    last = Pose(1.0, 0.3, -math.pi / 4)
    # odometry: 2 cm at -45 degrees, into a wall below (y = 0.1) that the scan holds it off
    prior = Prior(1.0 + 0.02 / math.sqrt(2), 0.3 - 0.02 / math.sqrt(2), -math.pi / 4, 1.0, 1.0)
    blocked = Pose(prior.x, 0.3, prior.theta)  # the match refused all of the motion across
    along, refused = motion_along(prior, blocked, last, (1.0, 0.0), 0.003)
    assert refused == pytest.approx(1.0)
    assert along == pytest.approx(0.02 / math.sqrt(2) * math.cos(math.pi / 4))
    # the match agreed with odometry across: nothing held it, the motion as odometry says
    free = Pose(prior.x, prior.y, prior.theta)
    assert motion_along(prior, free, last, (1.0, 0.0), 0.003) == pytest.approx((0.02 / 2**0.5, 0))
    # too little motion across to tell a wall from odometry's noise
    assert motion_along(prior, blocked, last, (1.0, 0.0), 0.05)[1] == 0.0


def test_the_config_refuses_a_negative_turn_translation():
    with pytest.raises(ConfigurationError, match="turn_translation must be >= 0"):
        LocalizerConfig(turn_translation=-0.1)
    with pytest.raises(ConfigurationError, match="drift_share must be >= 0"):
        LocalizerConfig(drift_share=-1.0)
    with pytest.raises(ConfigurationError, match="blocked_min must be positive"):
        LocalizerConfig(blocked_min=0.0)


def test_the_weak_direction_shortcut_gives_eighs_answer():
    """``weak_direction`` skips eigh only where eigh's smaller eigenvalue clears the bound too:
    random information matrices (some near the bound, some coupled to the heading) give the
    same answer as eigh on the Schur complement, and the shortcut is taken for most."""
    from grounding.localization.constraint import _surely_constrained

    rng = np.random.default_rng(4)
    skipped = 0
    for k in range(2000):
        j = rng.normal(size=(3, 3)) * rng.uniform(10.0, 300.0, size=3)
        info = j.T @ j
        if k % 2:  # a smaller eigenvalue near the bound
            hxy = info[:2, :2] - np.outer(info[:2, 2], info[2, :2]) / info[2, 2]
            values, vectors = np.linalg.eigh(hxy)
            u = vectors[:, 0]
            info[:2, :2] += (2000.0 - values[0] + rng.normal(0.0, 1e-9 * values[1])) * np.outer(
                u, u
            )
        hxy = info[:2, :2] - np.outer(info[:2, 2], info[2, :2]) / info[2, 2]
        values, vectors = np.linalg.eigh(hxy)
        expected = None if values[0] >= 2000.0 else vectors[:, 0]
        got = weak_direction(info, 2000.0)
        if expected is None:
            assert got is None
        else:
            assert got is not None and np.array_equal(got, expected)
        skipped += _surely_constrained(info, 2000.0)
        assert not _surely_constrained(info, 2000.0) or values[0] >= 2000.0
    assert skipped > 500


# ---------------------------------------------------------------------------------------------
# Surfaces mapped while the pose drifted: weighted by the drift, their spread kept, and the
# match's preference for the best-known ones (the corridor's end walls)

WALL_BEARINGS = np.radians(np.arange(-90.0, 90.5, 1.0))


def wall_ranges(distance, bearings=WALL_BEARINGS):
    """A wall x = 0 seen from ``distance`` in front of it, facing it (heading pi)."""
    c = np.cos(np.pi + bearings)
    return np.where(c < -0.2, -distance / np.minimum(c, -1e-9), 8.0).clip(max=8.0)


def wall_patch_x(grid, y=0.0):
    from grounding.map.surfaces import patch_spread, surface_near

    sv = grid.surface_view()
    found, mx, _, _, _ = surface_near(sv, 0.02, y, 0.1)
    assert found
    return mx, patch_spread(sv, 0.02, y)


@pytest.mark.parametrize("weighted", [True, False])
def test_a_wall_seen_again_from_a_drifted_pose_stays_where_a_pinned_pose_mapped_it(weighted):
    from grounding.map.occupancy import OccupancyGrid
    from sim.sensors import Pose

    grid = OccupancyGrid(center=(1.0, 0.0))
    for _ in range(10):  # pinned: the pose is known
        grid.update(Pose(1.0, 0.0, np.pi), wall_ranges(1.0), WALL_BEARINGS, 8.0)
    # odometry drifted 4 cm along x, where the scan could not pin it (drift sigma 3 cm)
    weak = (1.0, 0.0, 0.03**2) if weighted else None
    for _ in range(30):
        grid.update(Pose(1.04, 0.0, np.pi), wall_ranges(1.0), WALL_BEARINGS, 8.0, None, weak)
    x, spread = wall_patch_x(grid)
    if weighted:
        # 10 endpoints at weight 1 against 30 at 0.1: the wall stays within a centimetre
        assert abs(x) < 0.012
        assert 0.1 * 0.03**2 < spread < 0.5 * 0.03**2
    else:
        assert x > 0.025  # the map follows the drift
        assert spread == 0.0


def test_a_wall_mapped_only_from_a_drifted_pose_has_that_spread():
    from grounding.map.occupancy import OccupancyGrid
    from sim.sensors import Pose

    grid = OccupancyGrid(center=(1.0, 0.0))
    for _ in range(10):
        grid.update(
            Pose(1.0, 0.0, np.pi), wall_ranges(1.0), WALL_BEARINGS, 8.0, None, (1.0, 0.0, 4e-4)
        )
    x, spread = wall_patch_x(grid)
    assert abs(x) < 0.01  # alone, where it was seen
    assert spread == pytest.approx(4e-4, rel=0.05)  # the wall's normal is along the drift
    # a side wall (normal across the drift) keeps full weight and no spread
    side = OccupancyGrid(center=(0.0, 1.0))
    for _ in range(10):
        side.update(
            Pose(0.0, 1.0, -np.pi / 2), wall_ranges(1.0), WALL_BEARINGS, 8.0, None, (1.0, 0.0, 4e-4)
        )
    from grounding.map.surfaces import patch_spread

    assert patch_spread(side.surface_view(), 0.0, 0.01) < 1e-6
    with pytest.raises(PerceptionError, match="weak must be finite"):
        side.update(Pose(0.0, 1.0, 0.0), wall_ranges(1.0), WALL_BEARINGS, 8.0, None, (1, 0, -1))


def test_the_match_follows_the_best_known_part_of_a_wall_along_the_drift():
    from grounding.localization.matching import GaussNewton, Prior, ScanPoints, surface_match
    from grounding.map.occupancy import OccupancyGrid
    from sim.sensors import Pose

    # a wall x = 0: its lower half mapped from a known pose, its upper half first seen from a
    # pose odometry had drifted 5 cm along x (mapped 5 cm off, with that drift's spread)
    lower = WALL_BEARINGS > 0.0  # facing -x, positive bearings look to -y
    grid = OccupancyGrid(center=(1.0, 0.0))
    for _ in range(10):
        grid.update(
            Pose(1.0, 0.0, np.pi), np.where(lower, wall_ranges(1.0), 8.0), WALL_BEARINGS, 8.0
        )
        grid.update(
            Pose(1.05, 0.0, np.pi), np.where(lower, 8.0, wall_ranges(1.0)), WALL_BEARINGS, 8.0,
            None, (1.0, 0.0, 0.04**2),
        )  # fmt: skip
    ranges = wall_ranges(1.0)
    ok = ranges < 8.0
    px, py = ranges[ok] * np.cos(WALL_BEARINGS[ok]), ranges[ok] * np.sin(WALL_BEARINGS[ok])
    points = ScanPoints(px, py, np.ones(px.size), np.zeros(px.size), np.zeros(px.size))
    gn = GaussNewton(scale=0.02, range_sigma=0.03, iterations=10, tolerance=1e-5, gate=0.1)
    start = (1.03, 0.0, np.pi)
    prior = Prior(*start, w_xy=100.0, w_theta=100.0, push_x=0.0, push_y=0.0)
    drifted = surface_match(grid.surface_view(), points, *start, prior, gn, 1.0, 0.0)
    plain = surface_match(grid.surface_view(), points, *start, prior, gn)
    assert abs(drifted[0] - 1.0) < 0.01  # the known half wins
    assert abs(plain[0] - 1.0) > 1.5 * abs(drifted[0] - 1.0)  # without it, between the two


def test_a_wall_first_seen_while_the_pose_drifted_does_not_make_the_estimate_certain():
    from grounding.pipeline import Perception
    from sim.sensors import MotorCommand
    from sim.world import World

    # in the corridor, facing east: drive 1.6 m (odometry drifts along x, the side walls say
    # nothing of it), then turn in place to face the west end wall, never seen before
    world = World("corridor", seed=0)
    frame = world.reset(seed=0)
    perception = Perception(world.truth().robot)
    localizer = perception.localizer
    drift = []
    for k in range(170):
        perception.update(frame)
        drift.append(localizer.drift)
        turn = MotorCommand(0.0, 0.4 if k < 160 else 0.0)  # about pi, then still
        frame = world.step(MotorCommand(0.2, 0.0) if k < 80 else turn)
    assert math.cos(world.truth().robot.theta) < -0.9  # facing west
    assert localizer.weak_direction is None  # the end wall pins the pose now ...
    # ... but it was mapped where the drifted estimate put it: the estimate is known along x
    # no better than when it first saw it (the drift is the wall's spread, not 0)
    assert localizer.drift > 0.5 * drift[79] > 0
    assert localizer.covariance[0, 0] > 0.5 * drift[79]
    assert localizer.drift_direction is not None and abs(localizer.drift_direction[0]) > 0.95
