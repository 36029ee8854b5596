"""The executor's place-goal rules on hand-made situations: a goal that holds is settled for when no
push pose can be reached."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from kb.ontology import PerceptGoal
from planner.ablation import ENV
from planner.execute import Executor
from planner.outcome import Outcome, Stop
from tests.planner.test_route import _Grid

GOAL = PerceptGoal("recycle-bin", "label", "loc", "within", (5.0, 2.0), 0.25)


class _Trace:
    def __init__(self) -> None:
        self.steps: list[str] = []

    def add(self, kind: str, summary: str, **kw: object) -> int:
        self.steps.append(f"{kind}: {summary}")
        return len(self.steps)


def _actor(loc: tuple[float, float], **kw: object) -> SimpleNamespace:
    grid = _Grid()
    grid.log_odds[56:64, 36:44] = 2.0
    situation = SimpleNamespace(loc=loc, t=10.0, tracker=1, in_view=True)
    situation.value = lambda percept: loc if percept == "loc" else None
    return SimpleNamespace(
        now=lambda: situation,
        step=lambda: situation,
        loop=SimpleNamespace(perception=SimpleNamespace(grid=grid)),
        observer=SimpleNamespace(size=0.2),
        trace=_Trace(),
        root=0,
        binder=SimpleNamespace(),
        **kw,
    )


def test_a_goal_that_holds_is_settled_for_when_no_push_pose_can_be_reached(monkeypatch):
    monkeypatch.delenv(ENV, raising=False)
    unreachable = Stop(Outcome.UNREACHABLE, "none of the best 8 of 71 poses ... can be reached", 3)
    actor = _actor((5.2, 2.05))  # 0.21 m from (5, 2): within the 0.25 m tolerance
    settled = Executor._settle_unreachable(actor, GOAL, True, unreachable)
    assert settled is not None and settled[0] is Outcome.SUCCEEDED
    assert "out of reach: none of the best 8" in settled[1]
    # Not when the goal does not hold, nor when the reposition ended for another cause.
    assert Executor._settle_unreachable(actor, GOAL, False, unreachable) is None
    timed_out = Stop(Outcome.TIMED_OUT, "the goal's bound", 3)
    assert Executor._settle_unreachable(actor, GOAL, True, timed_out) is None
    # Nor when the views while standing still do not confirm it (the object 0.3 m off).
    assert Executor._settle_unreachable(_actor((5.3, 2.0)), GOAL, True, unreachable) is None
    monkeypatch.setenv(ENV, "settle-unreachable")
    assert Executor._settle_unreachable(actor, GOAL, True, unreachable) is None


@pytest.mark.parametrize("names", ["settle-unreachable", "nav-stall"])
def test_the_new_rules_have_ablation_names(names):
    from planner.ablation import ABLATIONS

    assert names in ABLATIONS
