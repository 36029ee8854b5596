"""Scenarios: the built-in ones, TOML files, every rule's error message, random rooms."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from sim.errors import ScenarioError
from sim.objects import CATALOGUE
from sim.robot import ROBOT_RADIUS
from sim.scenario import (
    SCENARIO_NAMES,
    Event,
    builtin_path,
    load_scenario,
    random_scenario,
    scenario_from_dict,
)
from sim.sensors import Pose

KNOWN = ", ".join(sorted(CATALOGUE))

ROOM = """
[room]
width = 6.0
height = 4.0

[robot]
x = 1.0
y = 2.0
theta = 0.0
"""


def write(tmp_path: Path, text: str, name: str = "bad.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def refused(path: Path, message: str) -> None:
    with pytest.raises(ScenarioError, match=f"^{re.escape(f'{path}: {message}')}$"):
        load_scenario(path)


def test_every_builtin_loads_by_name_from_its_file() -> None:
    assert SCENARIO_NAMES[:5] == ("empty-room", "recycle-bin", "clutter", "push", "custom-kind")
    # issue 12's scene suite: a large hall, a corridor, walking people, rooms of other shapes
    assert SCENARIO_NAMES[5:] == ("hall", "corridor", "walking", "l-room", "pillars")
    for name in SCENARIO_NAMES:
        scenario = load_scenario(name)
        assert scenario.name == name
        assert scenario.source == str(builtin_path(name))
        assert scenario.description
    assert all(load_scenario(name).room == (6.0, 4.0) for name in SCENARIO_NAMES[:4])
    assert load_scenario("hall").room == (10.0, 8.0)


def test_the_default_recycle_bin_scenario() -> None:
    scenario = load_scenario()
    assert scenario.name == "recycle-bin"
    assert scenario.robot == Pose(1.0, 2.0, 0.0)
    (bin_,) = scenario.objects
    assert bin_.kind == "recycle-bin" and not bin_.present
    assert scenario.events == (Event(10.0, "place", bin_.name, Pose(2.5, 2.0, 0.0)),)
    # In the robot's view: ahead, well within the laser's +-90 degrees and 8 m.
    assert abs(math.atan2(2.0 - 2.0, 2.5 - 1.0)) < math.radians(30)


def test_push_starts_as_in_the_papers_table_1() -> None:
    scenario = load_scenario("push")
    (obj,) = scenario.objects
    assert math.dist(obj.pose[:2], (3.0, 2.0)) == pytest.approx(2.0, abs=0.1)  # "Move 2.0 m"
    robot = scenario.robot
    bearing = math.atan2(obj.pose.y - robot.y, obj.pose.x - robot.x) - robot.theta
    assert math.degrees(abs(bearing)) == pytest.approx(45, abs=5)  # "Face 45 degrees"
    assert CATALOGUE[obj.kind].pushable


def test_clutter_has_five_objects_of_different_kinds() -> None:
    scenario = load_scenario("clutter")
    assert len(scenario.objects) == 5
    assert len({o.kind for o in scenario.objects}) == 5
    assert all(o.present for o in scenario.objects)


def test_an_unknown_kind_lists_the_known_ones(tmp_path: Path) -> None:
    path = write(tmp_path, ROOM + '[[objects]]\nkind = "recycle-bn"\nx = 3.0\ny = 2.0\n')
    refused(path, f"objects[0].kind: unknown kind 'recycle-bn'; known kinds: {KNOWN}")


def test_overlapping_objects_are_refused(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        ROOM + '[[objects]]\nname = "a"\nkind = "box-medium"\nx = 3.0\ny = 2.0\n'
        '[[objects]]\nname = "b"\nkind = "cylinder"\nx = 3.3\ny = 2.0\n',
    )
    refused(path, "objects[1]: 'b' (cylinder) at (3.3, 2) overlaps objects[0] ('a') at t = 0 s")


def test_an_object_in_a_wall_is_refused(tmp_path: Path) -> None:
    path = write(tmp_path, ROOM + '[[objects]]\nkind = "crate"\nx = 5.9\ny = 2.0\n')
    refused(path, "objects[0]: 'crate' (crate) at (5.9, 2) overlaps a wall at t = 0 s")


def test_a_robot_inside_a_wall_is_refused(tmp_path: Path) -> None:
    path = write(tmp_path, ROOM.replace("x = 1.0", "x = 0.1"))
    refused(
        path,
        f"robot: the robot (a disc of radius {ROBOT_RADIUS:g} m) at (0.1, 2) is inside a wall of "
        f"the 6 x 4 m room; its centre must be at least {ROBOT_RADIUS:g} m from every wall",
    )


def test_a_robot_on_an_object_is_refused(tmp_path: Path) -> None:
    path = write(tmp_path, ROOM + '[[objects]]\nkind = "box-small"\nx = 1.3\ny = 2.0\n')
    refused(path, "robot: the robot at (1, 2) overlaps objects[0] ('box-small') at t = 0 s")


def test_negative_sizes_are_refused(tmp_path: Path) -> None:
    path = write(tmp_path, ROOM.replace("width = 6.0", "width = -6.0"))
    refused(path, "room.width: must be positive, actual value: -6.0")
    path = write(
        tmp_path, ROOM + "[[furniture]]\nx = 5.0\ny = 1.0\nwidth = 1.0\ndepth = -0.5\n", "f.toml"
    )
    refused(path, "furniture[0].depth: must be positive, actual value: -0.5")


def test_structural_mistakes_name_the_key(tmp_path: Path) -> None:
    refused(
        write(tmp_path, ROOM + "[colour]\nred = 1\n", "a.toml"),
        "colour: unknown key 'colour'; allowed keys: description, room, robot, kinds, "
        "furniture, objects, events, walkers",
    )
    refused(
        write(tmp_path, ROOM.replace("theta = 0.0", "heading = 0.0"), "b.toml"),
        "robot.heading: unknown key 'heading'; allowed keys: x, y, theta",
    )
    refused(write(tmp_path, ROOM.replace("y = 2.0", ""), "c.toml"), "robot.y: is required")
    refused(
        write(tmp_path, ROOM.replace("x = 1.0", 'x = "one"'), "d.toml"),
        "robot.x: must be a number, actual value: 'one'",
    )
    refused(
        write(tmp_path, "[robot]\nx = 1.0\ny = 1.0\n", "e.toml"),
        "room: is required (a table with width and height, m)",
    )


def test_a_file_that_is_not_toml_says_so(tmp_path: Path) -> None:
    path = write(tmp_path, "[room\nwidth = 6\n")
    with pytest.raises(ScenarioError, match=f"^{re.escape(str(path))}: not valid TOML: "):
        load_scenario(path)


def test_no_such_scenario() -> None:
    with pytest.raises(
        ScenarioError,
        match=re.escape(
            "nowhere: no such scenario: not a built-in name (empty-room, recycle-bin, clutter, "
            "push, custom-kind, hall, corridor, walking, l-room, pillars), nor random(SEED), "
            "nor a file"
        ),
    ):
        load_scenario("nowhere")


def test_the_timeline_is_checked(tmp_path: Path) -> None:
    bin_ = ROOM + '[[objects]]\nname = "bin"\nkind = "recycle-bin"\nx = 3.0\ny = 2.0\n'
    refused(
        write(tmp_path, bin_ + '[[events]]\nt = 1.0\naction = "place"\nobject = "bin"\n', "a.toml"),
        "events[0]: cannot place 'bin' at t = 1 s: it is already in the room",
    )
    refused(
        write(tmp_path, bin_ + '[[events]]\nt = 1.0\naction = "move"\nobject = "pot"\n', "b.toml"),
        "events[0].object: no object is called 'pot'; objects: bin",
    )
    refused(
        write(tmp_path, bin_ + '[[events]]\nt = 1.0\naction = "throw"\nobject = "bin"\n', "c.toml"),
        "events[0].action: must be one of place, remove, move, actual value: 'throw'",
    )
    refused(
        write(
            tmp_path, bin_ + '[[events]]\nt = -1.0\naction = "remove"\nobject = "bin"\n', "d.toml"
        ),
        "events[0].t: must be >= 0, actual value: -1.0",
    )
    twice = bin_ + "".join(
        f'[[events]]\nt = {t}\naction = "remove"\nobject = "bin"\n' for t in (2.0, 1.0)
    )
    refused(  # events run in time order: the later one in the file, at 1 s, removes it first
        write(tmp_path, twice, "e.toml"),
        "events[0]: cannot remove 'bin' at t = 2 s: it is not in the room (place it first)",
    )
    box = '[[objects]]\nname = "box"\nkind = "box-small"\nx = 4.0\ny = 2.0\n'
    refused(
        write(
            tmp_path,
            bin_ + box + '[[events]]\nt = 5.0\naction = "move"\nobject = "box"\nx = 3.1\ny = 2.1\n',
            "f.toml",
        ),
        "events[0]: 'box' (box-small) at (3.1, 2.1) overlaps objects[0] ('bin') at t = 5 s",
    )


def test_events_are_sorted_and_default_names_stay_unique(tmp_path: Path) -> None:
    text = (
        ROOM
        + "".join(f'[[objects]]\nkind = "tube"\nx = {x}\ny = 1.0\n' for x in (2.0, 3.0, 4.0))
        + '[[events]]\nt = 3.0\naction = "remove"\nobject = "tube-3"\n'
        + '[[events]]\nt = 1.0\naction = "move"\nobject = "tube"\nx = 2.0\ny = 3.0\n'
    )
    scenario = load_scenario(write(tmp_path, text, "tubes.toml"))
    assert scenario.name == "tubes"
    assert [o.name for o in scenario.objects] == ["tube", "tube-2", "tube-3"]
    assert [(e.t, e.action, e.object) for e in scenario.events] == [
        (1.0, "move", "tube"),
        (3.0, "remove", "tube-3"),
    ]
    assert scenario.events[0].pose == Pose(2.0, 3.0, 0.0)


def test_random_scenarios_are_valid_and_seeded() -> None:
    kinds, late = set(), 0
    for seed in range(150):
        scenario = random_scenario(seed)
        # Valid: rebuilding it through the validating path accepts it unchanged.
        again = scenario_from_dict(as_dict(scenario), f"random({seed})", name=scenario.name)
        assert again == scenario
        assert 4.0 <= scenario.width <= 8.0 and 3.0 <= scenario.height <= 6.0
        assert 1 <= len(scenario.objects) <= 6
        kinds |= {o.kind for o in scenario.objects}
        late += any(not o.present for o in scenario.objects)
    assert kinds == set(CATALOGUE)
    assert 40 < late < 110
    assert random_scenario(7) == random_scenario(7) == load_scenario("random(7)")
    assert random_scenario(7) != random_scenario(8)


def as_dict(scenario) -> dict:
    return {
        "room": {"width": scenario.width, "height": scenario.height},
        "robot": dict(zip(("x", "y", "theta"), scenario.robot, strict=True)),
        "furniture": [
            {
                "name": f.name,
                "x": f.pose.x,
                "y": f.pose.y,
                "theta": f.pose.theta,
                "width": f.width,
                "depth": f.depth,
            }
            for f in scenario.furniture
        ],
        "objects": [
            {
                "name": o.name,
                "kind": o.kind,
                "x": o.pose.x,
                "y": o.pose.y,
                "theta": o.pose.theta,
                "present": o.present,
            }
            for o in scenario.objects
        ],
        "events": [
            {"t": e.t, "action": e.action, "object": e.object}
            | ({} if e.pose is None else dict(zip(("x", "y", "theta"), e.pose, strict=True)))
            for e in scenario.events
        ],
        "description": scenario.description,
    }


def test_a_robot_in_the_middle_of_an_object_is_refused(tmp_path: Path) -> None:
    # pymunk gives a circle centred inside a polygon no penetration depth: still an overlap.
    path = write(tmp_path, ROOM + '[[objects]]\nkind = "crate"\nx = 1.0\ny = 2.0\n')
    refused(path, "robot: the robot at (1, 2) overlaps objects[0] ('crate') at t = 0 s")
