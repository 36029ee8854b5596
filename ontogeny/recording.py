"""A recorded run to replay (a text log or a ROS bag) and what its format leaves unsaid: the laser's layout.

The command line's ``--log`` / ``--bag`` and their options become one ``Recording``, checked
before any work: a text log (DP-SLAM, CARMEN) says only its beam count, so its field of view
(``--fov``) and no-return reading (``--range-max``) are given; a ROS bag's scans carry their
layout, and ``--scan-topic``, ``--odom-topic`` and ``--laser-mount`` say where to find the rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from ontogeny.options import OptionError
from sim.bag import DEFAULT_ODOM_TOPIC
from sim.replay import Replay
from sim.sensors import Pose


@dataclass(frozen=True)
class Recording:
    """A recorded run and how to read it.

    Args:
        path: the log file, or the bag (a ROS 1 ``.bag`` file or a ROS 2 bag folder).
        kind: ``"log"`` or ``"bag"``.
        fov: a log's field of view, degrees (None: 180, or what its ROBOTLASER1 records say;
            a bag's scans say theirs).
        range_max: the no-return reading, m (None: a log 8.183 or its ROBOTLASER1 records'; a
            bag the messages' own).
        scan_topic: a bag's LaserScan topic (None: its only one).
        odom_topic: a bag's ``nav_msgs/Odometry`` topic (without it: tf).
        mount: the laser's pose on the robot's base in a bag (None: from ``tf_static``).
    """

    path: Path
    kind: Literal["log", "bag"] = "log"
    fov: float | None = None
    range_max: float | None = None
    scan_topic: str | None = None
    odom_topic: str = DEFAULT_ODOM_TOPIC
    mount: Pose | None = None
    footprint: tuple[float, float, float, float] | None = None
    """The robot's body in the laser's frame, a box (xmin, ymin, xmax, ymax), m: readings in it
    are masked (``grounding.scan.SelfMaskConfig.footprint``)."""

    def body(self) -> Replay:
        """The recording as a ``Body`` (``sim.replay.Replay`` or ``sim.bag.BagReplay``)."""
        if self.kind == "bag":
            from sim.bag import BagReplay

            return BagReplay(
                self.path,
                scan_topic=self.scan_topic,
                odom_topic=self.odom_topic,
                mount=self.mount,
                range_max=self.range_max,
            )
        return Replay(self.path, fov=self.fov, range_max=self.range_max)


def parse_mount(text: str, option: str = "--laser-mount") -> Pose:
    """``"x,y,theta"`` (metres, metres, radians) as a ``Pose``.

    >>> parse_mount("0.12,0,3.14159")
    Pose(x=0.12, y=0.0, theta=3.14159)
    """
    parts = text.split(",")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise OptionError(
            f"{option} must be three finite numbers x,y,theta (m, m, rad), actual value: {text!r}"
        )
    return Pose(*values)


def parse_box(text: str, option: str = "--footprint") -> tuple[float, float, float, float]:
    """``"xmin,ymin,xmax,ymax"`` (m) as a box.

    >>> parse_box("-0.2,-0.3,0.1,0.3")
    (-0.2, -0.3, 0.1, 0.3)
    """
    try:
        values = [float(p) for p in text.split(",")]
    except ValueError:
        values = []
    if (
        len(values) != 4
        or not all(math.isfinite(v) for v in values)
        or not (values[0] < values[2] and values[1] < values[3])
    ):
        raise OptionError(
            f"{option} must be four finite numbers xmin,ymin,xmax,ymax (m) with xmin < xmax "
            f"and ymin < ymax, actual value: {text!r}"
        )
    return (values[0], values[1], values[2], values[3])


def recording_of(
    log: Path | None = None,
    bag: Path | None = None,
    *,
    fov: float | None = None,
    range_max: float | None = None,
    scan_topic: str | None = None,
    odom_topic: str | None = None,
    laser_mount: str | None = None,
    footprint: str | None = None,
) -> Recording | None:
    """The recording the command-line options name, or None for a run in the simulator.

    Raises:
        OptionError: both ``--log`` and ``--bag``, a layout option without a recording it
            applies to, or a value that breaks its rule.
    """
    if log is not None and bag is not None:
        raise OptionError(
            f"--log and --bag name one recording each: give one, actual values: {str(log)!r} "
            f"and {str(bag)!r}"
        )
    bag_only = {
        "--scan-topic": scan_topic,
        "--odom-topic": odom_topic,
        "--laser-mount": laser_mount,
    }
    if bag is None:
        given = [name for name, value in bag_only.items() if value is not None]
        if given:
            raise OptionError(f"{given[0]} applies to a ROS bag (--bag), and none is given")
    if log is None and fov is not None:
        raise OptionError(
            "--fov applies to a text log (--log): "
            + ("a bag's scans carry their layout" if bag is not None else "none is given")
        )
    if log is None and bag is None and range_max is not None:
        raise OptionError("--range-max applies to a recording (--log or --bag), and none is given")
    if fov is not None and not (math.isfinite(fov) and 0 < fov <= 360):
        raise OptionError(
            f"--fov must be a field of view of more than 0 and at most 360 degrees, "
            f"actual value: {fov:g}"
        )
    if range_max is not None and not (math.isfinite(range_max) and range_max > 0):
        raise OptionError(
            f"--range-max must be a positive number of metres, actual value: {range_max:g}"
        )
    if footprint is not None and log is None and bag is None:
        raise OptionError("--footprint applies to a recording (--log or --bag), and none is given")
    box = parse_box(footprint) if footprint is not None else None
    if log is not None:
        return Recording(log, "log", fov, range_max, footprint=box)
    if bag is not None:
        return Recording(
            bag,
            "bag",
            range_max=range_max,
            scan_topic=scan_topic,
            odom_topic=odom_topic or DEFAULT_ODOM_TOPIC,
            mount=parse_mount(laser_mount) if laser_mount is not None else None,
            footprint=box,
        )
    return None
