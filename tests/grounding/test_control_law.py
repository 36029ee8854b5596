"""The control law H as a driver of the closed loop (Eq 20-22): it turns the robot to face a bin."""

from __future__ import annotations

import pytest

from grounding.actions.control_law import ControlLawDriver, ControlLawError, percept_of
from grounding.loop import Hold
from kb.ontology import Action, Behaviour, Context, ControlLaw, Description
from ontogeny.experience import Experience
from sim.sensors import STOP

TURN_RIGHT = Action(
    Description("angle", Behaviour.DOWN, 12.0), Context(), ControlLaw(0.0, 0.4), 0.9, 0.9, 1.0
)
"""Figure 5's mirror of action I: turning counter-clockwise moves an object's angle down."""


def test_the_law_scales_down_near_the_goal_and_stops_past_it():
    law = ControlLawDriver(TURN_RIGHT, tracker=1, goal=90.0, rate=-23.0, latency=0.1)
    assert law.predicted(100.0) == pytest.approx(97.7)
    assert law.scale(law.predicted(140.0)) == 1.0
    assert law.scale(law.predicted(100.0)) == pytest.approx(7.7 / 12.0)
    assert law.scale(law.predicted(91.0)) == 0.0  # predicted past the goal already
    plain = ControlLawDriver(TURN_RIGHT, tracker=1)
    assert plain.scale(10.0) == 1.0


def test_a_goal_of_the_wrong_kind_is_a_clear_error():
    with pytest.raises(ControlLawError, match="must be a finite number, actual value: \\(3, 2\\)"):
        ControlLawDriver(TURN_RIGHT, tracker=1, goal=(3, 2))
    push = Action(
        Description("loc", Behaviour.DIR, 0.15, "head", 0.3), Context(), ControlLaw(0.2, 0.0)
    )
    with pytest.raises(ControlLawError, match="must be a point"):
        ControlLawDriver(push, tracker=1, goal=90.0)


def test_the_law_turns_the_robot_to_face_the_bin_and_stops():
    """push: the bin appears at t = 3 s, 46 degrees to the robot's left (angle ~136)."""
    experience = Experience.in_world("push", seed=0)
    for _ in experience.run(4.0, driver=Hold(STOP)):
        pass
    percepts = experience.loop.percepts
    (tracker,) = [t.id for t in percepts.trackers]
    start = percepts_angle = percept_of(percepts, tracker, "angle")
    assert start > 120
    law = ControlLawDriver(TURN_RIGHT, tracker, goal=90.0, rate=-23.0)
    commands = []
    for _frame, percepts, _ in experience.run(6.0, driver=law):
        commands.append(law.command(percepts))
    percepts_angle = percept_of(percepts, tracker, "angle")
    assert percepts_angle == pytest.approx(90.0, abs=6.0)
    assert commands[0].turn == pytest.approx(0.4)
    assert commands[-1].turn < 0.1, "scaled to (almost) nothing at the goal"
    assert law.command(percepts).drive == 0.0


def test_a_tracker_not_perceived_gives_stop():
    experience = Experience.in_world("empty-room", seed=0)
    (frame, percepts, _), *_ = experience.run(0.1)
    law = ControlLawDriver(TURN_RIGHT, tracker=7, goal=90.0)
    assert law.command(percepts) == STOP
    assert not law.reached(percepts)
