"""The robot's body: tank-style drive through a kinematic control body with force limits."""

from __future__ import annotations

import math

import pymunk
import pytest

from sim.robot import DRIVE_FORCE, ROBOT_MASS, ROBOT_RADIUS, TURN_TORQUE, Robot
from sim.sensors import MotorCommand, Pose
from sim.world import DT, SUBSTEPS


def tick(space: pymunk.Space, robot: Robot, command: MotorCommand, ticks: int = 1) -> None:
    robot.command(command)
    for _ in range(ticks):
        robot.before_tick(DT * SUBSTEPS)
        for _ in range(SUBSTEPS):
            space.step(DT)


def test_the_joints_match_velocities_only_within_the_wheels_limits() -> None:
    space = pymunk.Space()
    robot = Robot(space, Pose(1.0, 2.0, 0.5))
    space.step(DT)  # pymunk totals the shapes' masses on the first step
    pivot, gear = robot.joints
    assert pivot.max_bias == 0.0 and gear.max_bias == 0.0
    assert pivot.max_force == DRIVE_FORCE and gear.max_force == TURN_TORQUE
    assert robot.control.body_type == pymunk.Body.KINEMATIC
    assert robot.body.mass == pytest.approx(ROBOT_MASS)
    assert robot.shape.radius == ROBOT_RADIUS
    assert robot.pose == pytest.approx((1.0, 2.0, 0.5))


def test_acceleration_is_limited_by_the_drive_force() -> None:
    space = pymunk.Space()
    robot = Robot(space, Pose(1.0, 1.0, 0.0))
    robot.command(MotorCommand(0.5, 0.0))
    robot.before_tick(0.1)
    space.step(DT)
    speed = robot.body.velocity.length
    assert 0.0 < speed <= DRIVE_FORCE / ROBOT_MASS * DT + 1e-9
    for _ in range(SUBSTEPS - 1):
        space.step(DT)
    assert robot.body.velocity.x == pytest.approx(0.5, abs=1e-6)  # within a tick


def test_an_arc_ends_where_the_arc_does() -> None:
    space = pymunk.Space()
    robot = Robot(space, Pose(0.0, 0.0, 0.0))
    tick(space, robot, MotorCommand(0.2, 0.4), ticks=40)  # 4 s of a 0.5 m radius circle
    theta = 0.4 * 4.0
    expected = (0.5 * math.sin(theta), 0.5 * (1 - math.cos(theta)))
    pose = robot.pose
    assert pose.theta == pytest.approx(theta, abs=0.01)
    assert math.dist(pose[:2], expected) < 0.01


def test_blocked_the_robot_stalls_while_its_control_body_runs_on() -> None:
    space = pymunk.Space()
    wall = pymunk.Poly(space.static_body, [(1.5, -1.0), (2.0, -1.0), (2.0, 1.0), (1.5, 1.0)])
    space.add(wall)
    robot = Robot(space, Pose(1.0, 0.0, 0.0))
    tick(space, robot, MotorCommand(0.3, 0.0), ticks=30)
    assert robot.pose.x == pytest.approx(1.5 - ROBOT_RADIUS, abs=0.005)
    assert robot.control.position.x > 1.8  # the wheels' motion: 0.9 m commanded
