"""Walkers: scenario objects that walk their waypoints at a speed, as kinematic bodies (issue 12)."""

from __future__ import annotations

import math

import pytest

from sim.errors import ScenarioError
from sim.scenario import load_scenario, scenario_from_dict
from sim.sensors import MotorCommand
from sim.walkers import WalkPath
from sim.world import World


def room(**walker) -> dict:
    spec = {"name": "alice", "waypoints": [[2.0, 1.0], [5.0, 1.0], [5.0, 3.0]], "speed": 0.8}
    spec.update(walker)
    return {
        "room": {"width": 6.0, "height": 4.0},
        "robot": {"x": 1.0, "y": 2.0, "theta": 0.0},
        "furniture": [{"name": "desk", "x": 3.5, "y": 3.5, "width": 1.0, "depth": 0.4}],
        "walkers": [spec],
    }


def test_a_path_loops_or_walks_back():
    there_and_back = WalkPath([(0.0, 0.0), (2.0, 0.0)], loop=False)
    assert there_and_back.length == 4.0
    assert there_and_back.at(1.0)[:2] == (1.0, 0.0)
    assert there_and_back.at(3.0) == (1.0, 0.0, math.pi)
    assert there_and_back.at(4.5)[:2] == (0.5, 0.0)  # round again
    square = WalkPath([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)])
    assert square.length == 4.0
    x, y, heading = square.at(3.5)
    assert (x, y) == pytest.approx((0.0, 0.5)) and heading == pytest.approx(-math.pi / 2)


def test_a_walker_walks_its_route_at_its_speed_and_truth_names_it():
    world = World(scenario_from_dict(room(), "walk.toml"), seed=0)
    seen = 0
    for _ in range(20):  # 2 s at 0.8 m/s: 1.6 m along the first leg
        world.step(MotorCommand())
        truth = world.truth()
        seen = max(seen, sum(name == "alice" for name in truth.beam_object))
    alice = truth.objects["alice"]
    assert alice.walking and alice.kind == "person" and alice.present
    assert (alice.pose.x, alice.pose.y) == pytest.approx((3.6, 1.0), abs=1e-6)
    assert seen >= 3  # the laser sees the walker
    for _ in range(25):  # 2.5 s more: 1.4 m to the corner, 0.6 m up the second leg
        world.step(MotorCommand())
    alice = world.truth().objects["alice"]
    assert (alice.pose.x, alice.pose.y) == pytest.approx((5.0, 1.6), abs=1e-6)


def test_a_walker_waits_for_the_robot_in_its_way():
    # The robot stands on the route; the walker stops short of it and never shoves it.
    world = World(
        scenario_from_dict(
            room(waypoints=[[4.0, 2.0], [0.5, 2.0]], loop=False, speed=1.0),
            "walk.toml",
        ),
        seed=0,
    )
    for _ in range(100):  # 10 s: it would have walked 10 m
        world.step(MotorCommand())
    truth = world.truth()
    alice = truth.objects["alice"]
    assert truth.robot.x == pytest.approx(1.0, abs=1e-3)
    gap = math.dist(alice.pose[:2], truth.robot[:2]) - 0.15 - 0.2
    assert 0.0 < gap < 0.3


@pytest.mark.parametrize(
    ("walker", "message"),
    [
        (
            {"waypoints": [[2.0, 1.0], [5.0, 1.0], [5.0, 3.95]]},
            "walk.toml: walkers[0].waypoints: the route of walkers[0] ('alice', person, radius "
            "0.15 m) runs through a wall: the leg waypoints[1] -> waypoints[2], from (5, 1) to "
            "(5, 3.95)",
        ),
        (
            {"waypoints": [[2.0, 1.0], [5.0, 1.0], [3.5, 3.25]]},
            "runs through furniture[0] ('desk'): the leg waypoints[1] -> waypoints[2]",
        ),
        (
            {"waypoints": [[2.0, 1.0], [5.0, 1.0], [5.0, 3.0], [2.5, 3.0], [4.5, 3.8]]},
            "runs through furniture[0] ('desk'): the leg waypoints[3] -> waypoints[4]",
        ),
        (  # a looped route closes: its last leg runs back to the first waypoint
            {"waypoints": [[2.0, 3.5], [2.0, 1.0], [5.0, 1.0], [5.0, 3.5]]},
            "runs through furniture[0] ('desk'): the leg waypoints[3] -> waypoints[0]",
        ),
        ({"waypoints": [[2.0, 1.0], [7.0, 1.0]]}, "waypoints[1]: (7, 1) must be inside"),
        ({"waypoints": [[2.0, 1.0]]}, "must be an array of at least two [x, y]"),
        ({"waypoints": [[2.0, 1.0], [2.0, 1.0]]}, "repeats the waypoint before it"),
        ({"waypoints": [[2.0, "a"], [3.0, 1.0]]}, "waypoints[0]: must be [x, y]"),
        ({"speed": 0.0}, "walkers[0].speed: must be positive"),
        ({"speed": 9.0}, "walkers[0].speed: must be at most 3 m/s"),
        ({"kind": "ghost"}, "walkers[0].kind: unknown kind 'ghost'"),
        ({"loop": "yes"}, "walkers[0].loop: must be true or false"),
        ({"pace": 1.0}, "walkers[0].pace: unknown key 'pace'"),
        ({"waypoints": [[1.2, 2.0], [5.0, 2.0]]}, "the robot at (1, 2) overlaps walkers[0]"),
    ],
)
def test_bad_walkers_are_one_clear_error(walker, message):
    with pytest.raises(ScenarioError) as error:
        scenario_from_dict(room(**walker), "walk.toml")
    assert message in str(error.value)


def test_a_walker_and_an_object_may_not_share_a_name():
    data = room() | {"objects": [{"name": "alice", "kind": "box-small", "x": 1.0, "y": 3.0}]}
    with pytest.raises(ScenarioError, match=r"walkers\[0\].name: duplicate object name 'alice'"):
        scenario_from_dict(data, "walk.toml")


def test_the_walking_scene_is_built_in():
    scene = load_scenario("walking")
    assert [w.name for w in scene.walkers] == ["alice", "bob", "carol"]
    assert all(w.kind == "person" and w.speed > 0 for w in scene.walkers)


def test_the_command_line_names_a_walker_route_through_a_wall(tmp_path, capsys):
    from ontogeny.cli import main

    path = tmp_path / "walk.toml"
    path.write_text(
        "[room]\nwidth = 6\nheight = 4\n[robot]\nx = 1\ny = 2\n"
        "[[walkers]]\nname = 'pat'\nwaypoints = [[2, 1], [7.5, 1]]\nspeed = 1\n",
        encoding="utf-8",
    )
    assert main(["sim", "--scenario", str(path), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert (
        err == f"error: {path}: walkers[0].waypoints[1]: (7.5, 1) must be inside the 6 x 4 m room"
    )
    path.write_text(
        "[room]\nwidth = 6\nheight = 4\n[robot]\nx = 1\ny = 2\n"
        "[[walkers]]\nname = 'pat'\nwaypoints = [[2, 1], [5.9, 1]]\nspeed = 1\n",
        encoding="utf-8",
    )
    assert main(["sim", "--scenario", str(path), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "walkers[0].waypoints: the route of walkers[0] ('pat', person" in err
    assert "runs through a wall: the leg waypoints[0] -> waypoints[1]" in err
    assert "\n" not in err and "Traceback" not in err
