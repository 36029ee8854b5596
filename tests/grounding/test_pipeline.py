"""The pipeline end to end on hand-made frames: a still robot in a walled room, an object appears."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.pipeline import STAGES, Perception, PerceptionConfig
from grounding.scan import ScanSpec
from kb.errors import PerceptionError
from kb.ontology import EndReason
from sim.lidar import cast_rays
from sim.sensors import TICK, LaserScan, Odometry, Pose, SensorFrame

BEARINGS = np.radians(np.arange(181) - 90.0)
WALLS = np.array(
    [[0, 0, 6, 0], [6, 0, 6, 4], [6, 4, 0, 4], [0, 4, 0, 0]], dtype=np.float64
)  # the 6 x 4 m room
START = Pose(1.0, 2.0, 0.0)


def frame(k: int, pose: Pose, circles: list[tuple[float, float, float]], rng) -> SensorFrame:
    ranges, _ = cast_rays(
        pose.x,
        pose.y,
        pose.theta,
        BEARINGS,
        WALLS,
        np.array(circles, dtype=np.float64).reshape(-1, 3),
        8.0,
    )
    ranges = np.where(ranges < 8.0, ranges + rng.normal(0, 0.005, ranges.size), 8.0)
    t = k * TICK
    return SensorFrame(t, LaserScan(t, ranges), Odometry(t, pose.x, pose.y, pose.theta))


def test_an_object_that_appears_is_tracked_then_ends_when_removed() -> None:
    rng = np.random.default_rng(0)
    perception = Perception(START)
    for k in range(30):
        out = perception.update(frame(k, START, [], rng))
        assert not out.dynamic.any() and out.trackers == ()
    assert out.of(None) == {
        "loc": (pytest.approx(1.0, abs=0.05), pytest.approx(2.0, abs=0.05)),
        "head": pytest.approx(0.0, abs=0.01),
    }
    bin_ = (2.5, 2.3, 0.15)
    ids = []
    for k in range(30, 50):
        out = perception.update(frame(k, START, [bin_], rng))
        ids.append(tuple(t.id for t in out.trackers))
        if k == 30:
            first = out
    assert ids[0] == (1,)  # at once: the object's cells were ever clear
    assert set(ids) == {(1,)}  # one id while it stays
    assert [s.tracker for s in first.snapshots] == [1]
    values = out.of(1)
    bearing = math.degrees(math.atan2(2.3 - 2.0, 2.5 - 1.0)) + 90
    assert values["angle"] == pytest.approx(bearing, abs=1.0)
    assert values["dist"] == pytest.approx(math.hypot(1.5, 0.3) - 0.15, abs=0.02)
    assert set(values) == {"supp", "angle", "dist"}
    assert out.dynamic.sum() == len(values["supp"])
    # Removed: unseen for one tick (the grace), then ended with no successor.
    out = perception.update(frame(50, START, [], rng))
    assert [t.id for t in out.trackers] == [1] and out.ended == () and out.of(1) == {}
    out = perception.update(frame(51, START, [], rng))
    assert [(t.id, t.end_reason, t.ended) for t in out.ended] == [
        (1, EndReason.NO_SUCCESSOR, pytest.approx(4.9))
    ]
    # A new placement gets a new id; the run's end closes it.
    out = perception.update(frame(52, START, [(2.0, 1.5, 0.1)], rng))
    assert [t.id for t in out.trackers] == [2]
    done = perception.finish()
    assert [(t.id, t.end_reason, t.ended) for t in done] == [
        (2, EndReason.END_OF_RUN, pytest.approx(5.2))
    ]
    assert set(perception.timings) == set(STAGES) and all(
        v > 0 for v in perception.timings.values()
    )
    assert perception.frames == 53


def test_bad_readings_are_cleaned_not_fatal() -> None:
    rng = np.random.default_rng(1)
    perception = Perception(START)
    for k in range(5):
        perception.update(frame(k, START, [], rng))
    raw = frame(5, START, [], rng)
    ranges = np.array(raw.scan.ranges, dtype=np.float64)
    ranges[[3, 50, 100, 150]] = [np.nan, np.inf, -2.0, 40.0]
    out = perception.update(SensorFrame(raw.t, LaserScan(raw.t, ranges), raw.odometry))
    assert out.ranges[[3, 50, 100, 150]].tolist() == [0.0, 8.0, 0.0, 8.0]  # REP 117
    assert not out.dynamic.any()


def test_the_layout_is_the_first_scans_and_another_is_one_clear_error() -> None:
    rng = np.random.default_rng(0)
    perception = Perception(START)
    assert perception.spec is None
    perception.update(frame(0, START, [], rng))
    assert perception.spec == ScanSpec()  # the simulator's laser, taken from the first scan
    bad = SensorFrame(
        0.1, LaserScan(0.1, np.ones(361), -math.pi / 2, math.pi / 360), Odometry(0.1, 1, 2, 0)
    )
    with pytest.raises(PerceptionError) as info:
        perception.update(bad)
    assert str(info.value) == (
        "the scan at t = 0.1 s must have the layout the perceiver works with (181 beams from "
        "-90 to 90 degrees, 1 degree(s) apart, ranges 0.02 to 8 m), actual layout: 361 beams "
        "from -90 to 90 degrees, 0.5 degree(s) apart, ranges 0.02 to 8 m"
    )
    assert perception.frames == 1  # nothing of the bad scan was perceived
    # A configured layout holds from the first scan on.
    wide = ScanSpec(361, -math.pi / 2, math.pi / 360)
    configured = Perception(START, PerceptionConfig(scan=wide))
    with pytest.raises(PerceptionError, match=r"actual layout: 181 beams"):
        configured.update(frame(0, START, [], rng))
    configured.update(bad)
    assert configured.spec == wide


def test_a_stage_is_a_method_timed_in_the_loop() -> None:
    class Counted(Perception):
        stages = (*STAGES, "count")
        calls = 0

        def _stage_count(self, tick) -> None:
            assert tick.pose is not None and tick.percepts  # after the stages before it
            self.calls += 1

    rng = np.random.default_rng(2)
    perception = Counted(START)
    for k in range(3):
        perception.update(frame(k, START, [], rng))
    assert perception.calls == 3
    assert tuple(perception.timings) == (*STAGES, "count") and perception.timings["count"] > 0


def test_without_odometry_only_a_matched_motion_is_repeated() -> None:
    # scan matching alone: the robot drives 5 cm a tick along the room; one scan sees nothing
    # (every beam a no-return), so it matches nothing and gives no motion to repeat
    rng = np.random.default_rng(1)
    perception = Perception(START, PerceptionConfig(motion_prior="constant-velocity"))
    for k in range(12):
        pose = Pose(START.x + 0.05 * k, START.y, 0.0)
        perception.update(frame(k, pose, [], rng))
        assert perception.localizer.matched or k == 0
    # while matched, each prediction repeats the last step: 5 cm on from the last pose
    assert perception.localizer.prediction.x == pytest.approx(START.x + 0.05 * 11, abs=0.02)
    blind = frame(12, Pose(START.x + 0.6, START.y, 0.0), [], rng)
    blind = SensorFrame(blind.t, LaserScan(blind.t, np.full(181, 8.0)), blind.odometry)
    after = perception.update(blind).pose
    assert not perception.localizer.matched
    assert after.x == pytest.approx(START.x + 0.6, abs=0.02)  # the prediction, matched on
    perception.update(frame(13, Pose(START.x + 0.65, START.y, 0.0), [], rng))
    # the unmatched scan's pose is predicted unmoved: its step is not repeated
    assert perception.localizer.prediction.x == pytest.approx(after.x, abs=1e-9)
    assert perception.pose.x == pytest.approx(START.x + 0.65, abs=0.02)  # matched again
