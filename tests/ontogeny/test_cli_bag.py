"""``perceive --bag`` / ``learn --bag`` and ``--log`` with any layout: ROS 1 and ROS 2 bags the tests
write (a 768-beam laser over 270 degrees), and bad input: one line, exit 2."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from grounding.pipeline import Perception
from kb.store import KnowledgeBase
from ontogeny.cli import main
from ontogeny.experience import Experience
from ontogeny.recording import Recording
from sim.sensors import Pose
from tests.sim.bags import world_frames, write_bag

MOUNT = Pose(0.1, 0.0, 0.0)


@pytest.fixture(scope="module")
def frames():
    """20 s of babbling in recycle-bin (the bin is placed at 10 s) seen by the wide laser."""
    return world_frames(20.0)


@pytest.fixture(scope="module")
def ros2_bag(frames, tmp_path_factory) -> Path:
    return write_bag(tmp_path_factory.mktemp("bags") / "wide", frames, ros=2)


def test_perceive_bag_replays_a_wide_laser(
    ros2_bag: Path, frames, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["perceive", "--bag", str(ros2_bag), "--out", str(tmp_path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["scans"] == len(frames) and summary["seed"] is None
    assert summary["laser"]["n_beams"] == 768
    assert summary["laser"]["fov_deg"] == pytest.approx(270.0)
    assert summary["laser"]["range_max"] == pytest.approx(11.0)
    assert summary["bag"] == {
        "scan_topic": "/scan",
        "odometry": "/odom",
        "laser_mount": [0.0, 0.0, 0.0],
        "laser_mount_source": "none found (identity)",
        "scans_dropped": 0,
    }
    assert summary["includes_compilation"] is False  # warmed up for this layout first
    # the CPU figure is never below the wall-clock one (a thread's CPU time <= its wall time)
    assert summary["pipeline_cpu_scans_per_s"] >= 0.99 * summary["pipeline_scans_per_s"] > 0
    assert summary["trackers"] >= 1  # the bin, placed at 10 s
    assert summary["dynamic_share"] < 0.05
    assert (tmp_path / "perceive-wide-map.png").is_file()


def test_a_bag_perceives_as_its_frames_do(ros2_bag: Path, frames) -> None:
    # The bag round trip (float32 ranges as they were, odometry through a quaternion) changes
    # nothing the pipeline sees beyond rounding.
    from_bag = Experience.from_recording(Recording(ros2_bag, "bag"))
    direct = Perception(frames[0].odometry.pose)
    seen = set()
    for (_frame, mine, _truth), frame in zip(from_bag.run(), frames, strict=True):
        theirs = direct.update(frame)
        # 0.1 mm: the matcher stops at a step below its tolerance (3e-4), so rounding may move
        # the estimate within it (the far readings' scan-line residuals of issue 12 make it so)
        assert np.allclose(mine.pose, theirs.pose, atol=1e-4)
        assert [s.support for s in mine.snapshots] == [s.support for s in theirs.snapshots]
        assert [t.id for t in mine.trackers] == [t.id for t in theirs.trackers]
        seen.update(t.id for t in mine.trackers)
    assert seen  # the bin


def test_learn_bag_with_tf_odometry_and_a_mount(
    frames, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = write_bag(tmp_path / "tf", frames, ros=1, odometry="tf", mount=MOUNT)
    db = f"sqlite:///{tmp_path / 'kb.db'}"
    assert main(["learn", "--bag", str(bag), "--db", db]) == 0
    assert "ticks of" in capsys.readouterr().out
    with KnowledgeBase.open(db) as kb:
        (run,) = kb.runs()
        assert run.params["n_beams"] == 768
        laser = run.params["laser"]
        assert laser["angle_min"] == pytest.approx(-math.radians(135))
        assert laser["angle_increment"] == pytest.approx(math.radians(270) / 767)
        assert (laser["range_min"], laser["range_max"]) == pytest.approx((0.05, 11.0))
        assert kb.counts()["percepts"] > 0
        trackers = kb.trackers(run.id)
        assert trackers  # the bin
        # supports index the wide laser's beams (up to 767), which the run's n_beams bounds
        supports = [s.support for t in trackers for s in kb.snapshots(run.id, t.id)]
        assert supports and max(max(s) for s in supports) < 768


def test_perceive_log_of_another_layout_with_fov_and_range_max(
    frames, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A DP-SLAM log of the wide laser: the format says 768 beams, the options say the rest.
    lines = []
    for f in frames[:60]:
        o = f.odometry
        lines.append(f"Odometry {o.x:.6f} {o.y:.6f} {o.theta:.6f}")
        lines.append("Laser 768 " + " ".join(f"{r:.4f}" for r in f.scan.ranges))
    log = tmp_path / "wide.log"
    log.write_text("\n".join(lines) + "\n")
    args = ["perceive", "--log", str(log), "--out", str(tmp_path), "--json"]
    assert main([*args, "--fov", "270", "--range-max", "11"]) == 0
    laser = json.loads(capsys.readouterr().out)["laser"]
    assert laser["n_beams"] == 768 and laser["fov_deg"] == pytest.approx(270.0)
    assert laser["angle_min"] == pytest.approx(-math.radians(135))
    assert laser["range_max"] == 11.0


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            ["--scan-topic", "/front"],
            "{bag}: the bag has no topic '/front'; its LaserScan topics: /scan",
        ),
        (["--fov", "270"], "--fov applies to a text log (--log): a bag's scans carry their layout"),
        (
            ["--laser-mount", "0.1,0"],
            "--laser-mount must be three finite numbers x,y,theta (m, m, rad), actual value: '0.1,0'",
        ),
        (
            ["--odom-topic", "/wheel_odom"],
            "{bag}: the odometry topic '/wheel_odom' must hold nav_msgs/msg/Odometry messages, "
            "actual: no such topic",
        ),
        (
            ["--range-max", "-1"],
            "--range-max must be a positive number of metres, actual value: -1",
        ),
    ],
)
@pytest.mark.parametrize("command", ["perceive", "learn"])
def test_bad_bag_input_is_one_line_and_exit_2(
    ros2_bag: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    command: str,
    extra: list[str],
    message: str,
) -> None:
    where = (
        ["--out", str(tmp_path)]
        if command == "perceive"
        else ["--db", f"sqlite:///{tmp_path / 'kb.db'}"]
    )
    assert main([command, "--bag", str(ros2_bag), *where, *extra]) == 2
    assert capsys.readouterr().err == f"error: {message.format(bag=ros2_bag)}\n"
    assert not (tmp_path / "kb.db").exists()  # nothing written


def test_a_layout_contradicting_the_data_exits_2(
    frames, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = write_bag(tmp_path / "bad", frames[:5], angle_max_error=0.5)
    assert main(["perceive", "--bag", str(bag), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {bag}: /scan message 0 (stamp ")
    assert "the layout contradicts the data" in err and err.count("\n") == 1


def test_log_and_bag_together_or_topic_without_bag_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["perceive", "--out", str(tmp_path)]
    assert main([*args, "--log", "a.log", "--bag", "b.bag"]) == 2
    assert "--log and --bag name one recording each" in capsys.readouterr().err
    assert main([*args, "--scan-topic", "/scan"]) == 2
    assert capsys.readouterr().err == (
        "error: --scan-topic applies to a ROS bag (--bag), and none is given\n"
    )
    assert main([*args, "--range-max", "11"]) == 2
    assert capsys.readouterr().err == (
        "error: --range-max applies to a recording (--log or --bag), and none is given\n"
    )
    log = tmp_path / "any.log"
    log.write_text("Odometry 0 0 0\nLaser 3 1 1 1\n")
    assert main([*args, "--log", str(log), "--fov", "400"]) == 2
    assert capsys.readouterr().err == (
        "error: --fov must be a field of view of more than 0 and at most 360 degrees, "
        "actual value: 400\n"
    )
    assert main(["learn", "--log", str(log), "--fov", "nan", "--db", "sqlite://"]) == 2
    assert "--fov must be a field of view" in capsys.readouterr().err


def test_the_real_log_as_a_bag_perceives_as_the_log(loop5_path: Path, tmp_path: Path) -> None:
    # loop5 (real SICK data) written to a ROS 1 bag: the same run, but for the float32 angles
    # of a LaserScan message (bearings 4e-8 rad apart).
    log = Experience.from_log(loop5_path)
    frames = list(log.body.frames[:200])
    bag = write_bag(tmp_path / "loop5", frames, ros=1)
    from_bag = Experience.from_recording(Recording(bag, "bag"))
    assert from_bag.first.scan.range_max == pytest.approx(8.183)
    ends = []
    for experience in (log, from_bag):
        poses = [percepts.pose for _f, percepts, _t in experience.run(19.9)]
        ends.append(poses[-1])
        assert len(poses) == 200
    assert math.dist(ends[0][:2], ends[1][:2]) < 0.01
    assert abs(ends[0][2] - ends[1][2]) < 0.01


def test_a_bag_without_odometry_runs_on_scan_matching_alone(
    frames, ros2_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A laser-only bag: no /odom, no tf. It runs, says so, and the constant-velocity prior with
    # scan matching follows the robot (the frames' own odometry is the simulator's, near truth).
    bag = write_bag(tmp_path / "blind", frames, ros=1, odometry="none")
    assert main(["perceive", "--bag", str(bag), "--out", str(tmp_path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["bag"]["odometry"] == "none (scan matching alone)"
    assert summary["motion_prior"] == "constant-velocity"
    assert summary["odometry_vs_estimate_final_m"] is None
    assert summary["map_rolls"] == 0 and 0 < summary["map_cells"] <= 10_000_000
    run = Experience.from_recording(Recording(bag, "bag"))
    assert run.perception.config.motion_prior == "constant-velocity"
    estimates = [run.perception.update(f).pose for f in run.body.frames]
    # against the same frames run with their odometry (the simulator's localizes within cm),
    # in the laser's first pose's frame (a laser-only bag's map frame)
    seeing = Experience.from_recording(Recording(ros2_bag, "bag"))
    with_odometry = [seeing.perception.update(f).pose for f in seeing.body.frames]
    first, last = with_odometry[0], with_odometry[-1]
    path = [first.relative(p) for p in with_odometry]
    driven = sum(math.dist((a.x, a.y), (b.x, b.y)) for a, b in zip(path, path[1:], strict=False))
    assert driven > 0.25 and max(abs(p.theta) for p in path) > 0.3  # it moved and turned ...
    end = first.relative(last)
    assert math.dist((estimates[-1].x, estimates[-1].y), (end.x, end.y)) < 0.05  # ... and
    assert abs(math.remainder(estimates[-1].theta - end.theta, math.tau)) < math.radians(2)


@pytest.mark.parametrize(
    ("write", "message"),
    [
        (lambda p, f: write_bag(p / "empty", []), "the topic '/scan' holds no messages"),
        (
            lambda p, f: write_bag(p / "scans", f[:3]),
            "--laser-mount must be three finite numbers x,y,theta (m, m, rad), "
            "actual value: 'nan,0,0'",
        ),
    ],
)
def test_a_bag_with_no_scans_or_a_bad_mount_exits_2(
    frames, tmp_path: Path, capsys: pytest.CaptureFixture[str], write, message: str
) -> None:
    bag = write(tmp_path, frames)
    args = ["perceive", "--bag", str(bag), "--out", str(tmp_path)]
    if "mount" in message:
        args += ["--laser-mount", "nan,0,0"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and err.count("\n") == 1


def test_a_footprint_masks_the_readings_inside_it(
    ros2_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A box around the laser as large as the room: every return is "the robot's body".
    args = ["perceive", "--bag", str(ros2_bag), "--out", str(tmp_path), "--json"]
    assert main([*args, "--footprint", "-20,-20,20,20"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["self_masked_beams"] > 700 and summary["trackers"] == 0
    assert main([*args, "--footprint", "1,0,0,1"]) == 2
    assert capsys.readouterr().err == (
        "error: --footprint must be four finite numbers xmin,ymin,xmax,ymax (m) with "
        "xmin < xmax and ymin < ymax, actual value: '1,0,0,1'\n"
    )
