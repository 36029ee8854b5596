"""The robot's body: a differential-drive disc driven through a kinematic control body.

The pattern is pymunk's tank example. The robot is a dynamic disc; a kinematic *control body* moves
exactly as the motors command, and a pivot joint and a gear joint tie the robot to it with
``max_bias = 0`` (match velocities, never positions) and force limits (what the wheels' traction
can deliver). So the robot follows its commands while nothing resists it, pushes an object whose
floor friction is below ``DRIVE_FORCE``, and stalls against a heavier one while its wheels, and
therefore its odometry, keep turning.
"""

from __future__ import annotations

import math

import pymunk

from sim.sensors import MotorCommand, Pose

ROBOT_RADIUS = 0.2
"""The robot's radius, m (a Magellan Pro-like disc); the laser sits at its centre."""
ROBOT_MASS = 20.0
"""The robot's mass, kg."""
DRIVE_FORCE = 120.0
"""The most force the wheels can push or brake with, N (traction of ~20 kg on rubber, with margin)."""
TURN_TORQUE = 15.0
"""The most torque the wheels can turn the robot with, N m."""
ROBOT_FRICTION = 0.4
"""Coulomb friction of the robot's bumper against objects and walls (pymunk multiplies both sides')."""


class Robot:
    """The robot in a pymunk space: its disc, its control body and the joints between them.

    Args:
        space: the space to add the robot to.
        pose: the start pose, world frame.
    """

    def __init__(self, space: pymunk.Space, pose: Pose) -> None:
        self.body = pymunk.Body()
        self.body.position = (pose.x, pose.y)
        self.body.angle = pose.theta
        self.shape = pymunk.Circle(self.body, ROBOT_RADIUS)
        self.shape.mass = ROBOT_MASS
        self.shape.friction = ROBOT_FRICTION
        self.shape.elasticity = 0.0

        self.control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.control.position = (pose.x, pose.y)
        self.control.angle = pose.theta

        # max_bias = 0: the joints only match velocities, so a blocked robot does not lunge to
        # catch up with where its control body has got to once it is freed.
        pivot = pymunk.PivotJoint(self.control, self.body, (0.0, 0.0), (0.0, 0.0))
        pivot.max_bias = 0.0
        pivot.max_force = DRIVE_FORCE
        gear = pymunk.GearJoint(self.control, self.body, 0.0, 1.0)
        gear.max_bias = 0.0
        gear.max_force = TURN_TORQUE
        self.joints = (pivot, gear)
        space.add(self.body, self.shape, self.control, pivot, gear)
        self.drive = 0.0
        self.turn = 0.0

    def command(self, command: MotorCommand) -> None:
        """Hold ``command`` (already clipped to the robot's limits) until the next one."""
        self.drive = command.drive
        if command.turn != self.turn:
            self.control.angular_velocity = command.turn
        self.turn = command.turn

    def before_tick(self, duration: float) -> None:
        """Set the control body's velocity for the coming tick of ``duration`` seconds.

        The wheels drive along the chord of the tick's arc, i.e. along the heading the robot
        will have half way through the tick (the odometry integrates the same chord): the end
        pose is the arc's, with one Python call per tick instead of one per substep.
        """
        angle = self.body.angle + 0.5 * self.turn * duration
        drive = self.drive
        self.control.velocity = (drive * math.cos(angle), drive * math.sin(angle))

    @property
    def pose(self) -> Pose:
        """The robot's true pose, world frame (heading unwrapped, as pymunk integrates it)."""
        position = self.body.position
        return Pose(float(position[0]), float(position[1]), float(self.body.angle))
