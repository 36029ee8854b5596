"""The data that crosses from the world to the robot's mind: scans, odometry, commands, frames.

Grounding and planning see the world only through these types, so they run unchanged on the
simulator, on a recorded log or on a real robot. Field names follow ROS (``sensor_msgs/LaserScan``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

TICK = 0.1
"""Seconds between two senses-and-acts of the robot (10 Hz)."""

N_BEAMS = 181
ANGLE_MIN = -math.pi / 2
ANGLE_INCREMENT = math.pi / 180
RANGE_MIN = 0.02
RANGE_MAX = 8.0

MAX_DRIVE = 0.5
"""The robot's fastest forward or backward speed, m/s; faster commands are clipped to it."""
MAX_TURN = 1.0
"""The robot's fastest turn, rad/s; faster commands are clipped to it."""


def wrap_angle(angle: float) -> float:
    """``angle`` wrapped into [-pi, pi), rad.

    >>> round(wrap_angle(3 * math.pi / 2), 6) == round(-math.pi / 2, 6)
    True
    """
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


class Pose(NamedTuple):
    """A planar pose: position in metres, heading in radians counter-clockwise from +x.

    The one SE(2) algebra of the project: a pose is also the rigid transform from its own frame
    to its parent's (a robot's pose maps points seen by the robot into the map). Composition,
    inversion, relative poses and points into and out of a frame are methods here, so odometry,
    localization, shapes (Eq 12), object pose (Eq 14), pose simulation and the scorers share them.

    >>> a = Pose(1.0, 2.0, math.pi / 2)
    >>> a.compose(Pose(1.0, 0.0, 0.0))  # one metre ahead of a, which faces +y
    Pose(x=1.0, y=3.0, theta=1.5707963267948966)
    >>> p = a.compose(a.inverse())
    >>> [round(v, 12) for v in p]
    [0.0, 0.0, 0.0]
    """

    x: float
    y: float
    theta: float

    @classmethod
    def identity(cls) -> Pose:
        """The pose of a frame in itself."""
        return cls(0.0, 0.0, 0.0)

    def compose(self, other: Pose) -> Pose:
        """``other``, given in this pose's frame, expressed in this pose's parent frame (self (+) other)."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            wrap_angle(self.theta + other.theta),
        )

    def inverse(self) -> Pose:
        """The parent frame's pose seen from this one: ``a.compose(a.inverse())`` is the identity."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose(-c * self.x - s * self.y, s * self.x - c * self.y, wrap_angle(-self.theta))

    def relative(self, other: Pose) -> Pose:
        """``other`` (in the parent frame) seen from this pose: ``self.inverse().compose(other)``.

        For two odometry readings, ``before.relative(after)`` is the motion in ``before``'s own
        frame (dx ahead, dy left, dtheta).
        """
        dx, dy = other.x - self.x, other.y - self.y
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose(c * dx + s * dy, -s * dx + c * dy, wrap_angle(other.theta - self.theta))

    def to_world(self, points: np.ndarray) -> np.ndarray:
        """(n, 2) points given in this pose's frame, in the parent frame (float64[n, 2])."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        c, s = math.cos(self.theta), math.sin(self.theta)
        out = np.empty_like(pts)
        out[:, 0] = self.x + c * pts[:, 0] - s * pts[:, 1]
        out[:, 1] = self.y + s * pts[:, 0] + c * pts[:, 1]
        return out

    def to_local(self, points: np.ndarray) -> np.ndarray:
        """(n, 2) points given in the parent frame, in this pose's frame (float64[n, 2])."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        c, s = math.cos(self.theta), math.sin(self.theta)
        dx = pts[:, 0] - self.x
        dy = pts[:, 1] - self.y
        out = np.empty_like(pts)
        out[:, 0] = c * dx + s * dy
        out[:, 1] = -s * dx + c * dy
        return out


@dataclass(frozen=True, eq=False)
class LaserScan:
    """One sweep of the planar laser.

    Beam ``i`` has bearing ``angle_min + i * angle_increment`` about the robot's heading: with the
    defaults, index 0 is the robot's right, 90 straight ahead, 180 its left. A beam that hits
    nothing reads ``range_max``. The ranges are kept as the sensor gave them (a recorded log may
    hold NaN or out-of-range values); cleaning them is the perceiver's job.

    Args:
        t: time of the sweep, s.
        ranges: float32 array of ``n`` ranges, m.
    """

    t: float
    ranges: np.ndarray
    angle_min: float = ANGLE_MIN
    angle_increment: float = ANGLE_INCREMENT
    range_min: float = RANGE_MIN
    range_max: float = RANGE_MAX

    def __post_init__(self) -> None:
        ranges = np.asarray(self.ranges, dtype=np.float32)
        if ranges.ndim != 1 or ranges.size == 0:
            raise ValueError(
                f"a scan's ranges must be a non-empty 1-D array, actual shape: {ranges.shape}"
            )
        if not (self.range_max > self.range_min >= 0):
            raise ValueError(
                f"a scan needs range_max > range_min >= 0, actual values: "
                f"range_min={self.range_min}, range_max={self.range_max}"
            )
        ranges.flags.writeable = False
        object.__setattr__(self, "ranges", ranges)

    @classmethod
    def trusted(
        cls,
        t: float,
        ranges: np.ndarray,
        angle_min: float,
        angle_increment: float,
        range_min: float,
        range_max: float,
    ) -> LaserScan:
        """A scan whose ranges a sensor model made: a non-empty 1-D float32 array, and a
        config that has already checked ``range_max > range_min >= 0``; held as given (made
        read-only), without the constructor's checks, which cost more than the sweep's
        Python does."""
        ranges.flags.writeable = False
        scan = object.__new__(cls)
        scan.__dict__.update(
            t=t,
            ranges=ranges,
            angle_min=angle_min,
            angle_increment=angle_increment,
            range_min=range_min,
            range_max=range_max,
        )
        return scan

    @property
    def n(self) -> int:
        """The number of beams."""
        return int(self.ranges.size)

    @property
    def angle_max(self) -> float:
        return self.angle_min + (self.n - 1) * self.angle_increment

    def bearings(self) -> np.ndarray:
        """Each beam's bearing about the heading, rad (float64[n])."""
        return self.angle_min + self.angle_increment * np.arange(self.n, dtype=np.float64)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, LaserScan):
            return NotImplemented
        return (
            self.t == other.t
            and self.angle_min == other.angle_min
            and self.angle_increment == other.angle_increment
            and self.range_min == other.range_min
            and self.range_max == other.range_max
            and np.array_equal(self.ranges, other.ranges, equal_nan=True)
        )

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True)
class Odometry:
    """The wheels' account of the robot's motion: a cumulative pose in the odometry frame.

    The odometry frame starts wherever the wheels say it does (a log's start is arbitrary); only
    differences between two readings mean anything. On the simulator, the wheels over-report when
    the robot is blocked and slips.
    """

    t: float
    x: float
    y: float
    theta: float

    @property
    def pose(self) -> Pose:
        return Pose(self.x, self.y, self.theta)


@dataclass(frozen=True)
class MotorCommand:
    """A differential-drive command: ``drive`` forward speed in m/s, ``turn`` in rad/s (CCW > 0).

    Non-finite values are a ``ValueError``. Values beyond the robot's limits are clipped on
    construction to ``[-MAX_DRIVE, MAX_DRIVE]`` and ``[-MAX_TURN, MAX_TURN]``, as a motor
    controller saturates: ``MotorCommand(3.0, 0.0).drive == MAX_DRIVE``.

    >>> MotorCommand(0.2, -0.4)
    MotorCommand(drive=0.2, turn=-0.4)
    >>> MotorCommand(9.0, 0.0).drive
    0.5
    """

    drive: float = 0.0
    turn: float = 0.0

    def __post_init__(self) -> None:
        for name in ("drive", "turn"):
            value = getattr(self, name)
            if not isinstance(value, (int, float, np.floating, np.integer)) or not math.isfinite(
                value
            ):
                raise ValueError(
                    f"a motor command's {name} must be a finite number, actual value: {value!r}"
                )
        object.__setattr__(self, "drive", float(min(max(self.drive, -MAX_DRIVE), MAX_DRIVE)))
        object.__setattr__(self, "turn", float(min(max(self.turn, -MAX_TURN), MAX_TURN)))

    @property
    def is_stop(self) -> bool:
        return self.drive == 0.0 and self.turn == 0.0


STOP = MotorCommand(0.0, 0.0)


@dataclass(frozen=True)
class SensorFrame:
    """What the robot senses at one tick, and the command in force while it was sensed."""

    t: float
    scan: LaserScan
    odometry: Odometry
    command: MotorCommand = field(default=STOP)


@runtime_checkable
class Body(Protocol):
    """Anything the robot's mind can drive: the simulator, a recorded log, a real robot.

    Follows Gymnasium's shape: ``reset`` seeds the body's own random generator and returns the
    first frame; ``step`` holds a command for one tick (``TICK`` seconds) and returns the next.
    """

    def reset(self, *, seed: int | None = None) -> SensorFrame: ...

    def step(self, command: MotorCommand) -> SensorFrame: ...
