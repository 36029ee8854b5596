"""A robot stalled against a heavy object that hides the far wall: what the scan did not see."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.actions.action_data import Steps, TickRecorder, steps_from_log
from grounding.actions.pushability import push_episodes, push_records
from grounding.pipeline import Perception
from kb.ontology import Action, Behaviour, Context, ControlLaw, Description
from sim.scenario import scenario_from_dict
from sim.sensors import STOP, MotorCommand
from sim.world import World

PUSH = Action(
    Description("loc", Behaviour.DIR, 0.07, direction="head", epsilon_prime=0.4),
    Context(),
    ControlLaw(0.2, 0.0),
)


def cabinet_placed_ahead():
    """The trials' room, the robot mid-room facing +x, a filing cabinet put against its front at
    1 s on floor it saw clear (as ``ontogeny.experiments.action_trials`` does): its 0.62 m face
    hides the far wall, and the side walls run along the push."""
    return scenario_from_dict(
        {
            "room": {"width": 6.0, "height": 4.0},
            "robot": {"x": 2.0, "y": 2.0, "theta": 0.0},
            "objects": [
                {
                    "name": "cabinet",
                    "kind": "filing-cabinet",
                    "x": 2.0 + 0.2 + 0.235 + 0.01,
                    "y": 2.0,
                    "theta": 0.0,
                    "present": False,
                }
            ],
            "events": [{"t": 1.0, "action": "place", "object": "cabinet"}],
        },
        "stalled.toml",
    )


@pytest.mark.slow
def test_stalled_against_a_heavy_object_the_error_is_what_only_odometry_gave():
    world = World(cabinet_placed_ahead(), seed=3)
    frame = world.reset(seed=3)
    perception = Perception(world.truth().robot)
    recorder = TickRecorder(centre_fallback=False)
    start = world.truth().robot
    unobserved = np.zeros(2)
    for k in range(50):  # 2 s still, then 3 s of driving into the cabinet
        percepts = perception.update(frame)
        recorder.add(frame.t, frame.command, percepts)
        unobserved += percepts.unobserved
        frame = world.step(STOP if k < 19 else MotorCommand(0.2, 0.0))
    percepts = perception.update(frame)
    recorder.add(frame.t, frame.command, percepts)
    unobserved += percepts.unobserved
    truth, est = world.truth().robot, perception.pose
    assert abs(truth.x - start.x) < 0.05  # the cabinet holds the robot
    # the scan had nothing along the push: the estimate ran on with the wheels, and the
    # localizer says so: its error along x is the motion only odometry gave, to a centimetre
    error = est.x - truth.x
    assert error > 0.2
    assert unobserved[0] == pytest.approx(error, abs=0.01)
    assert abs(unobserved[1]) < 0.01
    # the tick record carries it, and a step's samples sum it over the step's ticks
    log = recorder.log()
    assert log.blind().sum(axis=0) == pytest.approx(unobserved)
    steps = steps_from_log(log)
    assert len(steps) == 0 or np.isfinite(steps.blind()).all()


def _pushed(robot_step: float, object_step: float, unobserved_step: float, n: int = 3) -> Steps:
    """One tracker pushed straight ahead (+x) for ``n`` 1 s steps: the pose estimate and Eq 14's
    loc advance by the given amounts a step, of which ``unobserved_step`` only odometry gave."""
    robot_x = np.arange(n + 1) * robot_step
    object_x = np.arange(n + 1) * object_step + 0.4
    pose = lambda x: np.column_stack((x, np.zeros(n), np.zeros(n)))  # noqa: E731
    return Steps(
        group=np.zeros(n, dtype=np.int64),
        tracker=np.full(n, 7, dtype=np.int64),
        t0=np.arange(n, dtype=np.float64),
        drive=np.full(n, 0.2),
        turn=np.zeros(n),
        angle0=np.full(n, 90.0),
        angle1=np.full(n, 90.0),
        dist0=np.full(n, 0.01),
        dist1=np.full(n, 0.01),
        loc0=np.column_stack((object_x[:-1], np.zeros(n))),
        loc1=np.column_stack((object_x[1:], np.zeros(n))),
        pose0=pose(robot_x[:-1]),
        pose1=pose(robot_x[1:]),
        steps=n,
        loc_source="eq14",
        loc_eq14=np.ones(n, dtype=bool),
        unobserved=np.column_stack((np.full(n, unobserved_step), np.zeros(n))),
    )


def test_a_push_whose_advance_only_odometry_saw_is_left_unjudged():
    # the scan saw the robot and the object advance 0.6 m: moved, judged
    seen = push_episodes(_pushed(0.2, 0.2, 0.0), PUSH)
    assert seen.moved.tolist() == [True] and seen.judged.tolist() == [True]
    # the same percepts, but the advance came from odometry alone (the far wall hidden): a
    # stalled robot with slipping wheels would look the same, so the episode cannot tell
    blind = push_episodes(_pushed(0.2, 0.2, 0.2), PUSH)
    assert blind.unobserved_along[0] == pytest.approx(0.6)
    assert blind.judged.tolist() == [False]
    assert push_records(_pushed(0.2, 0.2, 0.2), PUSH, ["crate"] * 3) == ()
    # a little unobserved motion that cannot change the answer leaves it judged
    some = push_episodes(_pushed(0.2, 0.2, 0.01), PUSH)
    assert some.judged.tolist() == [True] and some.moved.tolist() == [True]
    # the robot stalled, seen by the scan: not moved, judged
    stalled = push_records(_pushed(0.0, 0.0, 0.0), PUSH, ["crate"] * 3)
    assert [(r.subject, r.pushes, r.moved) for r in stalled] == [("crate", 1, 0)]


def test_steps_without_the_record_judge_every_episode():
    steps = _pushed(0.2, 0.2, 0.0)
    old = Steps(**{**steps.__dict__, "unobserved": np.zeros((0, 2))})  # a stored run's
    assert old.blind().shape == (3, 2) and not old.blind().any()
    assert push_episodes(old, PUSH).judged.tolist() == [True]
    both = Steps.concat([old, _pushed(0.2, 0.2, 0.2)])
    assert both.blind()[:, 0].tolist() == [0.0] * 3 + [0.2] * 3
    assert both.take(np.arange(6) >= 3).blind()[:, 0].tolist() == [0.2] * 3
    assert math.isclose(float(both.blind().sum()), 0.6)
