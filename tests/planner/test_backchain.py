"""Means-ends backchaining on Figure 5's hand-made actions, without a simulator (as pyperplan's tests)."""

from __future__ import annotations

import math

import pytest

from kb.ontology import Action, Behaviour, Constraint, Context, ControlLaw, Description, PerceptGoal
from planner.backchain import aim_of, backchain, constraint_goal
from planner.paper_actions import (
    APPROACH,
    BACK_AWAY,
    PAPER_ACTIONS,
    PUSH,
    TURN_LEFT_OF,
    TURN_RIGHT_OF,
)
from planner.preconditions import derived
from planner.situation import Situation
from planner.skills._law import broken_context
from sim.sensors import Pose

FACE = PerceptGoal("bin", "label", "angle", "within", 90.0, 10.0)
NEAR = PerceptGoal("bin", "label", "dist", "<=", 1.0)
PLACE = PerceptGoal("bin", "label", "loc", "within", (3.0, 2.0), 0.15)


ORIGIN = Pose(0.0, 0.0, 0.0)


def seen(angle: float, dist: float, pose: Pose = ORIGIN, loc=None) -> Situation:  # noqa: ANN001
    return Situation(0.0, pose, 1, {"angle": angle, "dist": dist}, loc, 0.2)


def test_an_object_to_the_left_is_faced_by_turning_counter_clockwise():
    choice = backchain(FACE, seen(135.0, 2.0), PAPER_ACTIONS)
    assert choice.action is TURN_RIGHT_OF  # angle down: turn +0.4 rad/s
    assert choice.action.control_law.turn > 0
    assert not choice.subgoals and not choice.simulate and choice.failure is None
    assert choice.leaf() is choice
    assert "above 90: down" in choice.difference


def test_an_object_to_the_right_is_faced_by_turning_clockwise():
    choice = backchain(FACE, seen(50.0, 2.0), PAPER_ACTIONS)
    assert choice.action is TURN_LEFT_OF
    assert choice.action.control_law.turn < 0


def test_a_goal_at_its_aim_needs_nothing():
    choice = backchain(FACE, seen(91.0, 2.0), PAPER_ACTIONS)
    assert choice.satisfied and choice.action is None and choice.leaf() is choice


def test_a_failed_context_constraint_becomes_a_subgoal_achieved_first():
    # The object is off to the left beyond action II's angle <= 132 (and beyond where driving
    # reaches dist 1 from 2.8 m, 90 +- 10.3): turn first, then drive.
    choice = backchain(NEAR, seen(140.0, 2.8), PAPER_ACTIONS)
    assert choice.action is APPROACH
    assert [c.holds for c in choice.checks] == [True, True, False]
    assert choice.checks[2].what.startswith("angle <= 100.3 (where the drive reaches")
    assert choice.checks[2].value == 140.0
    (sub,) = choice.subgoals
    assert sub.goal.percept == "angle" and sub.goal.relation == "within"
    assert sub.goal.target == pytest.approx(90.0) and sub.goal.tolerance == pytest.approx(10.3)
    assert sub.action is TURN_RIGHT_OF and sub.depth == 1
    assert choice.leaf() is sub
    assert not choice.simulate


LEARNED_DRIVE = Action(
    Description("dist", Behaviour.DOWN, 0.098),
    Context((Constraint("angle", ">=", 36.0), Constraint("dist", ">=", 0.35))),
    ControlLaw(0.2, 0.0), 0.9, 0.96, 0.75,
)  # fmt: skip
"""A learned ``dist down`` as babbling gives it: its context holds 63 degrees off the heading."""


def test_a_learned_context_too_wide_to_reach_the_goal_is_tightened_to_face_first():
    actions = (TURN_LEFT_OF, TURN_RIGHT_OF, LEARNED_DRIVE)
    # 63 degrees to the right, 2.5 m: the learned context holds, but a straight drive would pass
    # the object 2.2 m off: the planner faces it first.
    choice = backchain(NEAR, seen(27.0, 2.5), actions)
    assert choice.action is LEARNED_DRIVE
    unmet = choice.unmet
    assert len(unmet) == 1 and unmet[0].what.startswith("angle >= 78.5 (where the drive reaches")
    (sub,) = choice.subgoals
    assert sub.goal.target == pytest.approx(90.0) and sub.action is TURN_LEFT_OF
    assert choice.leaf() is sub and not choice.simulate
    # Nearly ahead the drive runs; nearer, the same lateral miss is a wider window.
    assert backchain(NEAR, seen(85.0, 2.5), actions).leaf().action is LEARNED_DRIVE
    assert backchain(NEAR, seen(70.0, 1.2), actions).leaf().action is LEARNED_DRIVE
    # Without a goal (or for another percept) the learned context is the precondition.
    assert derived(LEARNED_DRIVE, None, None, {"dist": 2.5}) == LEARNED_DRIVE.context.constraints


def test_a_drive_whose_object_drifts_off_the_heading_breaks_while_acting():
    aim = aim_of(NEAR, LEARNED_DRIVE.description.epsilon)
    failing: dict[str, int] = {}
    ahead, drifted = seen(88.0, 2.0), seen(70.0, 2.0)
    assert broken_context(LEARNED_DRIVE, ahead, aim, failing, NEAR) == ""
    assert broken_context(LEARNED_DRIVE, drifted, aim, failing, NEAR) == ""  # debounced
    why = broken_context(LEARNED_DRIVE, drifted, aim, failing, NEAR)
    assert why.startswith("context broke: angle >= ") and "observed 70" in why
    # The learned context alone would have driven on.
    assert broken_context(LEARNED_DRIVE, drifted, aim, {}, None) == ""


def test_once_the_subgoal_holds_the_action_itself_is_the_leaf():
    choice = backchain(NEAR, seen(100.0, 2.8), PAPER_ACTIONS)
    assert choice.action is APPROACH and not choice.unmet and choice.leaf() is choice


def test_several_failed_preconditions_at_once_ask_for_pose_simulation():
    # Far from the bin and not behind it: dist, angle and the heading all fail.
    choice = backchain(
        PLACE, seen(136.0, 2.7, Pose(3.5, 1.2, math.pi / 2), (1.4, 3.2)), PAPER_ACTIONS
    )
    assert choice.action is PUSH
    assert choice.simulate and len(choice.unmet) >= 2
    assert choice.leaf() is choice
    assert any(c.constraint is None and not c.holds for c in choice.checks)  # the heading


def test_behind_the_object_facing_the_goal_the_push_runs():
    # The robot at (1.0, 2.0) facing +x, the object 0.4 m ahead, the goal (3, 2) beyond it.
    choice = backchain(PLACE, seen(90.0, 0.2, Pose(1.0, 2.0, 0.0), (1.4, 2.0)), PAPER_ACTIONS)
    assert choice.action is PUSH and not choice.unmet and not choice.simulate
    assert "move it dir[head(rho)]" in choice.difference


def test_a_heading_that_misses_the_goal_is_an_unmet_precondition():
    choice = backchain(PLACE, seen(90.0, 0.2, Pose(1.0, 2.0, 0.3), (1.4, 2.1)), PAPER_ACTIONS)
    heading = choice.checks[-1]
    assert heading.constraint is None and not heading.holds
    # The object's way (robot centre through loc, 14 deg) against the direction to the goal (-3.6).
    assert heading.value == pytest.approx(
        math.degrees(math.atan2(0.1, 0.4)) + math.degrees(math.atan2(0.1, 1.6)), abs=0.05
    )


def test_no_action_for_the_difference_fails_with_the_reason():
    only_turns = (TURN_LEFT_OF, TURN_RIGHT_OF)
    choice = backchain(NEAR, seen(90.0, 2.0), only_turns)
    assert choice.failure == "no learned action moves dist(tau) down"
    assert choice.leaf() is choice


def test_a_percept_not_perceived_fails_with_that_reason():
    choice = backchain(NEAR, Situation(0.0, Pose(0, 0, 0), 1), PAPER_ACTIONS)
    assert choice.failure == "dist(tau) is not perceived"


def test_a_subgoal_that_would_undo_its_parent_is_a_cycle_and_pose_simulation_takes_over():
    # dist <= 0.22 from 0.3: action II brings dist down but needs dist >= 0.43; raising dist
    # would undo the goal above, so the chain stops and the robot must find a pose instead.
    goal = PerceptGoal("bin", "label", "dist", "<=", 0.22)
    choice = backchain(goal, seen(90.0, 0.3), PAPER_ACTIONS)
    assert choice.action is APPROACH
    (sub,) = choice.subgoals
    assert sub.failure is not None and sub.failure.startswith("a cycle")
    assert choice.simulate


def test_the_depth_bound_stops_a_chain():
    needs_angle = Action(
        Description("dist", Behaviour.DOWN, 0.19),
        Context((Constraint("angle", ">=", 100.0),)),
        ControlLaw(0.2, 0.0),
        0.9,
        0.9,
        0.9,
    )
    choice = backchain(NEAR, seen(90.0, 2.0), (needs_angle, TURN_LEFT_OF), max_depth=0)
    assert choice.subgoals[0].failure == "the depth bound 0 is reached"
    assert choice.simulate


def test_the_most_useful_applicable_action_is_chosen():
    weak = Action(APPROACH.description, Context(), ControlLaw(0.1, 0.0), 0.3, 0.3, 0.3)
    strong = Action(APPROACH.description, Context(), ControlLaw(0.2, 0.0), 0.95, 0.95, 0.95)
    blocked = Action(
        APPROACH.description,
        Context((Constraint("dist", "<=", 0.5),)),
        ControlLaw(0.3, 0.0),
        1.0,
        1.0,
        1.0,
    )
    choice = backchain(NEAR, seen(90.0, 2.0), (weak, blocked, strong, BACK_AWAY))
    assert choice.action is strong and choice.alternatives == 2


def test_aims_sit_inside_bounds_and_at_centres():
    assert aim_of(FACE).target == 90.0 and aim_of(FACE).band == 2.5
    near = aim_of(NEAR, 0.19)
    assert near.target == pytest.approx(1.0 - 0.25 * 0.19) and near.bound == "<="
    # Done at the aim, a margin past the bound (not at the bound, where noise straddles it).
    assert near.done(NEAR, 0.95) and not near.done(NEAR, 0.999) and not near.done(NEAR, 1.001)
    assert aim_of(NEAR).done(NEAR, 0.999)  # no epsilon, no margin: the goal itself


def test_a_constraint_with_a_partner_bound_aims_between_them():
    goal = constraint_goal(
        Constraint("angle", ">=", 77.0), PUSH.context.constraints, "bin", "label"
    )
    assert (goal.relation, goal.target, goal.tolerance) == ("within", 94.5, 17.5)
    lone = constraint_goal(
        Constraint("dist", ">=", 0.43), APPROACH.context.constraints, "bin", "label"
    )
    assert (lone.relation, lone.target) == (">=", 0.43)


def test_the_observer_takes_eq_14s_loc_when_perception_gives_it():
    from types import SimpleNamespace

    from kb.ontology import Snapshot
    from planner.situation import Observer

    snap = Snapshot(
        1.0, (88, 89, 90, 91, 92), (2.0, 0.0), 0.1, ((2.0, -0.1), (1.95, 0.0), (2.0, 0.1)), 3
    )
    observer = Observer(3)
    plain = SimpleNamespace(
        t=1.0, pose=ORIGIN, of=lambda k: {"angle": 90.0, "dist": 1.95} if k == 3 else {}
    )
    assert observer.observe(plain, (snap,)).loc[0] > 1.98  # the stand-in: behind the readings
    eq14 = SimpleNamespace(
        t=1.1,
        pose=ORIGIN,
        of=lambda k: {"angle": 90.0, "dist": 1.95, "loc": (2.1, 0.02)} if k == 3 else {},
    )
    assert observer.observe(eq14, (snap,)).loc == (2.1, 0.02)


def test_a_loc_goal_is_done_within_a_tighter_share_of_its_tolerance():
    """Table 1's push ends about its done band from the goal by the robot's estimate, and the
    truth about as far again: a loc goal's band is the smaller share."""
    from planner.backchain import LOC_PRECISION, PRECISION

    place = aim_of(PerceptGoal("bin", "label", "loc", "within", (3.0, 2.0), 0.15))
    face = aim_of(PerceptGoal("bin", "label", "angle", "within", 90.0, 10.0))
    assert place.band == pytest.approx(0.15 * LOC_PRECISION) and LOC_PRECISION < PRECISION
    assert face.band == pytest.approx(10.0 * PRECISION)


def test_success_is_confirmed_over_several_views_standing_still():
    from planner.outcome import confirm

    def views(*dists: float | None):  # noqa: ANN202
        it = iter(dists)

        def step() -> Situation:
            d = next(it)
            return Situation(0.0, ORIGIN, 1, {} if d is None else {"angle": 90.0, "dist": d})

        return step

    assert confirm(views(0.98, 0.97, 1.02, 0.99, 0.96), NEAR, 5) == pytest.approx(0.98)
    # One view past the bound by noise does not decide; most past it do, and so does losing
    # sight of the object in most views.
    assert confirm(views(0.98, 1.03, 1.02, 1.01, 0.96), NEAR, 5) is None
    assert confirm(views(0.98, None, None, None, 0.96), NEAR, 5) is None
