"""The simulated world: determinism, pushing and stalling, walls, events, ground truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.lidar import LidarConfig, shape_geometry
from sim.objects import CATALOGUE
from sim.odometry import OdometryNoise
from sim.robot import ROBOT_RADIUS
from sim.scenario import scenario_from_dict
from sim.sensors import MAX_DRIVE, MAX_TURN, STOP, TICK, Body, MotorCommand
from sim.world import DT, World

EXACT = LidarConfig(noise_sigma=0.0, dropout_prob=0.0)


def room_with(*objects: dict, robot: dict | None = None, events: list | None = None):
    data = {
        "room": {"width": 6.0, "height": 4.0},
        "robot": robot or {"x": 1.0, "y": 2.0, "theta": 0.0},
        "objects": list(objects),
        "events": events or [],
    }
    return scenario_from_dict(data, "test")


def babble(seed: int, ticks: int) -> list[MotorCommand]:
    rng = np.random.default_rng(seed)
    drives, turns = (-0.2, 0.0, 0.2), (-0.4, 0.0, 0.4)
    out: list[MotorCommand] = []
    while len(out) < ticks:
        out += [MotorCommand(drives[rng.integers(3)], turns[rng.integers(3)])] * 10
    return out[:ticks]


def run(world: World, commands: list[MotorCommand]) -> list:
    return [world.step(c) for c in commands]


def test_world_is_a_body_and_starts_at_the_scenario() -> None:
    world = World("recycle-bin", seed=0)
    assert isinstance(world, Body)
    assert world.room == (6.0, 4.0)
    frame = world.reset(seed=0)
    assert frame.t == 0.0
    truth = world.truth()
    assert truth.robot == (1.0, 2.0, 0.0)
    assert (frame.odometry.x, frame.odometry.y, frame.odometry.theta) == (1.0, 2.0, 0.0)
    assert not truth.objects["recycle-bin"].present
    assert frame.scan.n == 181


def test_same_seed_gives_identical_frames_and_a_different_seed_differs() -> None:
    commands = babble(3, 150)
    a = run(World("clutter", seed=11), commands)
    b = run(World("clutter", seed=11), commands)
    c = run(World("clutter", seed=12), commands)
    assert all(fa == fb for fa, fb in zip(a, b, strict=True))  # scans compared bit for bit
    assert all(
        fa.scan.ranges.tobytes() == fb.scan.ranges.tobytes() for fa, fb in zip(a, b, strict=True)
    )
    assert any(fa.scan != fc.scan for fa, fc in zip(a, c, strict=True))
    assert a[-1].odometry != c[-1].odometry


def test_reset_with_the_seed_replays_the_run() -> None:
    commands = babble(4, 60)
    world = World("clutter", seed=5)
    first = run(world, commands)
    truth = world.truth()
    world.reset(seed=5)
    again = run(world, commands)
    assert first == again
    assert world.truth() == truth


def test_the_robot_follows_its_commands_in_free_space() -> None:
    world = World(room_with(robot={"x": 2.0, "y": 2.0, "theta": 0.0}), seed=0)
    run(world, [MotorCommand(0.2, 0.0)] * 20)  # 2 s
    pose = world.truth().robot
    assert pose.x == pytest.approx(2.4, abs=0.005)
    assert pose.y == pytest.approx(2.0, abs=1e-6)
    run(world, [MotorCommand(0.0, 0.4)] * 20)
    assert world.truth().robot.theta == pytest.approx(0.8, abs=0.01)
    assert world.truth().robot.x == pytest.approx(2.4, abs=0.005)


def test_noise_free_odometry_agrees_with_the_truth_while_nothing_blocks_the_robot() -> None:
    world = World(
        room_with(robot={"x": 3.0, "y": 2.0, "theta": 0.0}), odometry=OdometryNoise.none(), seed=0
    )
    frames = run(world, [MotorCommand(0.2, 0.4)] * 50)  # a 0.5 m radius circle, 10 s
    truth = world.truth().robot
    odo = frames[-1].odometry
    assert math.hypot(odo.x - truth.x, odo.y - truth.y) < 0.01
    assert abs(odo.theta - truth.theta) < 0.01


def test_pushing_a_light_box_moves_it_and_it_stops_when_the_robot_stops() -> None:
    world = World(room_with({"name": "box", "kind": "box-medium", "x": 2.0, "y": 2.0}), seed=0)
    run(world, [MotorCommand(0.2, 0.0)] * 80)  # 8 s at 0.2 m/s: contact after ~2.9 s
    pushed = world.truth().objects["box"].pose
    assert pushed.x > 2.8  # about 1 m further on
    assert abs(pushed.y - 2.0) < 0.05
    run(world, [MotorCommand(0.0, 0.0)] * 30)
    rest = world.truth().objects["box"].pose
    assert math.hypot(rest.x - pushed.x, rest.y - pushed.y) < 0.03  # no ice
    run(world, [MotorCommand(0.0, 0.0)] * 30)
    assert world.truth().objects["box"].pose == rest


@pytest.mark.parametrize("kind", ["crate", "filing-cabinet"])
def test_a_heavy_object_does_not_move_the_robot_stalls_and_odometry_drifts(kind: str) -> None:
    assert not CATALOGUE[kind].pushable
    world = World(room_with({"name": "heavy", "kind": kind, "x": 2.2, "y": 2.0}), seed=0)
    run(world, [MotorCommand(0.3, 0.0)] * 50)  # contact after ~3 s
    bumped = world.truth().objects["heavy"].pose
    frames = run(world, [MotorCommand(0.3, 0.0)] * 50)  # 5 s more, pushing all along
    truth = world.truth()
    assert bumped == pytest.approx((2.2, 2.0, 0.0), abs=3e-3)  # the impact may nudge it
    assert truth.objects["heavy"].pose == pytest.approx(bumped, abs=1e-6)  # pushing does not
    face = 2.2 - min(abs(x) for poly in CATALOGUE[kind].polygons for x, _ in poly)
    assert truth.robot.x == pytest.approx(face - ROBOT_RADIUS, abs=0.01)  # stalled at the face
    odo = frames[-1].odometry
    assert odo.x - truth.robot.x > 1.5  # the wheels turned all along: odometry over-reports


def test_the_robot_never_passes_into_a_wall_at_full_speed() -> None:
    # Full speed into each wall, straight and at an angle, then spinning at full rate against it.
    worst_first_contact = MAX_DRIVE * DT + 1e-3  # pymunk finds contacts after one substep
    for theta in (0.0, 0.3, math.pi / 2, 2.5, -math.pi / 2, math.pi):
        world = World(room_with(robot={"x": 3.0, "y": 2.0, "theta": theta}), seed=0)
        clear = []
        for i in range(400):
            world.step(MotorCommand(MAX_DRIVE, 0.0 if i < 250 else MAX_TURN))
            r = world.truth().robot
            clear.append(min(r.x, 6.0 - r.x, r.y, 4.0 - r.y) - ROBOT_RADIUS)
        assert min(clear) > -worst_first_contact, theta
        assert min(clear[-50:]) > -2e-3, theta  # settled against the wall: it holds
        assert min(clear[:-200]) < 0.01  # it did reach the wall


def test_backing_into_a_wall_at_full_speed_stays_outside_too() -> None:
    world = World(room_with(robot={"x": 1.0, "y": 2.0, "theta": 0.2}), seed=0)
    for _ in range(200):
        world.step(MotorCommand(-MAX_DRIVE, 0.0))
        r = world.truth().robot
        assert r.x > ROBOT_RADIUS - MAX_DRIVE * DT - 1e-3


def test_the_experimenter_places_the_bin_in_view_at_ten_seconds() -> None:
    world = World("recycle-bin", lidar=EXACT, seed=0)
    frames = run(world, [MotorCommand()] * 100)
    assert frames[98].t == pytest.approx(9.9)
    assert frames[99].t == pytest.approx(10.0)
    before, after = frames[98], frames[99]
    assert before.scan.ranges[90] == pytest.approx(5.0, abs=1e-5)  # the far wall
    # The bin (0.38 m deep along x, centred at 2.5) faces the robot at 1.0: 1.31 m ahead.
    assert after.scan.ranges[90] == pytest.approx(2.5 - 0.19 - 1.0, abs=1e-5)
    truth = world.truth()
    assert truth.objects["recycle-bin"].present
    assert truth.beam_object[90] == "recycle-bin"
    assert truth.beam_object[0] is None and truth.beam_object[180] is None


def test_beam_object_names_exactly_the_beams_that_hit_objects() -> None:
    world = World("clutter", lidar=EXACT, seed=0)
    frame = world.step(MotorCommand(0.0, 0.3))
    truth = world.truth()
    bearings = frame.scan.bearings()
    pose = truth.robot
    for i, name in enumerate(truth.beam_object):
        r = float(frame.scan.ranges[i])
        x = pose.x + r * math.cos(pose.theta + bearings[i])
        y = pose.y + r * math.sin(pose.theta + bearings[i])
        inside = {
            o.name
            for o in truth.objects.values()
            if math.hypot(x - o.pose.x, y - o.pose.y) <= o.radius + 1e-6
        }
        if name is None:
            assert not inside  # a wall or the desk
        else:
            assert inside == {name}
    assert len(set(truth.beam_object) - {None}) >= 3


def test_events_remove_and_move_objects() -> None:
    scenario = room_with(
        {"name": "box", "kind": "box-small", "x": 3.0, "y": 2.0},
        events=[
            {"t": 0.5, "action": "remove", "object": "box"},
            {"t": 1.0, "action": "place", "object": "box", "x": 4.0, "y": 1.0},
            {"t": 1.5, "action": "move", "object": "box", "x": 2.0, "y": 3.0, "theta": 0.5},
        ],
    )
    world = World(scenario, lidar=EXACT, seed=0)
    hits = []
    for _ in range(20):
        world.step(MotorCommand())
        truth = world.truth()
        hits.append("box" in truth.beam_object)
        box = truth.objects["box"]
        if truth.t < 0.5 - 1e-9:
            assert box.present and box.pose[:2] == pytest.approx((3.0, 2.0))
        elif truth.t < 1.0 - 1e-9:
            assert not box.present
        elif truth.t < 1.5 - 1e-9:
            assert box.present and box.pose[:2] == pytest.approx((4.0, 1.0))
        else:
            assert box.pose == pytest.approx((2.0, 3.0, 0.5))
    assert hits[:4] == [True] * 4 and not any(hits[4:9]) and all(hits[9:])


def test_the_lasers_geometry_is_the_shapes_at_their_poses() -> None:
    # The world moves cached primitives with numba; shape_geometry reads pymunk: they must agree.
    world = World("clutter", lidar=EXACT, seed=0)
    for command in babble(9, 120):
        world.step(command)
    reference = shape_geometry(
        [s for s in world.space.shapes if s.body is not world.robot.body]  # walls and objects
    )
    ours = world.geometry
    key = lambda rows: sorted(map(tuple, np.round(rows, 9)))  # noqa: E731
    assert key(ours.segments) == key(reference.segments)
    assert key(ours.circles) == key(reference.circles)


def test_step_refuses_what_is_not_a_motor_command() -> None:
    world = World("empty-room", seed=0)
    with pytest.raises(TypeError, match="^command must be a MotorCommand, actual type: tuple$"):
        world.step((0.2, 0.0))  # type: ignore[arg-type]


def test_time_advances_one_tick_per_step_without_drift() -> None:
    world = World("empty-room", seed=0)
    frames = run(world, [MotorCommand()] * 1000)
    assert [f.t for f in frames[:3]] == [0.1, 0.2, 0.3]
    assert frames[-1].t == 100.0
    assert world.t == 1000 * TICK


def test_after_a_long_rest_the_robot_and_what_it_pushes_wake_up() -> None:
    # Resting bodies fall asleep in pymunk; the robot must not, and a contact must wake objects.
    world = World(room_with({"name": "box", "kind": "box-small", "x": 1.6, "y": 2.0}), seed=0)
    run(world, [MotorCommand()] * 50)  # 5 s at rest: the box sleeps
    assert world.truth().robot == pytest.approx((1.0, 2.0, 0.0), abs=1e-9)
    run(world, [MotorCommand(0.2, 0.0)] * 30)
    truth = world.truth()
    assert truth.robot.x == pytest.approx(1.6, abs=0.01)
    assert truth.objects["box"].pose.x == pytest.approx(
        truth.robot.x + ROBOT_RADIUS + 0.125, abs=0.01
    )


def test_the_experimenter_waits_until_the_robot_is_off_the_spot() -> None:
    # The bin is due at 10 s where the robot stands; it comes once the robot has moved away.
    scenario = room_with(
        {"name": "bin", "kind": "recycle-bin", "x": 2.5, "y": 2.0, "present": False},
        robot={"x": 2.5, "y": 2.0, "theta": 0.0},
        events=[{"t": 1.0, "action": "place", "object": "bin"}],
    )
    world = World(scenario, seed=0)
    run(world, [MotorCommand()] * 20)
    assert not world.truth().objects["bin"].present  # overdue, the robot is in the way
    placed_at = None
    for _ in range(40):
        x_before = world.truth().robot.x  # the experimenter looks at the start of the tick
        world.step(MotorCommand(-0.3, 0.0))
        if world.truth().objects["bin"].present and placed_at is None:
            placed_at = x_before
    assert placed_at is not None
    # Clear of the bin's half length (0.19) and the robot's radius, by at most a tick's travel.
    assert 0.0 <= 2.5 - placed_at - (0.19 + ROBOT_RADIUS) <= 0.03 + 1e-6
    assert world.truth().objects["bin"].pose == pytest.approx((2.5, 2.0, 0.0))


@pytest.mark.parametrize("kind", ["tube", "box-long", "chair"])
def test_an_object_pushed_into_a_wall_at_full_speed_stays_in_the_room(kind: str) -> None:
    world = World(room_with({"name": "it", "kind": kind, "x": 4.5, "y": 2.0, "theta": 0.3}), seed=0)
    run(world, [MotorCommand(MAX_DRIVE, 0.0)] * 150)  # reaches the wall after ~10 s
    for _ in range(60):  # then grinds against it, turning both ways
        world.step(MotorCommand(MAX_DRIVE, 0.5))
        truth = world.truth()
        obj = truth.objects["it"]
        segments = world.geometry.segments[
            world.geometry.owners[: len(world.geometry.segments)] == 1
        ]
        circles = world.geometry.circles
        xs = np.concatenate((segments[:, [0, 2]].ravel(), circles[:, 0] + circles[:, 2]))
        assert xs.max() < 6.0 + 0.01  # no part of it more than a centimetre into the wall
        assert truth.robot.x < 6.0 - ROBOT_RADIUS + 0.01
    assert obj.pose.x > 5.4  # it was pushed all the way


def test_the_robot_cannot_drive_between_a_chairs_legs() -> None:
    world = World(room_with({"name": "chair", "kind": "chair", "x": 3.0, "y": 2.0}), seed=0)
    run(world, [MotorCommand(0.3, 0.0)] * 100)
    truth = world.truth()
    # Pushed along in front of the robot, not passed under.
    assert truth.objects["chair"].pose.x - truth.robot.x > ROBOT_RADIUS
    assert truth.objects["chair"].pose.x > 3.5


def test_random_scenarios_run_and_keep_everything_in_the_room() -> None:
    for seed in range(12):
        world = World(f"random({seed})", seed=seed)
        run(world, babble(seed, 200))
        truth = world.truth()
        w, h = world.room
        assert ROBOT_RADIUS - 0.01 < truth.robot.x < w - ROBOT_RADIUS + 0.01
        assert ROBOT_RADIUS - 0.01 < truth.robot.y < h - ROBOT_RADIUS + 0.01
        for obj in truth.objects.values():
            assert 0.0 < obj.pose.x < w and 0.0 < obj.pose.y < h


def test_chipmunks_own_step_gives_the_frames_pymunks_step_does(monkeypatch) -> None:
    """With nothing pending the world steps chipmunk directly: the same frames, bit for bit, as
    through ``pymunk.Space.step`` (pushing a box, so contacts and sleeping are in play)."""
    import sim.world as world_module

    commands = [MotorCommand(0.3, 0.0)] * 40 + [MotorCommand(0.0, 0.8)] * 10 + [STOP] * 20

    box = {"name": "box", "kind": "box-small", "x": 1.6, "y": 2.0, "theta": 0.2, "present": True}

    def frames() -> tuple[list, tuple[float, float] | None]:
        world = World(room_with(box), seed=3)
        return [world.step(c) for c in commands], world.object_position("box")

    direct, pushed_to = frames()
    assert pushed_to is not None and pushed_to[0] > 1.8  # pushed: contacts were solved
    monkeypatch.setattr(world_module, "_plain", lambda space: False)
    through_pymunk, _ = frames()
    for a, b in zip(direct, through_pymunk, strict=True):
        assert a.scan == b.scan and a.odometry == b.odometry


def test_object_position_and_beam_owners_agree_with_the_truth() -> None:
    world = World("clutter", lidar=EXACT, seed=0)
    world.step(MotorCommand(0.0, 0.3))
    truth = world.truth()
    for name, thing in truth.objects.items():
        where = world.object_position(name)
        if thing.present:
            assert where == (thing.pose.x, thing.pose.y)
        else:
            assert where is None
    owners = world.beam_owners()
    names = world.beam_objects()
    assert owners.dtype == np.int64 and owners.shape == (181,)
    assert ((owners > 0) == (names != None)).all()  # noqa: E711 - an object array
    by_owner = {int(o): n for o, n in zip(owners, truth.beam_object, strict=True)}
    assert by_owner.get(0) is None and len(set(by_owner.values())) == len(by_owner)
    with pytest.raises(KeyError):
        world.object_position("no such object")


def test_worlds_of_the_same_room_share_its_static_segments_and_others_do_not() -> None:
    a = World(room_with(), seed=0)
    b = World(room_with(robot={"x": 2.0, "y": 1.5, "theta": 1.0}), seed=1)
    assert np.array_equal(a._static_segments, b._static_segments)
    data = {"room": {"width": 5.0, "height": 4.0}, "robot": {"x": 1.0, "y": 2.0, "theta": 0.0}}
    c = World(scenario_from_dict(data, "test"), seed=0)
    assert c._static_segments[:, [0, 2]].max() > 4.99  # the 5 m room's right wall
    assert not np.array_equal(a._static_segments, c._static_segments)
    for world in (b, c):  # kept (b) or made anew (c): the walls' own segments, in their order
        walls = shape_geometry([s for s in world.space.shapes if s.body is world.space.static_body])
        assert np.array_equal(walls.segments, world._static_segments)
