"""A box in the static map from t = 0, pushed away by the robot: tracked while it moves and after."""

from __future__ import annotations

import math

import pytest

from ontogeny.experience import Experience
from ontogeny.experiments.perception import MOVED_AWAY, PerceptionScorer
from sim.scenario import scenario_from_dict
from sim.sensors import STOP, MotorCommand

SCENE = {
    "room": {"width": 6.0, "height": 4.0},
    "robot": {"x": 1.5, "y": 2.0, "theta": 0.0},
    "objects": [{"kind": "box-small", "name": "box", "x": 2.2, "y": 2.0, "theta": 0.0}],
}


class PushThenBackOff:
    """Stand still for 9 s while the map is built (the box stands in it longer than
    ``GridConfig.vacated_after``), drive 0.2 m/s into the box for ``push`` s, stop, back off,
    then stand (a script by time: perception is not asked)."""

    def __init__(self, push: float) -> None:
        self.push = push

    def command(self, percepts) -> MotorCommand:  # noqa: ANN001 - the tick's Percepts
        t = percepts.t
        if t < 9.0:
            return STOP
        if t < 9.0 + self.push:
            return MotorCommand(0.2, 0.0)
        if t < 10.0 + self.push:
            return STOP
        if t < 12.0 + self.push:
            return MotorCommand(-0.15, 0.0)
        return STOP


@pytest.mark.slow
def test_a_box_in_the_map_from_the_start_pushed_half_a_metre_is_tracked_while_it_moves_and_after():
    scenario = scenario_from_dict(SCENE, "pushed-away test")
    experience = Experience.in_world(scenario, seed=0, driver=PushThenBackOff(push=4.5))
    start = experience.world.truth().objects["box"].pose
    scorer = PerceptionScorer(kinds=scenario.kinds)
    moving_tracked, after_tracked = [], []
    prev = start
    for _frame, percepts, truth in experience.run(21.0):
        scorer.record(percepts, truth)
        box = truth.objects["box"].pose
        away = math.dist(start[:2], box[:2]) > MOVED_AWAY
        on_box = any(
            s.tracker is not None and math.dist(s.center, box[:2]) < 0.25
            for s in percepts.snapshots
        )
        if away and math.dist(prev[:2], box[:2]) > 1e-3:
            moving_tracked.append(on_box)
        elif away and percepts.t > 17.0:
            after_tracked.append(on_box)
        prev = box
    end = experience.world.truth().objects["box"].pose
    score = scorer.score()
    assert math.dist(start[:2], end[:2]) > 0.45, "the robot pushed the box about half a metre"
    assert len(moving_tracked) > 10 and sum(moving_tracked) >= 0.9 * len(moving_tracked)
    assert len(after_tracked) > 20 and all(after_tracked), "at rest after the push, still tracked"
    assert score.moved_recall >= 0.9
    assert score.spurious_trackers == 0


@pytest.mark.slow
def test_a_box_pushed_a_few_centimetres_is_tracked_once_the_pose_is_certain_again():
    # pushed 4.6 cm: its old face's cells stay occupied (the beams on the new face stop within
    # their clearing margin), so only a face new to the map behind a surface still held says it
    # moved (grounding.objects.motion's through_fresh); before, it was never tracked (0 of 39 ticks)
    scenario = scenario_from_dict(SCENE, "short push test")
    experience = Experience.in_world(scenario, seed=0, driver=PushThenBackOff(push=2.1))
    start = experience.world.truth().objects["box"].pose
    after = []
    for _frame, percepts, truth in experience.run(20.0):
        box = truth.objects["box"].pose
        if percepts.t > 16.0:
            after.append(
                any(
                    s.tracker is not None and math.dist(s.center, box[:2]) < 0.25
                    for s in percepts.snapshots
                )
            )
    moved = math.dist(start[:2], box[:2])
    assert 0.03 < moved < 0.08, moved
    assert len(after) > 30 and all(after)
