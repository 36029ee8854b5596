"""Open spaces (issue 12): far floor seen clear by a turning robot, far objects' trackers, and
tracked objects kept out of the static map."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.loop import Hold
from grounding.map.occupancy import GridConfig, OccupancyGrid
from grounding.objects.motion import MotionConfig, within_circles
from grounding.objects.snapshots import endpoints
from grounding.objects.trackers import TrackerConfig, Trackers
from grounding.pipeline import PerceptionConfig
from kb.errors import ConfigurationError
from kb.ontology import Snapshot
from ontogeny.experiments.perception import run_perception
from sim.scenario import scenario_from_dict
from sim.sensors import RANGE_MAX, MotorCommand, Pose

BEARINGS = np.radians(np.arange(-90.0, 90.5, 1.0))


def leg_ranges(pose: Pose, leg: tuple[float, float, float]) -> np.ndarray:
    """Ranges from ``pose`` along the beams: the circle ``leg`` (x, y, r) or no return."""
    out = np.full(BEARINGS.size, float(RANGE_MAX))
    cx, cy, r = leg
    for b, a in enumerate(pose[2] + BEARINGS):
        dx, dy = math.cos(a), math.sin(a)
        fx, fy = pose[0] - cx, pose[1] - cy
        along = -(fx * dx + fy * dy)
        d2 = fx * fx + fy * fy - along * along
        if along > 0 and d2 <= r * r:
            out[b] = along - math.sqrt(r * r - d2)
    return out


def turn_in_place(grid: OccupancyGrid, leg: tuple[float, float, float], scans: int) -> None:
    for k in range(scans):
        pose = Pose(0.0, 0.0, 0.3 * math.sin(0.05 * k))  # turning to and fro, never moving
        grid.update(pose, leg_ranges(pose, leg), BEARINGS, RANGE_MAX)


def test_a_turning_robot_sees_far_floor_clear_and_a_thin_leg_not():
    far_leg = (5.02, 1.02, 0.01)  # a 2 cm leg 5 m off, beyond the dense range
    grid = OccupancyGrid(center=(0.0, 0.0))
    turn_in_place(grid, far_leg, 600)
    assert grid.ever_clear_at(np.array([[5.0, 0.0], [6.0, -0.5]])).all()  # swept by the beams
    # the beams of the leg's strip end on it: its readings stay where the map holds it
    hits = []
    for k in range(0, 126, 5):
        pose = Pose(0.0, 0.0, 0.3 * math.sin(0.05 * k))
        ranges = leg_ranges(pose, far_leg)
        on = ranges < RANGE_MAX
        hits.append(endpoints(pose, ranges[on], BEARINGS[on]))
    hits = np.vstack(hits)
    assert len(hits) > 3
    assert not grid.ever_clear_at(hits).any()
    assert grid.near_occupied_at(hits).all()
    one_line = OccupancyGrid(GridConfig(sweep_bins=0), center=(0.0, 0.0))
    turn_in_place(one_line, far_leg, 600)
    assert not one_line.ever_clear_at(np.array([[5.0, 0.0], [6.0, -0.5]])).any()


def test_sweep_bins_are_checked():
    with pytest.raises(ConfigurationError, match="sweep_bins"):
        GridConfig(sweep_bins=-1)
    with pytest.raises(ConfigurationError, match="wide_birth"):
        TrackerConfig(wide_birth_radius=-0.1)


def test_three_far_readings_start_a_tracker_and_a_legs_do_not():
    far = Snapshot(t=0.0, support=(40, 41, 42), center=(7.5, 0.0), radius=0.13)
    leg = Snapshot(t=0.0, support=(40, 41, 42), center=(1.0, 0.0), radius=0.01)
    out = Trackers().update(0.0, (far, leg))
    assert [s.tracker for s in out.snapshots] == [1, None]
    two = Snapshot(t=0.0, support=(40, 41), center=(7.5, 0.0), radius=0.13)
    assert Trackers().update(0.0, (two,)).started == ()


def test_within_circles():
    points = np.array([[0.0, 0.0], [1.0, 0.0], [3.0, 3.0]])
    circles = np.array([[0.0, 0.1, 0.2], [3.0, 2.0, 1.0]])
    assert within_circles(points, circles).tolist() == [True, False, True]
    assert not within_circles(points, np.zeros((0, 3))).any()


# A robot turning in place in a 12 x 8 m room: the bin is put down 5.5 m ahead, beyond the map's
# dense range, on floor the robot has only ever seen along one line from where it stands.
TURNING = {
    "room": {"width": 12.0, "height": 8.0},
    "robot": {"x": 1.5, "y": 4.0, "theta": 0.0},
    "objects": [{"name": "bin", "kind": "recycle-bin", "x": 7.0, "y": 4.5, "present": False}],
    "events": [{"t": 25.0, "action": "place", "object": "bin"}],
}


@pytest.mark.slow
@pytest.mark.parametrize("bins", [4, 0])
def test_an_object_placed_far_off_in_open_space_is_tracked(bins):
    scene = scenario_from_dict(TURNING, "turning.toml")
    config = PerceptionConfig(grid=GridConfig(sweep_bins=bins))
    run = run_perception(scene, 60.0, seed=0, driver=Hold(MotorCommand(0.0, 0.4)), config=config)
    score = run.score
    assert score.detection_pairs > 100
    if bins:
        assert score.detection_recall >= 0.9 and score.spurious_trackers == 0
    else:
        assert score.detection_recall < 0.1  # seen along one line only: it joins the map


@pytest.mark.slow
@pytest.mark.parametrize("keep", [True, False])
def test_a_stationary_object_watched_for_long_stays_dynamic(keep):
    # pillars, seed 2: the trash can stands 4 m from the babbling robot, watched for tens of
    # seconds; readings on its far side land in cells never seen clear, and once they were
    # integrated as hits, the readings beside them failed the margin test in turn, until the
    # whole can had joined the static map (recall 72 % over the first 100 s)
    # (without it, trackers out of view end as they used to: kept alive, the can's tracker comes
    # back with its held circle and keeps part of the can dynamic, 90 % recall)
    # (and without keeping the rest of a dynamic face and unknown floor near a tracker out of
    # view out of the map, grounding.objects.unseen_floor, which alone brings it to 89 %)
    # (nor, since a held reading beside an occupied cell stays held unless it lies on the map's
    # surface there, does the cascade start: the negative case keeps the old held test too)
    config = PerceptionConfig(
        motion=MotionConfig(keep_tracked_out=keep, hold_surface=0.03 if keep else -1.0),
        trackers=TrackerConfig() if keep else TrackerConfig(out_of_view_ticks=0),
        keep_beside_out=keep,
    )
    run = run_perception("pillars", 100.0, seed=2, config=config)
    score = run.score
    assert score.detection_pairs > 800
    if keep:
        assert score.detection_recall >= 0.97 and score.spurious_trackers == 0
    else:
        assert score.detection_recall < 0.85
