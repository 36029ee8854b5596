"""Localization while the robot pushes an object: into a wall, and a light one for long, against truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.localization.localizer import Localizer, LocalizerConfig
from grounding.pipeline import Perception
from sim.scenario import scenario_from_dict
from sim.sensors import MotorCommand, Odometry, Pose
from sim.world import World


def box_ahead(kind: str, object_x: float, robot_x: float):
    """The 6 x 4 m room, the robot at mid-height facing +x, an object ahead of it on its line."""
    return scenario_from_dict(
        {
            "room": {"width": 6.0, "height": 4.0},
            "robot": {"x": robot_x, "y": 2.0, "theta": 0.0},
            "objects": [{"name": "obj", "kind": kind, "x": object_x, "y": 2.0, "theta": 0.0}],
        },
        "push-ahead.toml",
    )


def drive_straight(scenario, ticks: int, speed: float = 0.2):
    """Full pipeline, straight ahead; returns estimate errors, odometry-only errors, the object's
    travel, m."""
    world = World(scenario, seed=0)
    frame = world.reset(seed=0)
    start = world.truth().robot
    x0 = world.truth().objects["obj"].pose.x
    perception = Perception(start)
    dead_reckoning, last = start, frame.odometry
    est, odo = [], []
    for _ in range(ticks):
        pose = perception.update(frame).pose
        truth = world.truth().robot
        dead_reckoning = dead_reckoning.compose(last.pose.relative(frame.odometry.pose))
        last = frame.odometry
        est.append(math.hypot(pose.x - truth.x, pose.y - truth.y))
        odo.append(math.hypot(dead_reckoning.x - truth.x, dead_reckoning.y - truth.y))
        frame = world.step(MotorCommand(speed, 0.0))
    travel = world.truth().objects["obj"].pose.x - x0
    return np.array(est), np.array(odo), travel


def test_pushing_a_box_into_a_wall_the_estimate_holds():
    # the box is reached after ~8 s, pushed ~1 m into the far wall, then the wheels spin ~15 s;
    # the box hides the far wall and the side walls run along the push, so only odometry and
    # the box say how far the robot went (0.077 m error at contact before the push rule, 0.031
    # m with it)
    est, odo, travel = drive_straight(box_ahead("box-medium", 4.6, 2.5), 300)
    assert travel > 0.9  # it was pushed to the wall
    assert odo[-1] > 2.5  # and the wheels slipped on for metres
    assert est.max() < 0.05
    assert est[-1] < 0.03


def test_pushing_a_light_box_across_the_room_the_estimate_follows_the_robot():
    # a small box pushed 4 m to the far wall: before the push rule the estimate stuck to the
    # box and stayed at the start (4.4 m error)
    est, odo, travel = drive_straight(box_ahead("box-small", 1.5, 0.6), 400)
    assert travel > 3.5
    assert odo[-1] > 2.5
    assert est.max() < 0.10
    assert est[-1] < odo[-1] / 10


def face_scan(distance: float, walls: float = 2.0):
    """Bearings and ranges of a robot facing +x: a wide face ``distance`` ahead (readings
    within 60 degrees of ahead) and side walls at y = +-``walls``."""
    bearings = -math.pi / 2 + math.pi / 180 * np.arange(181)
    ahead = np.abs(bearings) < math.radians(60)
    side = walls / np.maximum(np.abs(np.sin(bearings)), 1e-3)
    ranges = np.where(ahead, distance / np.cos(bearings), side)
    return bearings, np.minimum(ranges, 8.0)


def test_near_readings_of_what_the_robot_pushes_do_not_hold_the_estimate():
    from grounding.map.occupancy import OccupancyGrid

    bearings, ranges = face_scan(0.3)
    grid = OccupancyGrid(center=(0.0, 0.0))
    for _ in range(5):  # the face and the walls, mapped from the start pose
        grid.update(Pose(0.0, 0.0, 0.0), ranges, bearings, 8.0)
    # odometry: 2 cm ahead; the scan: unchanged (the face moved with the robot, the side walls
    # say nothing along x)
    moved = Odometry(0.1, 0.02, 0.0, 0.0)
    pushing = Localizer(Pose(0.0, 0.0, 0.0))
    pushing.update(Odometry(0.0, 0.0, 0.0, 0.0), ranges, bearings, 8.0, grid)
    pose = pushing.update(moved, ranges, bearings, 8.0, grid)
    assert pushing.push == pytest.approx((1.0, 0.0))
    assert pose.x == pytest.approx(0.02, abs=0.002)
    # without the push rule the face holds the robot back
    old = Localizer(Pose(0.0, 0.0, 0.0), LocalizerConfig(near_weight=1.0))
    old.update(Odometry(0.0, 0.0, 0.0, 0.0), ranges, bearings, 8.0, grid)
    assert old.update(moved, ranges, bearings, 8.0, grid).x < 0.01
    # with nothing far to match (a corner, the view filled by what the robot touches), the
    # near readings count in full: the robot is taken to be blocked
    bearings, ranges = face_scan(0.3, walls=0.3)
    grid = OccupancyGrid(center=(0.0, 0.0))
    for _ in range(5):
        grid.update(Pose(0.0, 0.0, 0.0), ranges, bearings, 8.0)
    blocked = Localizer(Pose(0.0, 0.0, 0.0))
    blocked.update(Odometry(0.0, 0.0, 0.0, 0.0), ranges, bearings, 8.0, grid)
    pose = blocked.update(moved, ranges, bearings, 8.0, grid)
    assert blocked.near_fallback
    assert abs(pose.x) < 0.005
