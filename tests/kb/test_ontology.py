"""The vocabulary's own behaviour: constraints hold, contexts list what fails, goals measure error."""

from __future__ import annotations

import math

import pytest

from kb.ontology import (
    Action,
    Behaviour,
    Constraint,
    Context,
    ControlLaw,
    Description,
    EndReason,
    PerceptGoal,
    Tracker,
)

# The paper's Figure 5, Action II: drive at an object that is ahead and not too close.
APPROACH = Action(
    Description("dist", Behaviour.DOWN, 0.19),
    Context(
        (
            Constraint("dist", ">=", 0.43),
            Constraint("angle", "<=", 132),
            Constraint("angle", ">=", 69),
        )
    ),
    ControlLaw(0.2, 0.0),
    precision=0.9,
    recall=0.8,
    repeatability=0.6,
)


def test_constraints_hold_on_their_side_and_measure_the_gap():
    at_least = Constraint("dist", ">=", 0.43)
    assert at_least.holds(0.43) and at_least.holds(2.0) and not at_least.holds(0.3)
    assert at_least.gap(0.3) == pytest.approx(0.13)
    assert at_least.gap(1.0) == 0.0
    at_most = Constraint("angle", "<=", 132)
    assert at_most.holds(100) and not at_most.holds(140)
    assert at_most.gap(140) == pytest.approx(8)


def test_a_context_lists_its_unsatisfied_constraints_and_missing_percepts():
    context = APPROACH.context
    assert context.holds({"dist": 1.0, "angle": 90.0})
    assert context.unsatisfied({"dist": 0.3, "angle": 90.0}) == (Constraint("dist", ">=", 0.43),)
    assert context.unsatisfied({"dist": 1.0}) == context.constraints[1:]
    assert Context().holds({})


def test_an_unknown_operator_and_a_nan_bound_are_refused():
    with pytest.raises(
        ValueError, match=r"operator must be one of \('<=', '>='\), actual value: '<'"
    ):
        Constraint("dist", "<", 1.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"value must be finite, actual value: nan"):
        Constraint("dist", "<=", math.nan)


def test_actions_print_in_the_papers_notation():
    assert str(APPROACH.description) == "dist(tau) down, -delta > 0.19"
    assert str(APPROACH.context) == "dist >= 0.43, angle <= 132, angle >= 69"
    assert str(APPROACH.control_law) == "drive = 0.2 m/s, turn = 0 rad/s"
    push = Description("loc", Behaviour.DIR, 0.21, direction="head", epsilon_prime=0.13)
    assert str(push) == "loc(tau) dir[head(rho)], ||delta|| > 0.21, epsilon' = 0.13"
    assert APPROACH.utility == pytest.approx((0.9 * 0.8 * 0.6) ** (1 / 3))


def test_descriptions_label_changes_as_the_paper_does():
    turn = Description("angle", Behaviour.UP, 12.0)
    assert turn.effect(13.0) and not turn.effect(11.0)
    assert APPROACH.description.effect(-0.2) and not APPROACH.description.effect(0.2)
    push = Description("loc", Behaviour.DIR, 0.21, direction="head", epsilon_prime=0.13)
    assert push.effect((0.3, 0.0), direction=(1.0, 0.0))
    assert not push.effect((0.0, 0.3), direction=(1.0, 0.0))  # sideways
    assert not push.effect((0.1, 0.0), direction=(1.0, 0.0))  # too small
    with pytest.raises(ValueError, match="direction exactly when its behaviour is dir"):
        Description("loc", Behaviour.DIR, 0.2)


def test_the_control_law_slows_down_near_the_goal():
    assert ControlLaw(0.2, 0.0).scaled(remaining=1.0, epsilon=0.19) == (0.2, 0.0)
    drive, _ = ControlLaw(0.2, 0.0).scaled(remaining=0.095, epsilon=0.19)
    assert drive == pytest.approx(0.1)


def test_goals_measure_their_error():
    place = PerceptGoal("recycle-bin", "label", "loc", "within", (3.0, 2.0), 0.15)
    assert place.satisfied((3.1, 2.0))
    assert place.error((4.0, 2.0)) == pytest.approx(0.85)
    face = PerceptGoal("recycle-bin", "label", "angle", "within", 90.0, 10.0)
    assert face.satisfied(85.0) and face.error(135.0) == pytest.approx(35.0)
    approach = PerceptGoal(7, "tracker", "dist", "<=", 1.0)
    assert approach.satisfied(0.9) and approach.error(1.8) == pytest.approx(0.8)
    assert str(place) == "loc(tau_recycle-bin) within 0.15 of (3, 2)"
    assert str(approach) == "dist(tau_tracker7) <= 1"


def test_a_tracker_is_alive_until_it_ends():
    assert Tracker(3, 1.0).alive
    ended = Tracker(3, 1.0, 4.5, EndReason.SPLIT)
    assert not ended.alive and str(ended) == "tau3 [1..4.5, split]"
