"""The object's own route: a target inside furniture is refused, a pillar on the straight line is pushed round."""

from __future__ import annotations

import math

import numpy as np

from kb.ontology import PerceptGoal
from planner.route import blocked_target, legs, object_route


class _Grid:
    """A hand-drawn 6 x 4 m map at 5 cm: log-odds per cell, the ever-clear mark, occupancy above 0.5."""

    resolution = 0.05
    origin = (0.0, 0.0)

    def __init__(self) -> None:
        lo = np.full((120, 80), -2.0, dtype=np.float32)  # seen free
        lo[0, :] = lo[-1, :] = lo[:, 0] = lo[:, -1] = 2.0  # walls
        self.log_odds = lo

    @property
    def ever_clear(self) -> np.ndarray:
        return self.log_odds < -1.0

    def occupied(self) -> np.ndarray:
        return self.log_odds > 0.5


def test_a_target_on_a_bench_seen_only_from_its_front_is_inside_furniture():
    grid = _Grid()
    # A bench against the top wall, 1.2 x 0.6 m: its front face seen, its inside never observed.
    grid.log_odds[92:116, 66:79] = 0.0
    grid.log_odds[92:116, 66] = 2.0
    grid.log_odds[92, 66:79] = grid.log_odds[115, 66:79] = 2.0
    why = blocked_target(grid, (5.2, 3.6), 0.18, loc=(2.0, 2.0))
    assert "inside furniture" in why, why
    # Its left side seen open (free floor joins it): still enclosed by the rays.
    grid.log_odds[92, 67:79] = -2.0
    grid.log_odds[80:92, 67:79] = -2.0
    assert "rays" in blocked_target(grid, (5.2, 3.6), 0.18, loc=(2.0, 2.0))
    grid.log_odds[92, 66:79] = 2.0
    # On its front face: occupied cells within the radius.
    assert "occupied" in blocked_target(grid, (5.2, 3.35), 0.18)
    # Open floor, and floor never observed in the open (a shadow) are not furniture.
    assert blocked_target(grid, (3.0, 2.0), 0.18, loc=(2.0, 2.0)) == ""
    grid.log_odds[40:60, 20:40] = 0.0  # a shadow: its border seen free
    assert blocked_target(grid, (2.5, 1.5), 0.18, loc=(1.0, 3.0)) == ""
    # Behind a pillar near a wall: floor never observed, reached round the pillar.
    grid.log_odds[20:28, 20:28] = 2.0
    grid.log_odds[20:28, 5:20] = 0.0
    assert blocked_target(grid, (1.2, 0.6), 0.18, loc=(3.0, 2.0)) == ""


def test_the_route_goes_round_a_pillar_on_the_straight_line_and_is_pushed_leg_by_leg():
    grid = _Grid()
    grid.log_odds[56:64, 36:44] = 2.0  # a 0.4 m pillar at (3.0, 2.0)
    path = object_route(grid, (1.5, 2.0), (4.5, 2.0), 0.18)
    assert path is not None and len(path.waypoints) > 2
    # Every leg stays clear of the pillar by the object's radius.
    for a, b in zip(path.waypoints, path.waypoints[1:], strict=False):
        for s in np.linspace(0, 1, 50):
            x, y = a[0] + (b[0] - a[0]) * s, a[1] + (b[1] - a[1]) * s
            assert max(abs(x - 3.0), abs(y - 2.0)) > 0.2 + 0.18 - 0.05
    goal = PerceptGoal("recycle-bin", "label", "loc", "within", (4.5, 2.0), 0.15)
    steps = legs(goal, path)
    assert steps[-1] == goal and all(g.tolerance == 0.15 for g in steps[:-1])
    assert [g.target for g in steps[:-1]] == list(path.waypoints[1:-1])
    # A wall across the room: no route.
    grid.log_odds[80:82, :] = 2.0
    assert object_route(grid, (1.5, 2.0), (4.5, 2.0), 0.18) is None
    assert math.isfinite(path.length)


def test_a_failed_push_names_the_furniture_on_its_way():
    from planner.route import blocked_way

    grid = _Grid()
    grid.log_odds[92:116, 66] = 2.0  # a bench's front face at y = 3.3
    why = blocked_way(grid, (5.2, 2.9), (5.2, 3.6), 0.18)
    assert "obstacle or furniture" in why and "(5.20, 3.1" in why, why
    assert blocked_way(grid, (2.0, 2.0), (3.0, 2.0), 0.18) == ""
    # An estimate off the map or inside a wall says nothing of the way.
    assert blocked_way(grid, (-0.1, 3.2), (5.2, 3.6), 0.18) == ""
    assert blocked_way(grid, (0.05, 2.0), (5.2, 3.6), 0.18) == ""


class _Room:
    """A 6 x 4 m room on a larger 8 x 6 m map at 5 cm: the floor outside never observed, as the
    robot's map is beyond walls it has not seen."""

    resolution = 0.05
    origin = (-1.0, -1.0)

    def __init__(self) -> None:
        lo = np.zeros((160, 120), dtype=np.float32)
        lo[20:140, 20:100] = -2.0  # the room's floor, seen free
        lo[20, 20:100] = lo[139, 20:100] = 2.0  # left and right walls
        lo[20:140, 20] = lo[20:140, 99] = 2.0  # bottom and top walls
        self.log_odds = lo

    @property
    def ever_clear(self) -> np.ndarray:
        return self.log_odds < -1.0

    def occupied(self) -> np.ndarray:
        return self.log_odds > 0.5


def _cell(x: float, y: float) -> tuple[int, int]:
    return round((x + 1.0) / 0.05), round((y + 1.0) / 0.05)


def test_a_bench_whose_front_is_seen_with_gaps_and_a_wall_never_seen_is_still_furniture():
    grid = _Room()
    # A bench 1.2 x 0.6 m in the top right corner, 0.15 m from the top wall: its inside and back
    # never observed, its front face seen with gaps narrower than the object.
    (i0, j0), (i1, j1) = _cell(4.4, 3.2), _cell(5.6, 3.8)
    grid.log_odds[i0 : i1 + 1, j0 : j1 + 4] = 0.0
    grid.log_odds[i0:i1:3, j0] = 2.0  # a dotted front face: one cell seen in three
    grid.log_odds[i0, j0:j1] = 2.0  # its left side
    grid.log_odds[i0 : i1 + 1, j0 - 3 : j0] = -0.3  # floor in front, seen by few beams
    grid.log_odds[20, 30:90] = 0.0  # most of the left wall never seen: the outside opens
    why = blocked_target(grid, (5.0, 3.5), 0.2, loc=(2.0, 1.5))
    assert "inside furniture" in why, why
    # The same target with the bench gone is open floor.
    grid.log_odds[i0 : i1 + 1, j0 : j1 + 1] = -2.0
    assert blocked_target(grid, (5.0, 3.5), 0.2, loc=(2.0, 1.5)) == ""


def test_the_route_never_leaves_the_floor_observed_through_a_wall_never_seen():
    grid = _Room()
    grid.log_odds[20, 30:90] = grid.log_odds[139, 30:90] = 0.0  # left and right walls never seen
    grid.log_odds[60:64, 20:100] = 2.0  # a wall across the room at x = 2
    # No way inside the room; none out through the walls never seen and round the outside.
    assert object_route(grid, (1.0, 1.0), (4.0, 1.0), 0.2) is None
    grid.log_odds[60:64, 75:99] = -2.0  # an opening at the top
    path = object_route(grid, (1.0, 1.0), (4.0, 1.0), 0.2)
    assert path is not None
    assert all(0.0 <= x <= 6.0 and 0.0 <= y <= 4.0 for x, y in path.waypoints), path.waypoints


def test_the_furniture_test_switched_off_refuses_nothing(monkeypatch):
    from planner.ablation import ENV

    grid = _Grid()
    grid.log_odds[56:64, 36:44] = 2.0
    assert "occupied" in blocked_target(grid, (3.0, 2.0), 0.18)
    monkeypatch.setenv(ENV, "furniture")
    assert blocked_target(grid, (3.0, 2.0), 0.18) == ""
