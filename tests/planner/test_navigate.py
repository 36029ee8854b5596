"""Navigation: A* over free space inflated by the robot's radius, on hand-drawn maps; the path follower."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.navigate import FreeSpace, Laws, PathFollower, find_path
from planner.paper_actions import PAPER_ACTIONS, PUSH, TURN_LEFT_OF
from sim.sensors import TICK, MotorCommand, Pose


def room(wall_gap: bool) -> np.ndarray:
    """A 4 x 2 m room of 0.1 m cells with a wall across x = 2 m, a 0.8 m gap in it or none."""
    occupied = np.zeros((40, 20), dtype=bool)
    occupied[0, :] = occupied[-1, :] = occupied[:, 0] = occupied[:, -1] = True
    occupied[20, :] = True
    if wall_gap:
        occupied[20, 6:14] = False
    return occupied


def test_the_path_goes_through_the_gap_and_stays_in_free_space():
    space = FreeSpace.from_occupied(room(True), (0.0, 0.0), 0.1)
    path = find_path(space, (0.5, 0.5), (3.5, 0.5))
    assert path is not None
    assert all(space.is_free(p) for p in path.waypoints)
    assert any(abs(x - 2.05) < 0.3 and 0.6 <= y <= 1.4 for x, y in path.waypoints)
    assert path.length > 3.1  # the detour up to the gap: longer than the straight 3 m
    for a, b in zip(path.waypoints, path.waypoints[1:], strict=False):
        assert space.line_free(a, b)


def test_no_gap_no_path():
    space = FreeSpace.from_occupied(room(False), (0.0, 0.0), 0.1)
    assert find_path(space, (0.5, 0.5), (3.5, 0.5)) is None


def test_free_space_keeps_the_robot_radius_from_walls_and_objects():
    space = FreeSpace.from_occupied(room(True), (0.0, 0.0), 0.1, avoid=[((1.0, 1.0), 0.2)])
    assert not space.is_free((0.15, 1.0))  # 0.05 m from the wall's cell
    assert space.is_free((0.5, 0.5))
    assert not space.is_free((1.0, 1.4))  # 0.4 m from the object's centre: 0.2 + 0.2 + clearance
    path = find_path(space, (0.5, 1.0), (1.6, 1.0))
    assert path is not None
    assert all(math.dist(p, (1.0, 1.0)) > 0.4 for p in path.waypoints)


def test_the_laws_come_from_the_turn_and_drive_actions():
    laws = Laws.from_actions(PAPER_ACTIONS)
    assert laws is not None
    assert (laws.turn, laws.drive, laws.back) == (0.4, 0.2, -0.2)
    assert laws.turn_epsilon == pytest.approx(math.radians(12.0))
    assert Laws.from_actions((PUSH, TURN_LEFT_OF)) is None  # no dist-down drive


def test_the_follower_brings_a_unicycle_to_the_pose():
    laws = Laws.from_actions(PAPER_ACTIONS)
    follower = PathFollower([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)], math.pi, laws)
    x, y, th = 0.0, 0.0, -1.0
    for _ in range(600):
        if follower.done:
            break
        c = follower.command(Pose(x, y, th))
        th += c.turn * TICK
        x += c.drive * TICK * math.cos(th)
        y += c.drive * TICK * math.sin(th)
    assert follower.done
    assert math.dist((x, y), (1.0, 1.0)) < 0.06
    assert abs(math.remainder(th - math.pi, 2 * math.pi)) < 0.05


def test_a_staging_point_is_reached_nearer_and_turned_into_without_creeping():
    """A push's staging point (``reach`` 2 cm, ``turn_arrive``): the unicycle, a tick's latency
    in its commands, ends within 2 cm and the heading band, sooner than at the default epsilon."""
    laws = Laws.from_actions(PAPER_ACTIONS)

    def drive(**kw: float) -> tuple[float, float, float, int]:
        follower = PathFollower([(0.0, 0.0), (0.6, 0.3)], -0.6, laws, arrive=0.05, **kw)
        x, y, th, last = 0.0, 0.0, 0.5, MotorCommand()
        for n in range(600):
            if follower.done:
                return x, y, th, n
            c, last = last, follower.command(Pose(x, y, th))
            th += c.turn * TICK
            x += c.drive * TICK * math.cos(th)
            y += c.drive * TICK * math.sin(th)
        raise AssertionError("the follower did not arrive")

    x, y, th, fast = drive(reach=0.02, turn_arrive=0.05)
    assert math.dist((x, y), (0.6, 0.3)) < 0.025
    assert abs(math.remainder(th + 0.6, 2 * math.pi)) < 0.06
    *_, slow = drive(reach=0.02)
    assert fast < slow


def _unicycle(follower: PathFollower, progress, wall_y: float | None, ticks: int) -> float | None:
    """Drive a unicycle with ``follower``; a wall at y = ``wall_y`` (None: none) stops any motion
    past it. The time ``progress`` first calls it stuck, None if never."""
    x, y, th = 0.0, 0.0, 0.0
    for n in range(ticks):
        t = n * TICK
        if follower.done:
            return None
        if progress.stuck(t, Pose(x, y, th)):
            return t
        c = follower.command(Pose(x, y, th))
        th += c.turn * TICK
        nx_, ny = x + c.drive * TICK * math.cos(th), y + c.drive * TICK * math.sin(th)
        if wall_y is None or ny < wall_y:
            x, y = nx_, ny
    return None


def test_a_drive_that_gets_no_nearer_is_stuck_after_nav_stall_and_a_free_one_never():
    from planner.navigate import NAV_STALL, Progress

    laws = Laws.from_actions(PAPER_ACTIONS)
    # The storeroom's case: the standoff lies past an object the map does not hold (here a wall
    # at y = 0.3 the follower cannot know of); the robot turns and pushes at it to no effect.
    path = [(0.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
    blocked = PathFollower(path, 0.0, laws)
    t = _unicycle(blocked, Progress(blocked), 0.3, 600)
    assert t is not None and NAV_STALL <= t < NAV_STALL + 4.0, t
    free = PathFollower(path, 0.0, laws)
    assert _unicycle(free, Progress(free), None, 600) is None and free.done


def test_nav_stall_switched_off_runs_on(monkeypatch):
    from planner.ablation import ENV
    from planner.navigate import Progress

    monkeypatch.setenv(ENV, "nav-stall")
    laws = Laws.from_actions(PAPER_ACTIONS)
    blocked = PathFollower([(0.0, 0.0), (0.0, 1.0), (1.0, 1.0)], 0.0, laws)
    assert _unicycle(blocked, Progress(blocked), 0.3, 300) is None
