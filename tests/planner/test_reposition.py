"""Repositioning's way out of a pocket: the robot between the object and a room's corner."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.navigate import FreeSpace
from planner.paper_actions import PUSH
from planner.pose_simulation import simulate_poses
from planner.reposition import ESCAPES, reach
from sim.sensors import Pose

LOC, SIZE = (1.51, 3.18), 0.24
"""The bin near the top-left corner, as in Table 1's push trial 1 after two pushes."""
ROBOT = Pose(1.11, 3.39, -0.49)
"""The robot in the pocket between the bin and the corner, against the bin."""
GOAL = (3.0, 2.0)


def corner_room(top: int) -> np.ndarray:
    """A room of 0.1 m cells, 6 m wide, its top wall in row ``top`` (y = 0.1 * top - 0.1 m)."""
    occupied = np.zeros((62, top + 1), dtype=bool)
    occupied[0, :] = occupied[-1, :] = occupied[:, 0] = occupied[:, -1] = True
    return occupied


def pocket(top: int, seed: int):
    occupied = corner_room(top)
    origin = (-0.1, -0.1)
    walls = FreeSpace.from_occupied(occupied, origin, 0.1)

    def fits(p: Pose) -> bool:
        return walls.is_free((p.x, p.y)) and math.dist((p.x, p.y), LOC) >= 0.2 + 0.5 * SIZE

    # The poses lie behind the bin on the line from the goal through it, towards the corner:
    # their usual standoff (0.3 m further back) lies in the top wall's inflated band.
    sim = simulate_poses(PUSH, ROBOT, LOC, SIZE, target=GOAL, band=0.0375, fits=fits, rng=seed)

    def space_for(clearance: float) -> FreeSpace:
        return FreeSpace.from_occupied(
            occupied, origin, 0.1, avoid=[(LOC, SIZE)], clearance=clearance
        )

    return sim, space_for


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_in_the_corner_pocket_a_shorter_standoff_reaches_a_push_pose(seed):
    sim, space_for = pocket(38, seed)
    assert sim.kept
    start = (ROBOT.x, ROBOT.y)
    assert reach(sim.kept, start, space_for, escapes=ESCAPES[:1]) is None  # the usual way: none
    found = reach(sim.kept, start, space_for)
    assert found is not None
    assert found.standoff < ESCAPES[0][0]
    end = found.path.waypoints[-1]
    behind = found.candidate.pose.compose(Pose(-found.standoff, 0.0, 0.0))
    assert math.dist(end, (behind.x, behind.y)) < 1e-9
    for a, b in zip(found.path.waypoints[1:], found.path.waypoints[2:], strict=False):
        assert found.space.line_free(a, b)
    # The pose still points the push at the goal and has the bin ahead, on the bumper.
    assert all(c.holds for c in found.candidate.checks)


def test_a_pocket_too_tight_for_any_standoff_is_reported_as_none():
    sim, space_for = pocket(37, 0)
    assert sim.kept
    assert reach(sim.kept, (ROBOT.x, ROBOT.y), space_for) is None
