"""A ROS 1 or ROS 2 bag played back as a ``Body``: its laser scans with the odometry at each scan.

Read with the ``rosbags`` package (``AnyReader``: ROS 1 ``.bag`` files, ROS 2 bag folders in
SQLite or MCAP storage):

- the scans: ``sensor_msgs/LaserScan`` messages of one topic (``scan_topic``; by default the bag's
  only LaserScan topic). Their layout is the message's own (angle_min, angle_increment,
  range_min, range_max), the same for every message of the topic; a negative increment (a laser
  mounted upside down) is turned into the same beams in counter-clockwise order. A scan's time is
  its header stamp (the bag's record time where the stamp is zero);
- the odometry: ``nav_msgs/Odometry`` on ``odom_topic`` (default ``/odom``), else the ``tf``
  transforms to the robot's base frame (the parent of the laser's frame in ``tf_static``),
  interpolated to each scan's time; scans before the first or after the last odometry are left
  out. A bag with neither (a laser-only recording) still plays: its frames' odometry stands
  still at the mount, and ``BagContents.has_odometry`` says so (the perceiver then predicts
  each pose from its own last motion: ``grounding.pipeline.PerceptionConfig.motion_prior``);
- the laser's mount on the base: the ``mount`` given, else the ``tf_static`` chain from the
  base to the scans' ``frame_id`` (or, in an old ROS 1 bag, the one fixed transform to it on
  ``tf``), else none (the laser at the base's origin). A laser mounted upside down in
  ``tf_static`` (its z axis pointing down) has its beams mirrored into the base's sense of
  turning. The perception
  pipeline takes the laser at the robot's centre, so each frame's odometry is the laser's pose
  (the base's odometry composed with the mount).

Frame ``k`` is at ``t`` = its scan's time minus the first kept scan's. Ranges are kept as
recorded (inf, NaN and all): cleaning them is the perceiver's job. A bag that cannot be read,
lacks the named topic (an odometry topic given by name included) or has no scans is a
``LogFormatError``; a scan whose layout
contradicts its data or the topic's first scan is a ``LayoutError``; each names what was wrong.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from sim.errors import LayoutError, LogFormatError
from sim.replay import Replay
from sim.sensors import LaserScan, Odometry, Pose, SensorFrame

LASER_SCAN = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
TF = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
"""The transform messages: ROS 2's and Noetic's, and older ROS 1's (the same fields)."""
DEFAULT_ODOM_TOPIC = "/odom"
_BEAM_SLACK = 1
"""Beams by which a message's count may differ from (angle_max - angle_min) / angle_increment + 1:
drivers round angle_max either way."""


@dataclass(frozen=True)
class BagContents:
    """What ``read_bag`` found: the frames and where each part came from (for summaries)."""

    frames: tuple[SensorFrame, ...]
    scan_topic: str
    odometry: str
    """``/odom`` (the topic), ``tf: odom -> base_link`` or ``NO_ODOMETRY``."""
    mount: Pose
    mount_source: str
    """``given``, ``tf: base_link -> laser`` (from ``tf_static``, or a fixed transform on ``tf``)
    or ``none found (identity)``."""
    dropped: int
    """Scans left out: before the first or after the last odometry."""

    @property
    def has_odometry(self) -> bool:
        """Whether the frames' odometry is the robot's (else it stands still at the mount)."""
        return self.odometry != NO_ODOMETRY


NO_ODOMETRY = "none (scan matching alone)"
"""``BagContents.odometry`` of a bag with neither an odometry topic nor a tf to the base."""


def _stamp(header: Any, recorded_ns: int) -> int:
    """A header's stamp in integer nanoseconds (float seconds since 1970 lose a microsecond)."""
    stamp = header.stamp
    ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
    return ns if ns > 0 else int(recorded_ns)


def _yaw(q: Any) -> float:
    """The heading of a quaternion (rotation about z), rad."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _pose_of(transform: Any) -> Pose:
    """A ``geometry_msgs/Transform`` as a planar pose."""
    return Pose(
        float(transform.translation.x), float(transform.translation.y), _yaw(transform.rotation)
    )


def _upside_down(transform: Any) -> bool:
    """Whether a transform turns its child's z axis downwards (a laser mounted upside down: its
    counter-clockwise is the parent's clockwise)."""
    q = transform.rotation
    return 1.0 - 2.0 * (q.x * q.x + q.y * q.y) < 0.0


def _mirrored(pose: Pose) -> Pose:
    """A planar pose seen in a frame turned upside down (y and turns change sign)."""
    return Pose(pose.x, -pose.y, -pose.theta)


def _open(path: Path) -> Any:
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.typesys import Stores, get_typestore

    if (path.name == "metadata.yaml" or path.suffix in (".db3", ".mcap")) and (
        path.parent / "metadata.yaml"
    ).is_file():
        path = path.parent  # a ROS 2 bag is its folder (metadata.yaml and its storage files)
    if not path.exists():
        raise LogFormatError(f"cannot read the bag {path}: no such file or folder")
    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.LATEST))
        reader.open()
    except (AnyReaderError, OSError, ValueError, KeyError) as error:
        raise LogFormatError(f"cannot read the bag {path}: {error}") from None
    return reader


def _choose_scan_topic(path: Path, topics: dict[str, Any], scan_topic: str | None) -> str:
    scans = sorted(name for name, info in topics.items() if info.msgtype == LASER_SCAN)
    listed = ", ".join(scans) if scans else "none"
    if scan_topic is None:
        if len(scans) != 1:
            raise LogFormatError(
                f"{path}: the bag must have exactly one {LASER_SCAN} topic unless one is named "
                f"(--scan-topic), actual LaserScan topics: {listed}"
            )
        return scans[0]
    if scan_topic not in topics:
        raise LogFormatError(
            f"{path}: the bag has no topic {scan_topic!r}; its LaserScan topics: {listed}"
        )
    if topics[scan_topic].msgtype != LASER_SCAN:
        raise LogFormatError(
            f"{path}: the topic {scan_topic!r} must hold {LASER_SCAN} messages, actual type: "
            f"{topics[scan_topic].msgtype}"
        )
    return scan_topic


class _Layout:
    """The scan topic's layout, from its first message; later messages must have it."""

    def __init__(self, path: Path, topic: str) -> None:
        self.path, self.topic = path, topic
        self.first: tuple[int, float, float, float, float] | None = None

    def scan(self, index: int, t: float, msg: Any, range_max: float | None) -> LaserScan:
        # A copy: the message's array is an unaligned view into the bag's buffer (slower for
        # the compiled kernels, and it would keep the whole message alive).
        ranges = np.array(msg.ranges, dtype=np.float32)
        n = int(ranges.size)
        a0, a1, inc = float(msg.angle_min), float(msg.angle_max), float(msg.angle_increment)
        where = f"{self.path}: {self.topic} message {index} (stamp {t:.6f} s)"
        if n < 2 or not (math.isfinite(a0) and math.isfinite(a1) and math.isfinite(inc)):
            raise LayoutError(
                f"{where}: a scan needs at least 2 beams and finite angles, actual: {n} beams, "
                f"angle_min={a0:g}, angle_max={a1:g}, angle_increment={inc:g}"
            )
        expected = (a1 - a0) / inc + 1 if inc != 0 else math.inf
        if abs(n - expected) > _BEAM_SLACK + 1e-6:
            raise LayoutError(
                f"{where}: the layout contradicts the data: angle_min={a0:g}, angle_max={a1:g}, "
                f"angle_increment={inc:g} rad give {expected:.6g} beams, actual ranges: {n}"
            )
        if inc < 0:  # counter-clockwise order, as the perceiver's bearings run
            ranges = ranges[::-1].copy()
            a0, inc = a0 + (n - 1) * inc, -inc
        r_min = float(msg.range_min)
        r_max = float(msg.range_max) if range_max is None else float(range_max)
        layout = (n, a0, inc, r_min, r_max)
        if self.first is None:
            self.first = layout
        elif not (
            n == self.first[0]
            and all(
                math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-9)
                for a, b in zip(layout[1:], self.first[1:], strict=True)
            )
        ):
            raise LayoutError(
                f"{where}: a scan's layout must be the topic's first one ({_describe(self.first)}), "
                f"actual layout: {_describe(layout)}"
            )
        try:
            return LaserScan(t, ranges, a0, inc, r_min, r_max)
        except ValueError as error:
            raise LayoutError(f"{where}: {error}") from None


def _describe(layout: tuple[int, float, float, float, float]) -> str:
    n, a0, inc, r_min, r_max = layout
    return (
        f"{n} beams from {math.degrees(a0):g} degrees, {math.degrees(inc):g} degree(s) apart, "
        f"ranges {r_min:g} to {r_max:g} m"
    )


def _static_chain(static: dict[str, tuple[str, Pose, bool]], frame: str) -> tuple[str, Pose, bool]:
    """The root of ``frame``'s static tf chain, ``frame``'s pose in it, and whether ``frame`` is
    upside down in it."""
    pose, flipped, seen = Pose.identity(), False, {frame}
    while frame in static:
        parent, link, down = static[frame]
        pose = link.compose(_mirrored(pose) if down else pose)
        flipped ^= down
        frame = parent
        if frame in seen:  # a cycle in the tree: stop where it closes
            break
        seen.add(frame)
    return frame, pose, flipped


def read_bag(
    path: str | PathLike[str],
    *,
    scan_topic: str | None = None,
    odom_topic: str = DEFAULT_ODOM_TOPIC,
    mount: Pose | None = None,
    range_max: float | None = None,
) -> BagContents:
    """Read a ROS 1 or ROS 2 bag (see the module's docstring) into frames.

    Args:
        path: a ROS 1 ``.bag`` file or a ROS 2 bag folder.
        scan_topic: the LaserScan topic (None: the bag's only one).
        odom_topic: the ``nav_msgs/Odometry`` topic; without it, odometry comes from ``tf``.
        mount: the laser's pose on the robot's base (x, y m, theta rad); None: from
            ``tf_static``.
        range_max: the reading of a beam with no return, m, instead of the messages' own.

    Raises:
        LogFormatError: the bag cannot be read, lacks the topic, or has no scans.
        LayoutError: a scan's layout contradicts its data or the topic's first scan.
    """
    path = Path(path)
    if range_max is not None and not (math.isfinite(range_max) and range_max > 0):
        raise LayoutError(
            f"range_max must be a positive number of metres, actual value: {range_max}"
        )
    reader = _open(path)
    try:
        topics = reader.topics
        topic = _choose_scan_topic(path, topics, scan_topic)
        use_odom = odom_topic in topics and topics[odom_topic].msgtype == ODOMETRY
        if odom_topic != DEFAULT_ODOM_TOPIC and not use_odom:
            kind = topics[odom_topic].msgtype if odom_topic in topics else None
            raise LogFormatError(
                f"{path}: the odometry topic {odom_topic!r} must hold {ODOMETRY} messages, "
                f"actual: {'no such topic' if kind is None else kind}"
            )
        wanted = [c for c in reader.connections if c.topic == topic]
        wanted += [c for c in reader.connections if c.msgtype in TF]
        if use_odom:
            wanted += [c for c in reader.connections if c.topic == odom_topic]
        layout = _Layout(path, topic)
        scans: list[tuple[int, LaserScan]] = []
        scan_frame: str | None = None
        odom: list[tuple[int, float, float, float]] = []
        static: dict[str, tuple[str, Pose, bool]] = {}
        moving: dict[str, list[tuple[int, str, Pose]]] = {}
        for connection, recorded, raw in reader.messages(connections=wanted):
            try:
                msg = reader.deserialize(raw, connection.msgtype)
            except Exception as error:  # rosbags raises several kinds on bad data
                raise LogFormatError(
                    f"{path}: a {connection.msgtype} message on {connection.topic} does not "
                    f"decode: {error}"
                ) from None
            if connection.topic == topic:
                ns = _stamp(msg.header, recorded)
                scans.append((ns, layout.scan(len(scans), 1e-9 * ns, msg, range_max)))
                scan_frame = scan_frame or msg.header.frame_id.lstrip("/")
            elif connection.msgtype == ODOMETRY:
                p = msg.pose.pose
                odom.append(
                    (
                        _stamp(msg.header, recorded),
                        float(p.position.x),
                        float(p.position.y),
                        _yaw(p.orientation),
                    )
                )
            else:  # tf or tf_static
                is_static = connection.topic.endswith("tf_static")
                for tr in msg.transforms:
                    child = tr.child_frame_id.lstrip("/")
                    parent = tr.header.frame_id.lstrip("/")
                    if is_static:
                        static[child] = (
                            parent,
                            _pose_of(tr.transform),
                            _upside_down(tr.transform),
                        )
                    else:
                        moving.setdefault(child, []).append(
                            (_stamp(tr.header, recorded), parent, _pose_of(tr.transform))
                        )
    finally:
        reader.close()
    if not scans:
        raise LogFormatError(f"{path}: the topic {topic!r} holds no messages")

    laser = scan_frame or ""
    base, chain_mount, flipped = _static_chain(static, laser)
    if base == laser and len({(p, pose) for _t, p, pose in moving.get(laser, ())}) == 1:
        # an old robot publishes its fixed mount on /tf, again and again
        _t, base, chain_mount = moving.pop(laser)[0]
    if mount is None:
        mount = chain_mount
        mount_source = f"tf: {base} -> {laser}" if base != laser else "none found (identity)"
        if flipped:
            mount_source += " (upside down: the beams are mirrored)"
    else:
        mount_source, flipped = "given", False
    if use_odom:
        odometry = odom_topic
        samples = sorted(odom)
    else:
        chain = moving.get(base, [])
        if not chain and base == laser and len(moving) == 1:
            base, chain = next(iter(moving.items()))  # no tf_static: the one frame tf moves
        if chain:
            odometry = f"tf: {chain[0][1]} -> {base}"
            samples = sorted((t, p.x, p.y, p.theta) for t, _parent, p in chain)
        else:
            # a laser-only recording: the frames' odometry stands still (the perceiver is
            # told, BagContents.has_odometry, and predicts the motion from its own estimates)
            odometry = NO_ODOMETRY
            first, last = min(ns for ns, _ in scans), max(ns for ns, _ in scans)
            samples = [(first, 0.0, 0.0, 0.0), (last, 0.0, 0.0, 0.0)]
    if not samples:
        raise LogFormatError(f"{path}: the odometry topic {odom_topic!r} holds no messages")
    frames, dropped = _frames(scans, samples, mount, flipped)
    if not frames:
        raise LogFormatError(
            f"{path}: no scan on {topic!r} falls within the odometry's time span "
            f"({1e-9 * samples[0][0]:.9g} to {1e-9 * samples[-1][0]:.9g} s)"
        )
    return BagContents(tuple(frames), topic, odometry, mount, mount_source, dropped)


def _frames(
    scans: list[tuple[int, LaserScan]],
    odometry: list[tuple[int, float, float, float]],
    mount: Pose,
    flipped: bool = False,
) -> tuple[list[SensorFrame], int]:
    """The scans with the laser's odometry interpolated to their times (frames from t = 0).

    A laser mounted upside down (``flipped``) sees bearing ``b`` of its own at ``-b`` about the
    mount's heading: its beams are reversed and its angles negated (``angle_min = -angle_max``).
    """
    ref = odometry[0][0]
    times = np.array([ns - ref for ns, *_ in odometry], dtype=np.int64)
    samples = np.array([pose for _ns, *pose in odometry], dtype=np.float64).reshape(-1, 3)
    samples = np.column_stack([times, samples])
    yaw = np.unwrap(samples[:, 3])
    identity = mount == Pose.identity()
    frames: list[SensorFrame] = []
    t0: int | None = None
    dropped = 0
    for ns, scan in sorted(scans, key=lambda item: item[0]):
        at = ns - ref
        if not (times[0] <= at <= times[-1]):
            dropped += 1
            continue
        k = int(np.searchsorted(times, at))
        if times[k] == at:
            x, y, theta = samples[k, 1], samples[k, 2], yaw[k]
        else:
            w = (at - times[k - 1]) / (times[k] - times[k - 1])
            x = samples[k - 1, 1] + w * (samples[k, 1] - samples[k - 1, 1])
            y = samples[k - 1, 2] + w * (samples[k, 2] - samples[k - 1, 2])
            theta = yaw[k - 1] + w * (yaw[k] - yaw[k - 1])
        base = Pose(float(x), float(y), float(theta))
        pose = base if identity else base.compose(mount)
        if t0 is None:
            t0 = ns
        t = 1e-9 * (ns - t0)
        ranges, angle_min = scan.ranges, scan.angle_min
        if flipped:
            ranges, angle_min = ranges[::-1].copy(), -scan.angle_max
        frames.append(
            SensorFrame(
                t,
                LaserScan(
                    t, ranges, angle_min, scan.angle_increment, scan.range_min, scan.range_max
                ),
                Odometry(t, pose.x, pose.y, pose.theta),
            )
        )
    return frames, dropped


class BagReplay(Replay):
    """A ``Body`` that plays a ROS bag back, one scan a step; commands are ignored.

    Args:
        path: a ROS 1 ``.bag`` file or a ROS 2 bag folder.
        scan_topic: the LaserScan topic (None: the bag's only one).
        odom_topic: the ``nav_msgs/Odometry`` topic; without it, odometry comes from ``tf``.
        mount: the laser's pose on the robot's base; None: from ``tf_static``.
        range_max: the reading of a beam with no return, m, instead of the messages' own.

    Raises:
        LogFormatError: the bag cannot be read, lacks the topic, or has no scans.
        LayoutError: a scan's layout contradicts its data or the topic's first scan.
    """

    def __init__(  # noqa: D107 - the class docstring says it
        self,
        path: str | PathLike[str],
        *,
        scan_topic: str | None = None,
        odom_topic: str = DEFAULT_ODOM_TOPIC,
        mount: Pose | None = None,
        range_max: float | None = None,
    ) -> None:
        self.path = Path(path)
        self.contents = read_bag(
            self.path,
            scan_topic=scan_topic,
            odom_topic=odom_topic,
            mount=mount,
            range_max=range_max,
        )
        self.frames = self.contents.frames
        self._next = 0
