"""Pose simulation: sampled poses, predicted percepts, kept where the whole context holds."""

from __future__ import annotations

import math

import pytest

from planner.backchain import LINE_DEGREES
from planner.paper_actions import APPROACH, PUSH
from planner.pose_simulation import DiscPredictor, simulate_poses
from sim.sensors import Pose


def test_the_disc_predictor_gives_the_bearing_and_the_nearest_range():
    p = DiscPredictor().predict(Pose(0.0, 0.0, 0.0), (1.0, 1.0), 0.2)
    assert p["angle"] == pytest.approx(135.0)
    assert p["dist"] == pytest.approx(math.sqrt(2) - 0.2)
    assert DiscPredictor().predict(Pose(0.0, 0.0, 0.0), (-1.0, 0.1), 0.2) is None  # behind


def test_push_poses_are_behind_the_object_facing_the_goal_with_the_context_holding():
    sim = simulate_poses(
        PUSH, Pose(5.0, 3.0, 0.0), (2.0, 2.0), 0.2, target=(4.0, 2.0), band=0.04, rng=1
    )
    assert sim.sampled > 100 and len(sim.kept) > 5
    for c in sim.kept:
        assert c.pose.x < 2.0  # behind the object, seen from the goal
        way = math.atan2(2.0 - c.pose.y, 2.0 - c.pose.x)  # robot centre through the object
        assert abs(way) <= math.radians(LINE_DEGREES / 2) + 1e-9  # the push's way at the goal
        assert c.predicted["dist"] <= 0.22 and 77 <= c.predicted["angle"] <= 112
        assert all(check.holds for check in c.checks)
    assert sim.kept[0].slack >= min(c.slack for c in sim.kept)


def test_the_line_precondition_is_the_objects_way_not_the_heading():
    """A push moves the object along the line from the robot's centre through it (the push law
    holds it straight ahead): a pose off that line fails whatever its heading."""
    sim = simulate_poses(
        PUSH, Pose(5.0, 3.0, 0.0), (2.0, 2.0), 0.2, target=(4.0, 2.0), band=0.04, rng=3
    )
    ways = [math.atan2(2.0 - c.pose.y, 2.0 - c.pose.x) for c in sim.kept]
    assert sim.kept and all(abs(w) <= math.radians(LINE_DEGREES / 2) + 1e-9 for w in ways)
    # Headings may differ from the way as far as the context's angle window lets them.
    assert max(abs(c.pose.theta - w) for c, w in zip(sim.kept, ways, strict=True)) > math.radians(3)


def test_the_same_seed_gives_the_same_poses():
    a = simulate_poses(
        PUSH, Pose(5.0, 3.0, 0.0), (2.0, 2.0), 0.2, target=(4.0, 2.0), band=0.04, rng=7
    )
    b = simulate_poses(
        PUSH, Pose(5.0, 3.0, 0.0), (2.0, 2.0), 0.2, target=(4.0, 2.0), band=0.04, rng=7
    )
    assert [c.pose for c in a.kept] == [c.pose for c in b.kept]


def test_no_pose_fits_and_the_reason_names_the_context():
    sim = simulate_poses(
        PUSH,
        Pose(5.0, 3.0, 0.0),
        (2.0, 2.0),
        0.2,
        target=(4.0, 2.0),
        band=0.04,
        fits=lambda p: p.x > 2.0,
        rng=1,
    )
    assert sim.kept == ()
    assert sim.reason == (
        f"none of {sim.sampled} simulated poses satisfies the whole context (dist <= 0.22, angle >= 77, "
        "angle <= 112) with the heading pointing at the goal"
    )


def test_a_scalar_context_is_simulated_around_the_object():
    sim = simulate_poses(APPROACH, Pose(0.0, 0.0, 0.0), (2.0, 2.0), 0.2, rng=3)
    assert sim.kept
    for c in sim.kept:
        assert c.predicted["dist"] >= 0.43 and 69 <= c.predicted["angle"] <= 132


def test_the_map_predictor_sees_the_object_where_the_map_does_not_hide_it():
    from grounding.map.occupancy import GridConfig, OccupancyGrid
    from planner.pose_simulation import MapPredictor
    from sim.sensors import LaserScan

    grid = OccupancyGrid(GridConfig(), center=(2.0, 2.0))
    bearings = LaserScan(0.0, [8.0] * 181).bearings()
    predictor = MapPredictor(grid, bearings, 8.0)
    seen = predictor.predict(Pose(0.0, 2.0, 0.0), (2.0, 2.0), 0.2)
    assert seen is not None
    assert seen["angle"] == pytest.approx(90.0, abs=0.5)
    assert seen["dist"] == pytest.approx(1.8, abs=0.01)
    assert predictor.predict(Pose(0.0, 2.0, math.pi), (2.0, 2.0), 0.2) is None  # behind the laser
