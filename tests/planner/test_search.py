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
