"""A ROS 1 or ROS 2 bag written from sensor frames with rosbags' writers (``write_bag``): what ``sim.bag`` reads.

The scans on a ``sensor_msgs/LaserScan`` topic, the base's odometry on ``/odom`` (or as ``tf``
transforms, or none), the laser's mount on ``/tf_static``. The tests write their bags with it,
and ``bench/replica.py`` the replica of a wheelchair's (``sim.replica``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from sim.sensors import Pose, SensorFrame

__all__ = ["T0", "write_bag"]

T0 = 1_700_000_000
"""The bags' clock at frame 0, s (a ROS time: seconds since 1970)."""


def _time(ts, ns: int):  # noqa: ANN001, ANN202 - rosbags' generated types
    sec, nanosec = divmod(ns, 1_000_000_000)
    return ts.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def _quaternion(ts, theta: float):  # noqa: ANN001, ANN202
    return ts.types["geometry_msgs/msg/Quaternion"](
        x=0.0, y=0.0, z=math.sin(theta / 2), w=math.cos(theta / 2)
    )


def write_bag(
    path: Path,
    frames: Sequence[SensorFrame],
    *,
    ros: int = 2,
    scan_topic: str = "/scan",
    laser_frame: str = "laser",
    odometry: str = "topic",
    mount: Pose | None = None,
    extra_scan_topics: Sequence[str] = (),
    angle_max_error: float = 0.0,
    reverse: bool = False,
    tf_type: str = "tf2_msgs/msg/TFMessage",
    odometry_from: int = 0,
    upside_down: bool = False,
) -> Path:
    """Write ``frames`` as a ROS 1 (``ros=1``, a ``.bag`` file) or ROS 2 bag (a folder).

    Args:
        path: where (a ROS 1 bag gets the suffix ``.bag``).
        frames: the scans and the odometry to write; the frames' odometry is the base's.
        ros: 1 or 2.
        scan_topic: the LaserScan topic.
        laser_frame: the scans' frame_id.
        odometry: ``"topic"`` (nav_msgs/Odometry on /odom), ``"tf"`` (odom -> base_link on /tf)
            or ``"none"``.
        mount: written to /tf_static as base_link -> laser_frame (None: no tf_static).
        extra_scan_topics: more LaserScan topics carrying the same scans.
        angle_max_error: added to each message's angle_max, rad (a layout that contradicts
            the data).
        reverse: write the beams clockwise (a negative angle_increment, as a laser mounted
            upside down reports).
        tf_type: the transforms' message type (older ROS 1 bags: ``tf/msg/tfMessage``).
        odometry_from: the first frame whose odometry is written (the odometry starts late).
        upside_down: the laser is mounted upside down (``mount`` rolled by pi in tf_static):
            it reports the beams in the opposite order.
    """
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import Writer as Writer2
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC if ros == 1 else Stores.ROS2_HUMBLE)
    if tf_type not in ts.types:  # Noetic's store lacks tf2_msgs; its definition is one line
        ts.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", tf_type))
    types = ts.types
    header_fields = types["std_msgs/msg/Header"].__dataclass_fields__
    serialize = ts.serialize_ros1 if ros == 1 else ts.serialize_cdr
    if ros == 1:
        path = path.with_suffix(".bag")
        writer = Writer1(path)
    else:
        writer = Writer2(path, version=8)

    def header(t: int, frame_id: str):  # noqa: ANN202
        extra = {"seq": 0} if "seq" in header_fields else {}
        return types["std_msgs/msg/Header"](stamp=_time(ts, t), frame_id=frame_id, **extra)

    def transform(t: int, parent: str, child: str, pose: Pose, down: bool = False):  # noqa: ANN202
        rotation = _quaternion(ts, pose.theta)
        if down:  # yaw, then a roll of pi: q = (cos(yaw/2), sin(yaw/2), 0, 0) as (x, y, z, w)
            c, s = math.cos(pose.theta / 2), math.sin(pose.theta / 2)
            rotation = types["geometry_msgs/msg/Quaternion"](x=c, y=s, z=0.0, w=0.0)
        g = types["geometry_msgs/msg/Transform"](
            translation=types["geometry_msgs/msg/Vector3"](x=pose.x, y=pose.y, z=0.0),
            rotation=rotation,
        )
        return types["geometry_msgs/msg/TransformStamped"](
            header=header(t, parent), child_frame_id=child, transform=g
        )

    scan_type = types["sensor_msgs/msg/LaserScan"]
    with writer:
        scans = [
            writer.add_connection(topic, scan_type.__msgtype__, typestore=ts)
            for topic in (scan_topic, *extra_scan_topics)
        ]
        odom = tf = None
        if odometry == "topic":
            odom = writer.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=ts)
        elif odometry == "tf":
            tf = writer.add_connection("/tf", tf_type, typestore=ts)
        if mount is not None:
            static = writer.add_connection("/tf_static", tf_type, typestore=ts)
            message = types[tf_type](
                transforms=[transform(T0 * 10**9, "base_link", laser_frame, mount, upside_down)]
            )
            writer.write(static, T0 * 10**9, serialize(message, message.__msgtype__))
        for index, frame in enumerate(frames):
            ns = t = T0 * 10**9 + round(frame.t * 1e9)
            s = frame.scan
            ranges = np.asarray(s.ranges, dtype=np.float32)
            a0, inc = float(s.angle_min), float(s.angle_increment)
            if reverse:
                ranges, a0, inc = ranges[::-1].copy(), float(s.angle_max), -inc
            if upside_down:  # a symmetric layout: the laser's beam i is the robot's beam n-1-i
                ranges = ranges[::-1].copy()
            msg = scan_type(
                header=header(t, laser_frame),
                angle_min=a0,
                angle_max=a0 + (s.n - 1) * inc + angle_max_error,
                angle_increment=inc,
                time_increment=0.0,
                scan_time=0.1,
                range_min=float(s.range_min),
                range_max=float(s.range_max),
                ranges=ranges,
                intensities=np.zeros(0, dtype=np.float32),
            )
            raw = serialize(msg, scan_type.__msgtype__)
            for connection in scans:
                writer.write(connection, ns, raw)
            o = frame.odometry
            if index < odometry_from:
                continue
            if odom is not None:
                pose = types["geometry_msgs/msg/Pose"](
                    position=types["geometry_msgs/msg/Point"](x=o.x, y=o.y, z=0.0),
                    orientation=_quaternion(ts, o.theta),
                )
                cov = np.zeros(36, dtype=np.float64)
                twist = types["geometry_msgs/msg/Twist"](
                    linear=types["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                    angular=types["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                )
                message = types["nav_msgs/msg/Odometry"](
                    header=header(t, "odom"),
                    child_frame_id="base_link",
                    pose=types["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov),
                    twist=types["geometry_msgs/msg/TwistWithCovariance"](
                        twist=twist, covariance=cov
                    ),
                )
                writer.write(odom, ns, serialize(message, message.__msgtype__))
            elif tf is not None:
                message = types[tf_type](
                    transforms=[transform(t, "odom", "base_link", Pose(o.x, o.y, o.theta))]
                )
                writer.write(tf, ns, serialize(message, message.__msgtype__))
    return path
