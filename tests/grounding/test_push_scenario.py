"""The paper's Table 1 start (``push``): the bin the robot will push is tracked while it pushes."""

from __future__ import annotations

import math

from ontogeny.experience import Experience
from ontogeny.experiments.perception import PerceptionScorer
from sim.sensors import STOP, MotorCommand


class SteerIntoTheBin:
    """Wait while the robot maps the room, then turn to the bin and push it (scripted from truth:
    a test may read it to drive; perception never does)."""

    def __init__(self) -> None:
        self.world = None

    def command(self, percepts) -> MotorCommand:  # noqa: ANN001 - the tick's Percepts
        t = percepts.t
        truth = self.world.truth()
        if not truth.objects["recycle-bin"].present or t < 4.0:
            return STOP
        robot, target = truth.robot, truth.objects["recycle-bin"].pose
        error = math.atan2(target.y - robot.y, target.x - robot.x) - robot.theta
        error = (error + math.pi) % (2 * math.pi) - math.pi
        return MotorCommand(0.2 if abs(error) < 0.2 else 0.0, max(-0.4, min(0.4, 2 * error)))


def test_the_bin_placed_in_push_is_tracked_while_the_robot_pushes_it():
    driver = SteerIntoTheBin()
    experience = Experience.in_world("push", seed=0, driver=driver)
    driver.world = experience.world
    start = experience.world.truth().objects["recycle-bin"].pose
    scorer = PerceptionScorer()
    tracked_while_touching = []
    for _frame, percepts, truth in experience.run(40.0):
        scorer.record(percepts, truth)
        bin_ = truth.objects["recycle-bin"]
        if bin_.present and math.dist(truth.robot[:2], bin_.pose[:2]) < 0.2 + bin_.radius + 0.05:
            tracked_while_touching.append(bool(percepts.trackers))
    end = experience.world.truth().objects["recycle-bin"].pose
    score = scorer.score()
    assert math.dist(start[:2], end[:2]) > 0.5, "the robot pushed the bin"
    assert score.detection_recall >= 0.99
    assert score.placement_latency_max_ticks <= 2
    assert len(tracked_while_touching) > 50 and all(tracked_while_touching)
