"""Search for what is not in view: the map's frontiers, and a search that goes round an obstacle to find the object."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ontogeny.planning import run_goal
from planner.navigate import frontiers
from planner.outcome import Budget

SCENES = Path(__file__).resolve().parents[2] / "sim" / "scenarios" / "planner-dev"


class _Grid:
    """A hand-drawn map: log-odds per 5 cm cell, the ever-clear mark, occupancy above 0.5."""

    resolution = 0.05
    origin = (0.0, 0.0)

    def __init__(self, log_odds: np.ndarray) -> None:
        self.log_odds = log_odds
        self.ever_clear = log_odds < -3.0

    def occupied(self) -> np.ndarray:
        return self.log_odds > 0.5


def test_a_frontier_is_seen_floor_beside_floor_never_observed_pointing_into_it():
    lo = np.zeros((60, 40), dtype=np.float32)
    lo[:, :] = 0.0
    lo[0, :] = lo[-1, :] = lo[:, 0] = lo[:, -1] = 2.0  # walls
    lo[1:30, 1:-1] = -2.0  # the left half seen free; the right half never observed
    (frontier,) = frontiers(_Grid(lo))
    assert frontier.centre[0] == pytest.approx(29.5 * 0.05, abs=0.06)
    assert frontier.centre[1] == pytest.approx(1.0, abs=0.1)
    assert abs(math.remainder(frontier.towards, 2 * math.pi)) < 0.3  # into the unknown, +x
    # All of it seen: no frontier; a gap too small to look through is none either.
    lo[1:-1, 1:-1] = -2.0
    assert frontiers(_Grid(lo)) == []
    lo[40:42, 20:22] = 0.0
    assert frontiers(_Grid(lo)) == []


@pytest.mark.slow
def test_an_object_hidden_behind_a_cabinet_is_found_by_going_round_it():
    # Only the bin, behind the cabinet: the look around in place sees no object; the search
    # goes to the map's frontiers beside the cabinet and the nearest-tracker stand-in binds
    # the first tracker it finds there.
    # A 90 s budget: found within it, and a failure ends early instead of searching for 300 s.
    run = run_goal(
        "face recycle-bin", scenario=str(SCENES / "behind.toml"), seed=0, actions="paper",
        nearest=True, budget=Budget(seconds=90.0),
    )  # fmt: skip
    result = run.last
    steps = result.plan.steps
    look = next(s for s in steps if s.kind == "look")
    assert look.data["skill"] == "search" and look.data["found"], look.data
    assert len(look.data["looked"]) >= 2 and "frontier" in look.data["looked"][1]["why"]
    assert str(result.outcome) == "succeeded", result.reason
    robot, bin_xy = run.truth["robot_pose"], run.truth["objects"]["bin"]
    bearing = math.atan2(bin_xy[1] - robot[1], bin_xy[0] - robot[0]) - robot[2]
    assert abs(math.degrees(math.remainder(bearing, 2 * math.pi))) <= 10.0


def test_an_object_lost_beside_the_robot_is_looked_for_from_round_where_it_was_last(monkeypatch):
    from types import SimpleNamespace

    from kb.ontology import PerceptGoal
    from planner.ablation import ENV
    from planner.skills.search import LOOK_AGAIN, Search
    from sim.sensors import Pose

    monkeypatch.delenv(ENV, raising=False)
    lo = np.full((120, 80), -4.0, dtype=np.float32)  # a 6 x 4 m room, all of it seen free
    lo[0, :] = lo[-1, :] = lo[:, 0] = lo[:, -1] = 2.0
    lo[76:84, 36:44] = 2.0  # a pillar at (4.0, 2.0)
    grid = _Grid(lo)
    assert frontiers(grid) == []
    here = Pose(3.3, 2.0, 0.0)  # the robot where it lost the bin it pushed against the pillar
    last = (3.62, 2.05)
    actor = SimpleNamespace(
        now=lambda: SimpleNamespace(pose=here, t=50.0),
        binder=SimpleNamespace(seen_at={}, hidden={}),
        loop=SimpleNamespace(
            perception=SimpleNamespace(
                grid=grid, trackers=SimpleNamespace(out_of_view_snapshots=lambda: [])
            )
        ),
        tick=None,
    )
    goal = PerceptGoal("recycle-bin", "label", "loc", "within", (5.0, 2.0), 0.25)
    search = Search(goal, last=last)
    looked = [{"x": 3.3, "y": 2.0, "why": "here, turning in place"}]
    place = search._next_place(actor, looked, [])
    assert place is not None, "the room counted covered with the last place seen from one side"
    (x, y), heading, why = place
    assert why == "round where the object was last seen"
    assert math.dist((x, y), last) == pytest.approx(LOOK_AGAIN, abs=1e-6)
    assert math.dist((x, y), (here.x, here.y)) > 0.6
    assert abs(math.remainder(heading - math.atan2(last[1] - y, last[0] - x), 2 * math.pi)) < 1e-6
    # Looked from there too, the next is another side; switched off, the room is covered.
    looked.append({"x": x, "y": y, "why": why})
    other = search._next_place(actor, looked, [])
    assert other is not None and math.dist(other[0], (x, y)) > 0.6
    monkeypatch.setenv(ENV, "look-round")
    assert search._next_place(actor, looked[:1], []) is None


def _room_actor(binder, here):
    """A fake actor in a 6 x 4 m room seen free throughout, at ``here``."""
    from types import SimpleNamespace

    lo = np.full((120, 80), -4.0, dtype=np.float32)
    lo[0, :] = lo[-1, :] = lo[:, 0] = lo[:, -1] = 2.0
    return SimpleNamespace(
        now=lambda: SimpleNamespace(pose=here, t=10.0),
        binder=binder,
        loop=SimpleNamespace(
            perception=SimpleNamespace(
                grid=_Grid(lo), trackers=SimpleNamespace(out_of_view_snapshots=lambda: [])
            )
        ),
        tick=None,
        t0=0.0,
        budget=Budget(seconds=30.0),
    )


class _Doubtful:
    """A binder stand-in with trackers in doubt: 1 (most like the concept) and 2."""

    def __init__(self) -> None:
        self.seen_at = {1: (3.0, 1.0), 2: (5.0, 3.0)}
        self.hidden: dict = {}
        self.forgotten: list[int] = []

    def unsure(self, goal):
        return [(1, self.seen_at[1]), (2, self.seen_at[2])]

    def forget(self, tracker):
        self.forgotten.append(tracker)


def test_every_tracker_in_doubt_is_looked_at_again_before_any_a_third_time(monkeypatch):
    from kb.ontology import PerceptGoal
    from planner.ablation import ENV
    from planner.skills.search import AGAIN, Search
    from sim.sensors import Pose

    monkeypatch.delenv(ENV, raising=False)
    goal = PerceptGoal("recycle-bin", "label", "angle", "within", 90.0, 10.0)
    search = Search(goal)

    def places(ablate: str) -> list[str]:
        monkeypatch.setenv(ENV, ablate)
        actor = _room_actor(_Doubtful(), Pose(1.0, 2.0, 0.0))
        looked: list[dict] = []
        again: set[int] = set()
        whys = []
        for _ in range(3):
            (x, y), _heading, why = search._next_place(actor, looked, [], again)
            looked.append({"x": x, "y": y, "why": why})
            whys.append(why)
        return whys

    assert places("") == [f"{AGAIN} tau1, in doubt", f"{AGAIN} tau2, in doubt",
                          f"{AGAIN} tau1, in doubt"]  # fmt: skip
    # Switched off: both sides of the most like the concept before the next.
    assert places("breadth-first")[:2] == [f"{AGAIN} tau1, in doubt"] * 2


def test_a_tracker_in_doubt_is_looked_at_again_standing_facing_it(monkeypatch):
    from kb.ontology import PerceptGoal
    from planner.ablation import ENV
    from planner.skills.search import Search
    from sim.sensors import Pose

    goal = PerceptGoal("recycle-bin", "label", "angle", "within", 90.0, 10.0)
    calls: list[str] = []
    orig = Search._next_place

    def run(ablate: str) -> list[str]:
        monkeypatch.setenv(ENV, ablate)
        calls.clear()
        binder = _Doubtful()
        actor = _room_actor(binder, Pose(1.0, 2.0, 0.0))
        actor.trace = type("T", (), {"update": lambda *a, **k: None})()
        actor.laws = object()
        # The second place's views decide it, whether looked from standing or turning.
        found = iter([(), (7,)])

        def look(self, actor, looked, why):
            looked.append({"x": actor.now().pose.x, "y": actor.now().pose.y, "why": why})
            calls.append("look")
            return next(found)

        monkeypatch.setattr("planner.skills.search.begin", lambda *a, **k: 0)
        monkeypatch.setattr(Search, "_go", lambda self, actor, xy, heading: ())
        monkeypatch.setattr(Search, "_look", look)
        monkeypatch.setattr(
            Search, "_found", lambda self, actor: calls.append("dwell") or next(found)
        )
        # The robot reaches every place at once (_go is a stand-in): move it there.

        def next_place(self, actor, looked, skipped, again=None):
            place = orig(self, actor, looked, skipped, again)
            if place is not None:
                (x, y), _, _ = place
                actor.now = lambda: type("S", (), {"pose": Pose(x, y, 0.0), "t": 10.0})()
            return place

        monkeypatch.setattr(Search, "_next_place", next_place)
        segment = Search(goal).run(actor, 0)
        assert segment.found == (7,)
        return list(calls)

    assert run("") == ["dwell", "dwell"]  # two places, no turn round at either
    assert run("dwell") == ["look", "look"]
