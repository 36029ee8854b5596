"""Figure 5's hand-made actions: no measured figures, so U is shown as n/a, never invented."""

from __future__ import annotations

from kb.ontology import Action, Behaviour, Context, ControlLaw, Description
from planner import PAPER_ACTIONS


def test_hand_made_actions_show_no_invented_utility():
    assert len(PAPER_ACTIONS) == 5
    assert all(a.hand_made and a.utility_text == "n/a" for a in PAPER_ACTIONS)
    assert all((a.precision, a.recall, a.repeatability) == (0.0, 0.0, 0.0) for a in PAPER_ACTIONS)
    learned = Action(
        Description("angle", Behaviour.UP, 12.0), Context(), ControlLaw(0.0, -0.4), 0.9, 0.8, 0.6
    )
    assert not learned.hand_made and learned.utility_text == f"{(0.9 * 0.8 * 0.6) ** (1 / 3):.2f}"
