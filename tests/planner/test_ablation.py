"""The planner's stated constants switched off one at a time (the evaluation's ablation), and a place goal ended as soon as the map shows it impossible."""

from __future__ import annotations

import types

import numpy as np
import pytest

from kb.ontology import PerceptGoal
from planner.ablation import ENV, AblationError, off, parse
from planner.backchain import aim_of
from planner.outcome import Outcome, Stop
from planner.situation import Situation
from sim.sensors import Pose

APPROACH = PerceptGoal("recycle-bin", "label", "dist", "<=", 1.0)


def test_an_ablation_names_a_constant_or_is_refused():
    assert parse("") == ()
    assert parse("stop-margin, furniture") == ("stop-margin", "furniture")
    with pytest.raises(AblationError, match="actual value: 'margin'"):
        parse("margin")


def test_the_stop_margin_switched_off_aims_at_the_bound_itself(monkeypatch):
    assert aim_of(APPROACH, 0.2).target == pytest.approx(1.0 - 0.25 * 0.2)
    monkeypatch.setenv(ENV, "stop-margin")
    assert off("stop-margin") and not off("furniture")
    assert aim_of(APPROACH, 0.2).target == 1.0


def test_the_binding_margin_switched_off_binds_a_look_alike_within_it(monkeypatch):
    from planner.binding import ConceptBinder

    binder = ConceptBinder({1: None, 2: None}, {"recycle-bin": 1, "trash-can": 2})  # type: ignore[dict-item]
    for _ in range(5):
        for cid, cost in {1: 2.1e-6, 2: 2.9e-6}.items():
            binder.history.setdefault(7, {}).setdefault(cid, []).append(cost)
    assert binder.verdict(7, 1)[0] == "doubt"
    monkeypatch.setenv(ENV, "binding-margin")
    assert binder.verdict(7, 1)[0] == "yes"


class _Grid:
    resolution = 0.05
    origin = (0.0, 0.0)

    def __init__(self) -> None:
        self.log_odds = np.full((120, 80), -2.0, dtype=np.float32)
        self.log_odds[0, :] = self.log_odds[-1, :] = 2.0
        self.log_odds[:, 0] = self.log_odds[:, -1] = 2.0

    @property
    def ever_clear(self) -> np.ndarray:
        return self.log_odds < -1.0

    def occupied(self) -> np.ndarray:
        return self.log_odds > 0.5


class _Trace:
    def __init__(self) -> None:
        self.steps: list[str] = []

    def add(self, kind: str, summary: str, **_: object) -> int:
        self.steps.append(summary)
        return len(self.steps)


def _actor(grid: _Grid, target: tuple[float, float]) -> types.SimpleNamespace:
    return types.SimpleNamespace(
        _place=PerceptGoal("recycle-bin", "label", "loc", "within", target, 0.15),
        _no_route=0,
        loop=types.SimpleNamespace(perception=types.SimpleNamespace(grid=grid)),
        observer=types.SimpleNamespace(size=0.2),
        trace=_Trace(),
        root=0,
    )


def test_a_place_goal_ends_as_soon_as_the_growing_map_closes_its_target():
    from planner.execute import Executor

    grid = _Grid()
    actor = _actor(grid, (4.5, 2.0))
    s = Situation(10.0, Pose(1.0, 2.0, 0.0), 1, {"dist": 0.2}, (1.5, 2.0), 0.2)
    Executor._still_possible(actor, s)  # open floor: nothing to say
    # The robot comes to see a wall across the room, its gap wide enough for the object alone
    # but not for the object and the room the robot needs: no route, twice running.
    grid.log_odds[60:62, :] = 2.0
    grid.log_odds[60:62, 34:46] = -2.0
    Executor._still_possible(actor, s)
    with pytest.raises(Stop) as stop:
        Executor._still_possible(actor, s)
    assert stop.value.outcome is Outcome.FAILED and "no way exists" in stop.value.reason
    # A target the map now shows inside something ends at once, with that reason.
    grid.log_odds[60:62, 34:46] = 2.0
    actor = _actor(grid, (4.5, 2.0))
    with pytest.raises(Stop) as stop:
        Executor._still_possible(actor, s)
    assert "inside furniture" in stop.value.reason
    grid.log_odds[60:62, :] = -2.0
    grid.log_odds[86:94, 36:44] = 2.0
    actor = _actor(grid, (4.5, 2.0))
    with pytest.raises(Stop) as stop:
        Executor._still_possible(actor, s)
    assert "inside furniture" in stop.value.reason and actor.trace.steps
    # The object itself beside the target: its cells are not furniture.
    near = Situation(10.0, Pose(3.9, 2.0, 0.0), 1, {"dist": 0.2}, (4.3, 2.0), 0.2)
    Executor._still_possible(_actor(grid, (4.5, 2.0)), near)


def test_a_place_goal_that_holds_near_its_centre_is_settled_for_rather_than_repositioned(
    monkeypatch,
):
    from planner.backchain import Choice
    from planner.execute import settles

    place = PerceptGoal("recycle-bin", "label", "loc", "within", (3.0, 2.0), 0.15)
    reposition = Choice(place, (3.06, 2.0), False, simulate=True)
    push_on = Choice(place, (3.06, 2.0), False)
    assert settles(place, (3.06, 2.0), reposition)  # 0.06 m: within half the tolerance
    assert not settles(place, (3.06, 2.0), push_on)  # a push from here costs nothing: go on
    assert not settles(place, (3.10, 2.0), reposition)  # 0.10 m: nearer its edge than its centre
    assert not settles(place, (3.20, 2.0), reposition)  # not holding at all
    monkeypatch.setenv(ENV, "settle")
    assert not settles(place, (3.06, 2.0), reposition)


def test_the_commands_help_lists_every_constant_that_can_be_switched_off() -> None:
    from ontogeny.options import ABLATE_HELP_NAMES
    from planner.ablation import ABLATIONS

    assert ABLATE_HELP_NAMES.split(", ") == list(ABLATIONS)
