"""The closed loop in grounding/: drivers see the tick's percepts, and a reactive one faces the bin."""

from __future__ import annotations

import math

from grounding.actions.babbling import Babbler
from grounding.loop import ClosedLoop, Driver, Hold
from grounding.pipeline import Perception, Percepts
from sim.scenario import load_scenario
from sim.sensors import STOP, MotorCommand, wrap_angle
from sim.world import World


class FaceTheTracker:
    """Turn towards the first tracker seen until its angle is within 5 of 90 (straight ahead)."""

    def __init__(self) -> None:
        self.seen: list[float] = []

    def command(self, percepts: Percepts) -> MotorCommand:
        angles = [percepts.of(t.id).get("angle") for t in percepts.trackers]
        angles = [a for a in angles if a is not None]
        if not angles:
            return STOP
        angle = angles[0]
        self.seen.append(angle)
        if abs(angle - 90.0) <= 5.0:
            return STOP
        return MotorCommand(0.0, 0.4 if angle > 90.0 else -0.4)  # a left object: turn CCW


def make_loop(scenario: str, seed: int = 0) -> tuple[ClosedLoop, World]:
    world = World(load_scenario(scenario), seed=seed)
    return ClosedLoop(world, Perception(world.scenario.robot), world.frame), world


def test_a_driver_that_reacts_to_percepts_ends_facing_the_object():
    loop, world = make_loop("push")
    driver = FaceTheTracker()
    assert isinstance(driver, Driver)
    for _ in loop.run(driver, 120):  # 12 s: the bin appears at 3 s, 46 degrees to the left
        pass
    assert driver.seen and driver.seen[0] > 120, "the bin was first seen well to the left"
    truth = world.truth()
    robot, bin_ = truth.robot, truth.objects["recycle-bin"].pose
    bearing = wrap_angle(math.atan2(bin_.y - robot.y, bin_.x - robot.x) - robot.theta)
    assert abs(math.degrees(bearing)) < 8.0, "the robot faces the bin (checked against truth)"
    assert abs(loop.percepts.of(loop.percepts.trackers[0].id)["angle"] - 90.0) <= 5.0


def test_runs_continue_where_the_last_stopped_with_another_driver():
    loop, world = make_loop("empty-room")
    first = list(loop.run(Hold(MotorCommand(0.0, 0.4)), 5))
    assert [round(t.frame.t, 6) for t in first] == [0.0, 0.1, 0.2, 0.3, 0.4]
    assert first[-1].frame.command == MotorCommand(0.0, 0.4)
    second = list(loop.run(Hold(STOP), 3))
    assert [round(t.frame.t, 6) for t in second] == [0.5, 0.6, 0.7]
    assert second[0].frame.command == STOP, "the new driver's command holds from its first step"
    assert loop.ticks == 8 and loop.percepts is second[-1].percepts


def test_the_babbler_is_a_driver_of_the_same_protocol():
    loop, _world = make_loop("empty-room")
    babbler = Babbler(5)
    commands = [tick.frame.command for tick in loop.run(babbler, 31)][1:]
    reference = Babbler(5)
    assert commands == [reference.at(round(0.1 * k, 10)) for k in range(30)]
