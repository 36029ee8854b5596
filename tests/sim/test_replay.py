"""Tests of log replay: the real DP-SLAM log, a CARMEN log, and malformed lines pinned by message."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.errors import LayoutError, LogFormatError
from sim.replay import LOG_RANGE_MAX, Replay
from sim.sensors import STOP, TICK, Body, MotorCommand


def ranges_text(values) -> str:
    return " ".join(f"{v:.3f}" for v in values)


def dpslam_log(n_frames: int, n_beams: int = 181) -> list[str]:
    lines = []
    for k in range(n_frames):
        lines.append(f"Odometry {0.1 * k:.6f} {-0.2 * k:.6f} {0.01 * k:.6f} ")
        lines.append(f"Laser {n_beams} " + ranges_text(1.0 + 0.001 * k + np.arange(n_beams) / 100))
    return lines


def write(tmp_path, lines, name="log.txt"):
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


def test_loop5_loads_551_frames_of_181_beams(loop5_path):
    replay = Replay(loop5_path)
    assert isinstance(replay, Body)
    assert len(replay) == 551
    first = replay.reset()
    assert first.t == 0.0
    assert first.scan.ranges.shape == (181,) and first.scan.ranges.dtype == np.float32
    assert first.scan.angle_increment == pytest.approx(math.pi / 180)
    assert first.scan.range_max == LOG_RANGE_MAX
    # the first record of the file, as written there
    assert (first.odometry.x, first.odometry.y, first.odometry.theta) == (
        -2.424026,
        4.800517,
        2.590948,
    )
    assert first.scan.ranges[0] == np.float32(0.642)
    frames = [first] + [replay.step(STOP) for _ in range(len(replay) - 1)]
    assert [f.t for f in frames[:3]] == [0.0, TICK, 2 * TICK]
    assert frames[-1].t == pytest.approx(550 * TICK)
    with pytest.raises(EOFError):
        replay.step(STOP)
    # the scans change along the log (the robot drives a loop)
    assert not np.array_equal(frames[0].scan.ranges, frames[-1].scan.ranges)


def test_reset_rewinds_and_commands_are_ignored(tmp_path):
    replay = Replay(write(tmp_path, dpslam_log(3)))
    assert len(replay) == 3
    a = [replay.reset(), replay.step(MotorCommand(0.5, 1.0)), replay.step(STOP)]
    b = [replay.reset(seed=3), replay.step(STOP), replay.step(MotorCommand(-0.2, 0.0))]
    assert a == b
    assert [f.odometry.x for f in a] == [0.0, 0.1, 0.2]
    assert all(f.command == STOP for f in a)
    with pytest.raises(EOFError, match="the log ends after 3 frames"):
        replay.step(STOP)


def test_step_before_reset_is_refused(tmp_path):
    replay = Replay(write(tmp_path, dpslam_log(2)))
    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\)"):
        replay.step(STOP)


def test_a_scan_with_nan_loads_as_logged(tmp_path):
    lines = dpslam_log(2)
    tokens = lines[3].split()
    tokens[2 + 7] = "nan"
    tokens[2 + 8] = "9.5"  # beyond range_max: kept too
    lines[3] = " ".join(tokens)
    replay = Replay(write(tmp_path, lines))
    replay.reset()
    scan = replay.step(STOP).scan
    assert np.isnan(scan.ranges[7]) and np.isnan(scan.ranges).sum() == 1
    assert scan.ranges[8] == np.float32(9.5)


def test_a_carmen_log_parses(tmp_path):
    n = 181
    lines = [
        "# CARMEN Logfile",
        "PARAM robot_front_laser_max 8.0 nohost 0.0",
        "ODOM 1.0 2.0 0.5 0.1 0.0 0.0 1000.00 host 0.01",
        f"FLASER {n} {ranges_text(np.full(n, 2.5))} 9.0 9.0 0.0 1.0 2.0 0.5 1000.05 host 0.06",
        "ODOM 1.02 2.0 0.5 0.1 0.0 0.0 1000.10 host 0.11",
        "",
        f"FLASER {n} {ranges_text(np.full(n, 2.4))} 9.0 9.0 0.0 1.02 2.01 0.52 1000.25 host 0.26",
    ]
    replay = Replay(write(tmp_path, lines, "run.clf"))
    assert len(replay) == 2
    first = replay.reset()
    second = replay.step(STOP)
    assert first.t == 0.0 and second.t == pytest.approx(0.2)
    assert (second.odometry.x, second.odometry.y, second.odometry.theta) == (1.02, 2.01, 0.52)
    assert second.odometry.t == second.t
    assert second.scan.ranges.shape == (181,) and second.scan.ranges[0] == np.float32(2.4)
    assert second.scan.angle_min == -math.pi / 2
    assert second.scan.angle_max == pytest.approx(math.pi / 2)


def test_range_max_is_configurable(tmp_path):
    replay = Replay(write(tmp_path, dpslam_log(1)), range_max=8.0)
    assert replay.reset().scan.range_max == 8.0


def test_a_log_cut_after_an_odometry_line_is_refused(tmp_path):
    path = write(tmp_path, dpslam_log(3)[:5])
    with pytest.raises(LogFormatError) as info:
        Replay(path)
    assert str(info.value) == f"{path}: line 5: 'Odometry' has no 'Laser' after it (the file ends)"


FLASER_TAIL = "9.0 9.0 0.0 1.0 2.0 0.5 1000.05 host 0.06"


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        # (line index to replace, new text) -> the message after "<path>: "
        (
            (3, "Laser 181 " + ranges_text(np.ones(179))),
            "line 4: expected 181 ranges after 'Laser 181', found 179",
        ),
        (
            (2, "Odometry 1.0 2.0"),
            "line 3: expected 3 numbers after 'Odometry' (x y theta), found 2",
        ),
        ((2, "Odometry 1.0 zwei 0.0"), "line 3: y is not a number: 'zwei'"),
        ((2, "Odometry 1.0 nan 0.0"), "line 3: y must be finite, actual value: 'nan'"),
        (
            (3, "Laser 181 1.0 " + ranges_text(np.ones(179)) + " x1"),
            "line 4: range 180 is not a number: 'x1'",
        ),
        (
            (3, "Laser many 1.0"),
            "line 4: the beam count after 'Laser' must be an integer >= 2, found 'many'",
        ),
        (
            (3, "Odometry 0 0 0"),
            "line 4: 'Odometry' follows the 'Odometry' of line 3 without a 'Laser' between them",
        ),
        (
            (2, "Laser 181 " + ranges_text(np.ones(181))),
            "line 3: 'Laser' without an 'Odometry' line before it",
        ),
        (
            (1, "Odomtery 0 0 0"),
            "line 2: unknown record 'Odomtery' (expected DP-SLAM 'Odometry' or 'Laser', or a "
            "CARMEN record such as 'FLASER' or 'ODOM')",
        ),
        (
            (2, "ODOM 1.0 2.0 0.5 0.1 0.0 0.0 1000.00 host 0.01"),
            "line 3: a CARMEN record 'ODOM' in a DP-SLAM log (its first record is on line 1)",
        ),
    ],
)
def test_malformed_dpslam_lines_name_the_file_line_and_rule(tmp_path, edit, message):
    lines = dpslam_log(3)
    index, text = edit
    lines[index] = text
    path = write(tmp_path, lines)
    with pytest.raises(LogFormatError) as info:
        Replay(path)
    assert str(info.value) == f"{path}: {message}"


@pytest.mark.parametrize(
    ("line", "message"),
    [
        (
            f"FLASER 181 {ranges_text(np.ones(180))} {FLASER_TAIL}",
            "line 1: expected 181 ranges and 9 fields (x y theta odom_x odom_y odom_theta "
            "timestamp host logger_timestamp) after 'FLASER 181', that is 190 values, found 189",
        ),
        (
            f"FLASER 181 {ranges_text(np.ones(181))} 9.0 9.0 0.0 1.0 2.0 0.5 soon host 0.06",
            "line 1: timestamp is not a number: 'soon'",
        ),
        (
            "ODOM 1.0 2.0 0.5 0.1 0.0 1000.00 host 0.01",
            "line 1: expected 9 fields after 'ODOM' (x y theta tv rv accel timestamp host "
            "logger_timestamp), found 8",
        ),
        (
            "ODOM 1.0 2.0 0.5 0.1 0.0 0.0 1000.00 host inf",
            "line 1: logger_timestamp must be finite, actual value: 'inf'",
        ),
    ],
)
def test_malformed_carmen_lines_name_the_file_line_and_rule(tmp_path, line, message):
    path = write(tmp_path, [line], "bad.clf")
    with pytest.raises(LogFormatError) as info:
        Replay(path)
    assert str(info.value) == f"{path}: {message}"


def test_an_empty_or_missing_log_is_refused(tmp_path):
    path = write(tmp_path, ["# nothing here"])
    with pytest.raises(LogFormatError) as info:
        Replay(path)
    assert str(info.value) == (
        f"{path}: no frames (expected DP-SLAM 'Odometry'/'Laser' pairs or CARMEN 'FLASER' or "
        "'ROBOTLASER1' lines)"
    )
    missing = tmp_path / "absent.log"
    with pytest.raises(LogFormatError) as info:
        Replay(missing)
    assert str(info.value) == f"cannot read the log {missing}: No such file or directory"


def robotlaser(n: int, start: float, fov: float, res: float, most: float, t: float, x=1.0) -> str:
    ranges = ranges_text(np.full(n, 2.5))
    return (
        f"ROBOTLASER1 0 {start:.6f} {fov:.6f} {res:.8f} {most} 0.01 0 {n} {ranges} 2 0.5 0.5 "
        f"{x} 2.0 0.1 {x - 0.2} 2.0 0.1 0.0 0.0 0.55 0.375 1000000.0 {t:.2f} host {t + 0.01:.2f}"
    )


def test_a_carmen_robotlaser_log_says_its_own_layout(tmp_path):
    n, fov = 768, math.radians(270)
    res = fov / (n - 1)
    lines = [
        robotlaser(n, -fov / 2, fov, res, 30.0, 500.0),
        # a FLASER beside it is the same scan, of the format that says no layout: left out
        f"FLASER {n} {ranges_text(np.full(n, 2.5))} 9.0 9.0 0.0 1.0 2.0 0.5 500.05 host 0.06",
        robotlaser(n, -fov / 2, fov, res, 30.0, 500.1, x=1.05),
    ]
    replay = Replay(write(tmp_path, lines, "wide.clf"))
    assert len(replay) == 2
    first, second = replay.reset(), replay.step(STOP)
    assert second.t == pytest.approx(0.1)
    scan = first.scan
    assert (scan.n, scan.range_max) == (768, 30.0)
    assert scan.angle_min == pytest.approx(-fov / 2, abs=1e-6)
    assert scan.angle_increment == pytest.approx(res)
    # the odometry is the laser's pose
    assert (second.odometry.x, second.odometry.y, second.odometry.theta) == (1.05, 2.0, 0.1)
    # a --range-max given overrides the records' maximum_range
    assert Replay(write(tmp_path, lines, "w2.clf"), range_max=11.0).reset().scan.range_max == 11.0


def test_a_robotlaser_layout_contradicting_its_data_or_the_fov_given_is_one_error(tmp_path):
    n, fov = 768, math.radians(270)
    bad = write(tmp_path, [robotlaser(n, -fov / 2, fov, math.radians(1.0), 30.0, 1.0)], "a.clf")
    with pytest.raises(LayoutError) as info:
        Replay(bad)
    assert str(info.value) == (
        f"{bad}: line 1: the layout contradicts the data: 768 beams 1 degree(s) apart span "
        "767 degrees, the field of view says 270"
    )
    good = write(tmp_path, [robotlaser(n, -fov / 2, fov, fov / (n - 1), 30.0, 1.0)], "b.clf")
    with pytest.raises(
        LayoutError,
        match=r"line 1: the field of view given \(180 degrees\) "
        r"contradicts the log's ROBOTLASER1 record \(270 degrees\)",
    ):
        Replay(good, fov=180.0)
    assert Replay(good, fov=270.0).reset().scan.n == 768


def test_a_dpslam_log_takes_the_field_of_view_given(tmp_path):
    replay = Replay(write(tmp_path, dpslam_log(2, n_beams=361)), fov=360.0, range_max=30.0)
    scan = replay.reset().scan
    assert scan.n == 361 and scan.range_max == 30.0
    assert scan.angle_min == pytest.approx(-math.pi)
    assert scan.angle_increment == pytest.approx(math.pi / 180)
    with pytest.raises(LayoutError, match="at most 360 degrees, actual value: 400"):
        Replay(write(tmp_path, dpslam_log(1)), fov=400.0)


def test_one_log_holds_one_layout(tmp_path):
    lines = dpslam_log(1) + dpslam_log(1, n_beams=180)
    path = write(tmp_path, lines)
    with pytest.raises(LogFormatError) as info:
        Replay(path)
    assert str(info.value) == (
        f"{path}: line 4: a scan of 180 beams in a log whose first scan (line 2) has 181: "
        "one log holds one laser's layout"
    )
