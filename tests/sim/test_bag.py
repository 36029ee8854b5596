"""ROS bag replay (sim.bag): ROS 1 and ROS 2 bags the tests write, any laser, odometry, mounts, errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sim.bag import NO_ODOMETRY, BagReplay, read_bag
from sim.errors import LayoutError, LogFormatError
from sim.lidar import LidarConfig
from sim.sensors import STOP, Body, Pose
from tests.sim.bags import WIDE, world_frames, write_bag


@pytest.fixture(scope="module")
def frames():
    return world_frames(3.0)


@pytest.mark.parametrize("ros", [1, 2])
def test_a_wide_laser_bag_replays_its_frames(tmp_path: Path, frames, ros: int) -> None:
    path = write_bag(tmp_path / "run", frames, ros=ros)
    replay = BagReplay(path)
    assert isinstance(replay, Body)
    assert len(replay) == len(frames)
    assert replay.contents.scan_topic == "/scan" and replay.contents.odometry == "/odom"
    assert replay.contents.mount_source == "none found (identity)"
    got = [replay.reset()] + [replay.step(STOP) for _ in range(len(frames) - 1)]
    with pytest.raises(EOFError):
        replay.step(STOP)
    for mine, theirs in zip(got, frames, strict=True):
        assert mine.t == pytest.approx(theirs.t, abs=1e-9)
        scan = mine.scan
        assert scan.n == 768
        assert scan.angle_min == pytest.approx(WIDE.angle_min, abs=1e-7)
        assert scan.angle_increment == pytest.approx(WIDE.angle_increment, rel=1e-6)
        assert (scan.range_min, scan.range_max) == pytest.approx((0.05, 11.0))
        assert np.array_equal(scan.ranges, theirs.scan.ranges)
        o, p = mine.odometry, theirs.odometry
        assert (o.x, o.y) == pytest.approx((p.x, p.y), abs=1e-12)
        assert math.remainder(o.theta - p.theta, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)


def test_odometry_from_tf_and_the_mount_from_tf_static(tmp_path: Path, frames) -> None:
    mount = Pose(0.15, -0.05, 0.1)
    path = write_bag(tmp_path / "tf", frames, ros=1, odometry="tf", mount=mount)
    contents = read_bag(path)
    assert contents.odometry == "tf: odom -> base_link"
    assert contents.mount_source == "tf: base_link -> laser"
    assert contents.mount == pytest.approx(mount)
    for mine, theirs in zip(contents.frames, frames, strict=True):
        laser = theirs.odometry.pose.compose(mount)  # the frames' odometry is the laser's
        assert mine.odometry.pose == pytest.approx(laser, abs=1e-9)


def test_old_ros1_tf_messages_are_read(tmp_path: Path, frames) -> None:
    mount = Pose(0.2, 0.0, 0.0)
    path = write_bag(
        tmp_path / "old", frames, ros=1, odometry="tf", mount=mount, tf_type="tf/msg/tfMessage"
    )
    contents = read_bag(path)
    assert contents.odometry == "tf: odom -> base_link"
    assert contents.mount == pytest.approx(mount)


def test_a_given_mount_overrides_tf_static(tmp_path: Path, frames) -> None:
    path = write_bag(tmp_path / "given", frames, mount=Pose(0.15, 0.0, 0.0))
    contents = read_bag(path, mount=Pose(-0.1, 0.0, math.pi))
    assert contents.mount_source == "given"
    first = frames[0].odometry.pose.compose(Pose(-0.1, 0.0, math.pi))
    assert contents.frames[0].odometry.pose == pytest.approx(first, abs=1e-9)


def test_odometry_is_interpolated_to_the_scans_times(tmp_path: Path, frames) -> None:
    # Keep every other odometry message: the scans between are interpolated, linearly.
    path = write_bag(tmp_path / "sparse", frames, odometry="tf")
    contents = read_bag(path)
    assert contents.dropped == 0
    sparse = write_bag(tmp_path / "half", frames[::2], odometry="tf")
    half = read_bag(sparse)
    assert len(half.frames) == len(frames[::2])


def test_scans_outside_the_odometry_are_left_out_and_a_folder_file_names_its_bag(
    tmp_path: Path, frames
) -> None:
    path = write_bag(tmp_path / "late", frames, odometry_from=3)
    contents = read_bag(path / "metadata.yaml")  # a file of a ROS 2 bag names its folder
    assert contents.dropped == 3 and len(contents.frames) == len(frames) - 3
    assert contents.frames[0].t == 0.0
    assert contents.frames[0].odometry.pose == pytest.approx(frames[3].odometry.pose, abs=1e-12)
    never = write_bag(tmp_path / "never", frames[:3], odometry_from=3)
    with pytest.raises(LogFormatError, match="the odometry topic '/odom' holds no messages"):
        read_bag(never)


def test_a_clockwise_laser_is_read_counter_clockwise(tmp_path: Path, frames) -> None:
    path = write_bag(tmp_path / "flipped", frames[:3], reverse=True)
    scan = read_bag(path).frames[1].scan
    assert scan.angle_increment > 0
    assert scan.angle_min == pytest.approx(WIDE.angle_min, abs=1e-6)
    assert np.array_equal(scan.ranges, frames[1].scan.ranges)


def test_a_laser_mounted_upside_down_is_mirrored(tmp_path: Path, frames) -> None:
    mount = Pose(0.1, 0.0, 0.3)
    path = write_bag(tmp_path / "down", frames[:3], mount=mount, upside_down=True)
    contents = read_bag(path)
    assert contents.mount_source == "tf: base_link -> laser (upside down: the beams are mirrored)"
    assert contents.mount == pytest.approx(mount)
    scan = contents.frames[1].scan
    assert scan.angle_min == pytest.approx(WIDE.angle_min, abs=1e-6)
    assert np.array_equal(scan.ranges, frames[1].scan.ranges)


def test_the_only_laserscan_topic_is_the_default_and_another_is_named(
    tmp_path: Path, frames
) -> None:
    path = write_bag(tmp_path / "two", frames[:3], extra_scan_topics=("/back_scan",))
    with pytest.raises(LogFormatError) as info:
        read_bag(path)
    assert str(info.value) == (
        f"{path}: the bag must have exactly one sensor_msgs/msg/LaserScan topic unless one is "
        "named (--scan-topic), actual LaserScan topics: /back_scan, /scan"
    )
    assert read_bag(path, scan_topic="/back_scan").scan_topic == "/back_scan"


def test_a_bag_without_the_named_topic_is_one_error(tmp_path: Path, frames) -> None:
    path = write_bag(tmp_path / "run", frames[:3], ros=1)
    with pytest.raises(LogFormatError) as info:
        read_bag(path, scan_topic="/front_scan")
    assert (
        str(info.value)
        == f"{path}: the bag has no topic '/front_scan'; its LaserScan topics: /scan"
    )
    with pytest.raises(
        LogFormatError,
        match="topic '/odom' must hold sensor_msgs/msg/LaserScan messages, actual type: nav_msgs",
    ):
        read_bag(path, scan_topic="/odom")


def test_a_bag_without_odometry_plays_its_scans_and_says_so(tmp_path: Path, frames) -> None:
    # A laser-only recording: every scan is a frame, the odometry stands still, and the
    # contents say there is none (the perceiver then matches scans alone).
    path = write_bag(tmp_path / "blind", frames[:3], odometry="none")
    contents = read_bag(path)
    assert contents.odometry == NO_ODOMETRY and not contents.has_odometry
    assert len(contents.frames) == 3 and contents.dropped == 0
    assert {(f.odometry.x, f.odometry.y, f.odometry.theta) for f in contents.frames} == {(0, 0, 0)}
    assert read_bag(write_bag(tmp_path / "seeing", frames[:3])).has_odometry
    # an odometry topic asked for by name must be there
    with pytest.raises(LogFormatError, match="odometry topic '/wheels' must hold .*no such topic"):
        read_bag(path, odom_topic="/wheels")


def test_a_bag_with_no_scans_is_one_error(tmp_path: Path, frames) -> None:
    path = write_bag(tmp_path / "empty", [])
    with pytest.raises(LogFormatError, match="the topic '/scan' holds no messages"):
        read_bag(path)


def test_a_layout_that_contradicts_the_data_is_one_error(tmp_path: Path, frames) -> None:
    path = write_bag(tmp_path / "bad", frames[:3], angle_max_error=math.radians(10))
    with pytest.raises(LayoutError) as info:
        read_bag(path)
    assert str(info.value).startswith(f"{path}: /scan message 0 (stamp ")
    assert "the layout contradicts the data: angle_min=-2.35619, angle_max=2.53073, " in str(
        info.value
    )
    assert str(info.value).endswith("give 796.407 beams, actual ranges: 768")
    # drivers round angle_max by up to a beam: that is accepted
    fine = write_bag(tmp_path / "fine", frames[:3], angle_max_error=0.6 * WIDE.angle_increment)
    assert len(read_bag(fine).frames) == 3


def test_a_scan_of_another_layout_mid_topic_is_one_error(tmp_path: Path, frames) -> None:
    narrow = world_frames(0.2, LidarConfig())
    path = write_bag(tmp_path / "mixed", [*frames[:2], *narrow[:1]])
    with pytest.raises(
        LayoutError,
        match=r"/scan message 1 .*: a scan's layout must be the "
        r"topic's first one \(768 beams .*actual layout: 181 beams",
    ):
        read_bag(path)


def test_not_a_bag_is_one_error(tmp_path: Path) -> None:
    path = tmp_path / "notes.bag"
    path.write_text("not a bag\n")
    with pytest.raises(LogFormatError, match=f"cannot read the bag {path}"):
        read_bag(path)
    with pytest.raises(LogFormatError, match="no such file or folder"):
        read_bag(tmp_path / "missing.bag")
