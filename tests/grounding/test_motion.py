"""Moving readings: space the last few scans saw clear, now with something in it (issue 12, item 5)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.loop import Hold
from grounding.map.occupancy import OccupancyGrid
from grounding.objects.motion import MotionConfig, RecentScans
from grounding.objects.snapshots import endpoints
from grounding.pipeline import PerceptionConfig
from kb.errors import ConfigurationError
from ontogeny.experiments.perception import run_perception
from sim.scenario import scenario_from_dict
from sim.sensors import RANGE_MAX, STOP, Pose

BEARINGS = np.radians(np.arange(-90.0, 90.5, 1.0))


def wall_ranges(pose: Pose, wall_x: float) -> np.ndarray:
    """Ranges to the wall x = wall_x along each beam (no return beyond RANGE_MAX)."""
    a = pose.theta + BEARINGS
    with np.errstate(divide="ignore"):
        r = np.where(np.cos(a) > 1e-9, (wall_x - pose.x) / np.cos(a), np.inf)
    return np.where(r < RANGE_MAX, r, RANGE_MAX)


def moving(recent: RecentScans, pose: Pose, ranges: np.ndarray) -> np.ndarray:
    grid = OccupancyGrid(center=(pose.x, pose.y))
    return recent.moving(endpoints(pose, ranges, BEARINGS), ranges, BEARINGS, RANGE_MAX, grid)


def test_a_static_wall_seen_from_a_moving_robot_is_never_moving():
    recent = RecentScans()
    for k in range(10):
        pose = Pose(0.05 * k, 0.01 * k, 0.02 * k)
        ranges = wall_ranges(pose, 5.0)
        assert not moving(recent, pose, ranges).any()
        recent.push(pose, ranges, RANGE_MAX)


def test_something_where_an_earlier_beam_passed_is_moving():
    recent = RecentScans()
    before = Pose(0.0, 0.0, 0.0)
    recent.push(before, wall_ranges(before, 5.0), RANGE_MAX)
    now = Pose(0.2, 0.0, 0.05)
    ranges = wall_ranges(now, 5.0)
    ranges[88:95] = 3.0  # a person stepped in front of the wall
    found = moving(recent, now, ranges)
    assert found[88:95].all()
    assert not found[:88].any() and not found[95:].any()


def test_a_no_return_clears_only_as_far_as_told():
    before = Pose(0.0, 0.0, 0.0)
    empty = np.full(BEARINGS.size, RANGE_MAX)
    now = Pose(0.1, 0.0, 0.0)
    ranges = empty.copy()
    ranges[88:95] = 3.0
    quiet = RecentScans(MotionConfig(no_return_range=0.0))
    quiet.push(before, empty, RANGE_MAX)
    assert not moving(quiet, now, ranges).any()
    short = RecentScans(MotionConfig(no_return_range=3.1))  # 3 m is not 15 cm in front
    short.push(before, empty, RANGE_MAX)
    assert not moving(short, now, ranges).any()
    told = RecentScans()  # the default: as far as the map's no-returns clear, 7 m
    told.push(before, empty, RANGE_MAX)
    assert moving(told, now, ranges)[88:95].all()


def test_the_config_refuses_nonsense():
    with pytest.raises(ConfigurationError, match="scans must be >= 0"):
        MotionConfig(scans=-1)
    with pytest.raises(ConfigurationError, match="margin"):
        MotionConfig(margin=-0.1)


# A person walks back and forth 5 m in front of a robot that stands still: beyond the map's
# dense range (4 m) a cell becomes ever-clear only once seen along two lines, which a robot
# standing still never gives, so only the recent scans can tell the person from the wall.
FAR_WALKER = {
    "room": {"width": 8.5, "height": 4.0},
    "robot": {"x": 1.0, "y": 2.0, "theta": 0.0},
    "walkers": [
        {"name": "pat", "waypoints": [[6.0, 0.6], [6.0, 3.4]], "speed": 0.8, "loop": False}
    ],
}


@pytest.mark.parametrize("scans", [0, 10])
def test_a_person_where_the_map_never_saw_clear_is_found_by_motion(scans):
    scene = scenario_from_dict(FAR_WALKER, "far-walker.toml")
    config = PerceptionConfig(motion=MotionConfig(scans=scans))
    run = run_perception(scene, 30.0, seed=0, config=config, driver=Hold(STOP))
    score = run.score
    assert score.people_pairs > 200
    if scans:
        assert score.people_recall >= 0.9 and score.people_precision >= 0.9
        assert score.spurious_trackers == 0
    else:
        assert score.people_recall < 0.2  # the map alone misses it


def test_babbling_in_an_empty_room_finds_nothing_moving():
    run = run_perception("empty-room", 60.0, seed=3)
    assert run.trackers == () and run.score.trackers_total == 0
    assert run.dynamic_readings <= 0.0005 * run.returned_readings
    assert math.isfinite(run.score.loc_err_max_m)


def test_a_face_the_map_held_that_recedes_is_vacated_and_the_readings_behind_it_recede() -> None:
    from grounding.objects.motion import receding_readings

    pose = Pose(0.0, 0.0, 0.0)
    grid = OccupancyGrid(center=(1.0, 0.0))
    # a face 1.0 m ahead, held by the map for a long time (beyond recede_hold), walls far away
    near = wall_ranges(pose, 1.0)
    for _ in range(150):
        grid.update(pose, near, BEARINGS, RANGE_MAX)
    face = grid.world_to_cell(np.array([[1.01, 0.0]]))[0]
    assert grid.occupied()[face[0], face[1]] and grid.vacated[face[0], face[1]] == 0
    config = MotionConfig()
    # the object has moved 0.3 m away: the beams now cross its old face
    far = wall_ranges(pose, 1.3)
    points = endpoints(pose, far, BEARINGS)
    assert not receding_readings(pose, points, far, RANGE_MAX, grid, config).any()
    for _ in range(20):
        grid.update(pose, far, BEARINGS, RANGE_MAX)
    assert grid.vacated[face[0], face[1]] > 0, "held occupied, then seen clear: vacated"
    ahead = np.abs(BEARINGS) < math.radians(20)
    receding = receding_readings(pose, points, far, RANGE_MAX, grid, config)
    assert receding[ahead].all()
    # a wall 1 m behind the place left is too far behind to be the object that left it
    wall = wall_ranges(pose, 2.1)
    assert not receding_readings(
        pose, endpoints(pose, wall, BEARINGS), wall, RANGE_MAX, grid, config
    ).any()
    # the map lets go of the cells the receding readings fall in: they are no longer occupied
    # and are ever-clear
    grid.release(points[receding])
    cells = grid.world_to_cell(points[receding])
    assert not grid.occupied()[cells[:, 0], cells[:, 1]].any()
    assert grid.ever_clear[cells[:, 0], cells[:, 1]].all()


def test_a_surface_held_while_the_place_left_was_does_not_recede_early_in_a_run() -> None:
    # random(4), seed 0, at t = 9.5 s: a round bin's edge cell, worn by grazing beams, was
    # vacated; the beams past it onto the east wall behind, held since the first scan but not
    # yet for recede_hold (no cell is that early), receded, the map let go of the wall, and a
    # tracker sat on it for 84 s (a spurious tracker)
    from grounding.objects.motion import receding_readings

    pose = Pose(0.0, 0.0, 0.0)
    config = MotionConfig()
    ahead = np.abs(BEARINGS) < math.radians(20)
    wall, face = wall_ranges(pose, 1.3), wall_ranges(pose, 1.0)
    points = endpoints(pose, wall, BEARINGS)

    def run(wall_first: bool) -> np.ndarray:
        grid = OccupancyGrid(center=(1.0, 0.0))
        for _ in range(3 if wall_first else 0):
            grid.update(pose, wall, BEARINGS, RANGE_MAX)
        for _ in range(65):  # a face in front, held longer than vacated_after
            grid.update(pose, face, BEARINGS, RANGE_MAX)
        for _ in range(20):  # gone: the beams reach the wall
            grid.update(pose, wall, BEARINGS, RANGE_MAX)
        cell = grid.world_to_cell(np.array([[1.01, 0.0]]))[0]
        assert grid.vacated[cell[0], cell[1]] > 0
        assert grid.n_updates < config.recede_hold
        return receding_readings(pose, points, wall, RANGE_MAX, grid, config)

    assert not run(wall_first=True).any(), "the wall stood behind the face all along"
    # first seen where the face was, after it went: the object that left
    assert run(wall_first=False)[ahead].all()


def test_the_receding_settings_refuse_nonsense() -> None:
    with pytest.raises(ConfigurationError, match="recede_reach"):
        MotionConfig(recede_reach=-1.0)
    with pytest.raises(ConfigurationError, match="vacated_reflection"):
        from grounding.map.occupancy import GridConfig

        GridConfig(vacated_reflection=2.0)


def test_a_face_pushed_a_few_centimetres_goes_through_its_old_face_still_held() -> None:
    # a box pushed 4.6 cm (tests/grounding/test_pushed_away.py's scene, a shorter push) was
    # never tracked: the beams on its new face stop within the clearing margin of the old one,
    # whose cells stay occupied for good, so the old rule (a surface the map has lost) never fired
    from grounding.objects.motion import through_readings

    pose = Pose(0.0, 0.0, 0.0)
    grid = OccupancyGrid(center=(1.0, 0.0))
    for _ in range(150):
        grid.update(pose, wall_ranges(pose, 1.01), BEARINGS, RANGE_MAX)
    ahead = np.abs(BEARINGS) < math.radians(20)
    pushed = wall_ranges(pose, 1.06)
    points = endpoints(pose, pushed, BEARINGS)
    grid.update(pose, pushed, BEARINGS, RANGE_MAX)  # the new face, seen once
    face = grid.world_to_cell(np.array([[1.01, 0.0]]))[0]
    assert grid.occupied()[face[0], face[1]], "the old face is still held"
    old = MotionConfig(through_fresh=0)
    assert not through_readings(pose, points, pushed, RANGE_MAX, grid, old)[0].any()
    went, crossed, _ = through_readings(pose, points, pushed, RANGE_MAX, grid, MotionConfig())
    assert went[ahead].all()
    assert np.all(np.abs(crossed[went, 0] - 1.01) < 0.01), "where the old face's endpoints lay"
    # the same face, seen so for as long as the old one was: no longer new, not a push
    for _ in range(150):
        grid.update(pose, pushed, BEARINGS, RANGE_MAX)
    assert not through_readings(pose, points, pushed, RANGE_MAX, grid, MotionConfig())[0].any()
    with pytest.raises(ConfigurationError, match="through_fresh"):
        MotionConfig(through_fresh=-1)


def test_readings_that_went_through_a_face_the_map_held_and_lost_are_found() -> None:
    # clutter, seed 1: a bin pushed 0.1 m. The beams that watched the push wore its old face
    # below occupied, but not to the vacated mark, and the new face lies within the static
    # beams' clearing margin behind it: nothing else says the bin moved.
    from grounding.map.occupancy import GridConfig
    from grounding.objects.motion import receding_readings, through_readings

    pose = Pose(0.0, 0.0, 0.0)
    grid = OccupancyGrid(GridConfig(dynamic_margin=0.02), center=(1.0, 0.0))
    for _ in range(150):
        grid.update(pose, wall_ranges(pose, 1.0), BEARINGS, RANGE_MAX)
    config = MotionConfig()
    ahead = np.abs(BEARINGS) < math.radians(20)
    pushed = wall_ranges(pose, 1.1)
    points = endpoints(pose, pushed, BEARINGS)
    lost_only = MotionConfig(through_fresh=0)
    went, _, _ = through_readings(pose, points, pushed, RANGE_MAX, grid, lost_only)
    assert not went.any(), "the old face still stands in the map"
    # ... but the face behind it is new to the map: seen at once (``through_fresh``; the old
    # face's endpoints lie on a cell boundary, x = 1.0, and a few beams' cell holds none)
    went, _, _ = through_readings(pose, points, pushed, RANGE_MAX, grid, config)
    assert went[ahead].mean() > 0.9
    watched = np.zeros(BEARINGS.shape, dtype=bool)  # the push watched: beams wear the old face
    for _ in range(7):
        grid.update(pose, pushed, BEARINGS, RANGE_MAX, watched)
    face = grid.world_to_cell(np.array([[1.01, 0.0]]))[0]
    assert not grid.occupied()[face[0], face[1]] and not grid.vacated.any()
    assert not receding_readings(pose, points, pushed, RANGE_MAX, grid, config).any()
    went, crossed, since = through_readings(pose, points, pushed, RANGE_MAX, grid, config)
    assert went[ahead].all()
    assert np.all(np.abs(crossed[went, 0] - 1.025) < 0.03) and np.all(since[went] == 1)
    # a face that stayed put, and a wall 1 m behind the place left, went through nothing
    for x in (1.0, 2.1):
        ranges = wall_ranges(pose, x)
        p = endpoints(pose, ranges, BEARINGS)
        assert not through_readings(pose, p, ranges, RANGE_MAX, grid, config)[0].any()
    # off: through_reach 0
    off = MotionConfig(through_reach=0.0)
    assert not through_readings(pose, points, pushed, RANGE_MAX, grid, off)[0].any()
    with pytest.raises(ConfigurationError, match="through_reflection"):
        MotionConfig(through_reflection=1.5)


def test_an_object_moved_out_of_view_recedes_past_the_place_it_left_long_before() -> None:
    # random(3) seed 2, clutter seed 2: an object in the map from the start, pushed out of view
    # by the robot's side; its old face is seen clear (vacated) long before the robot sees the
    # object again, 0.25 m behind it, on floor the map never saw. ``recede_ticks`` after the
    # vacating, only ``recede_unseen_ticks`` still says that what stood there has moved.
    from grounding.objects.motion import receding_readings

    pose = Pose(0.0, 0.0, 0.0)
    grid = OccupancyGrid(center=(1.0, 0.0))
    for _ in range(150):
        grid.update(pose, wall_ranges(pose, 1.0), BEARINGS, RANGE_MAX)
    # the object leaves; beams that end 0.2 m behind its old face (dynamic: not mapped) wear
    # the face clear, and the floor beyond them stays unknown
    beyond = wall_ranges(pose, 1.2)
    for _ in range(20):
        grid.update(pose, beyond, BEARINGS, RANGE_MAX, np.zeros(BEARINGS.shape, dtype=bool))
    face = grid.world_to_cell(np.array([[1.01, 0.0]]))[0]
    assert grid.vacated[face[0], face[1]] > 0
    away = Pose(0.0, 0.0, math.pi)  # the robot looks the other way for a long while
    for _ in range(200):
        grid.update(away, np.full(BEARINGS.shape, RANGE_MAX), BEARINGS, RANGE_MAX)
    ahead = np.abs(BEARINGS) < math.radians(20)
    pushed = wall_ranges(pose, 1.26)  # seen again, 0.25 m behind the place it left
    points = endpoints(pose, pushed, BEARINGS)
    receding = receding_readings(pose, points, pushed, RANGE_MAX, grid, MotionConfig())
    assert receding[ahead].all()
    assert not receding_readings(
        pose, points, pushed, RANGE_MAX, grid, MotionConfig(recede_unseen_ticks=0)
    ).any(), "recede_ticks alone: too long ago"
    # where the map held something next to the endpoints before the place was vacated (a wall
    # a cell behind them, seen from the far side), nothing recedes
    walled = OccupancyGrid(center=(1.0, 0.0))
    for _ in range(150):
        walled.update(pose, wall_ranges(pose, 1.0), BEARINGS, RANGE_MAX)
        walled.update(Pose(2.5, 0.0, math.pi), wall_ranges(pose, 1.18), BEARINGS, RANGE_MAX)
    for _ in range(20):
        walled.update(pose, beyond, BEARINGS, RANGE_MAX, np.zeros(BEARINGS.shape, dtype=bool))
    for _ in range(200):
        walled.update(away, np.full(BEARINGS.shape, RANGE_MAX), BEARINGS, RANGE_MAX)
    cell = walled.world_to_cell(np.array([[1.32, 0.0], [1.26, 0.0]]))
    assert walled.occupied()[cell[0, 0], cell[0, 1]], "the wall behind is mapped"
    assert not walled.occupied()[cell[1, 0], cell[1, 1]]
    assert not receding_readings(pose, points, pushed, RANGE_MAX, walled, MotionConfig())[
        ahead
    ].any()
    with pytest.raises(ConfigurationError, match="recede_unseen_ticks"):
        MotionConfig(recede_unseen_ticks=-1)
