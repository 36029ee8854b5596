"""Figure 5's actions I-III and the mirrors of I and II, written by hand: the planner's test set.

These are the paper's learned actions copied from its Figure 5, not learned here. They let the
planner be built and tested without a simulator (as pyperplan's searches are tested on hand-made
tasks), and let ``ontogeny goal --actions paper`` run before actions are learned, labelled so.
The paper gives no precision, recall or repeatability for them, so none is invented: they are
``hand_made`` and their U prints as ``n/a`` (their figures are 0, equal for all, so no hand-made
action is preferred to another by U).
"""

from __future__ import annotations

from kb.ontology import Action, Behaviour, Constraint, Context, ControlLaw, Description


def _action(
    description: Description, context: tuple[Constraint, ...], drive: float, turn: float
) -> Action:
    return Action(description, Context(context), ControlLaw(drive, turn), hand_made=True)


AHEAD = (Constraint("angle", ">=", 69.0), Constraint("angle", "<=", 132.0))

TURN_LEFT_OF = _action(Description("angle", Behaviour.UP, 12.0), (), 0.0, -0.4)
"""Action I: turning clockwise moves the object's angle up (towards the robot's left)."""
TURN_RIGHT_OF = _action(Description("angle", Behaviour.DOWN, 12.0), (), 0.0, 0.4)
"""Action I's mirror: turning counter-clockwise moves the angle down."""
APPROACH = _action(
    Description("dist", Behaviour.DOWN, 0.19), (Constraint("dist", ">=", 0.43), *AHEAD), 0.2, 0.0
)
"""Action II: driving forward brings an object ahead nearer."""
BACK_AWAY = _action(Description("dist", Behaviour.UP, 0.19), AHEAD, -0.2, 0.0)
"""Action II's mirror: driving backward takes an object ahead further away."""
PUSH = _action(
    Description("loc", Behaviour.DIR, 0.21, direction="head", epsilon_prime=0.13),
    (
        Constraint("dist", "<=", 0.22),
        Constraint("angle", ">=", 77.0),
        Constraint("angle", "<=", 112.0),
    ),
    0.2,
    0.0,
)
"""Action III: driving forward against an object ahead moves its loc along the robot's heading."""

PAPER_ACTIONS: tuple[Action, ...] = (TURN_LEFT_OF, TURN_RIGHT_OF, APPROACH, BACK_AWAY, PUSH)
"""Figure 5's actions I, II, III and the mirrors of I and II."""
