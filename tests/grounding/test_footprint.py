"""Footprint clearing: the cells under the robot's body are free (issue 12, random(4) seed 2).

The robot backed into a cylinder it had mapped from the start and pushed it 15 cm out of the
laser's view; no beam crossed the place it left, so the map kept its old face there, and the
cylinder's first readings when the robot turned round lay behind that face: static, untracked.
The robot's body had stood in those cells.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.map.footprint import footprint_radius
from grounding.map.occupancy import GridConfig, OccupancyGrid
from grounding.pipeline import PerceptionConfig
from kb.errors import ConfigurationError
from ontogeny.experience import Experience
from sim.scenario import scenario_from_dict
from sim.sensors import STOP, MotorCommand, Pose
from tests.grounding.mapped_wall import BEARINGS, wall_at_x0


def _look_away(grid: OccupancyGrid) -> None:
    """One update facing away from the wall, every beam a no-return: nothing hit now."""
    grid.update(Pose(1.0, 0.0, 0.0), np.full(BEARINGS.size, 8.0), BEARINGS, 8.0)


def test_the_cells_under_the_body_are_cleared_and_a_long_held_one_is_vacated():
    grid = wall_at_x0(70)  # held longer than GridConfig.vacated_after
    wall = grid.world_to_cell(np.array([[0.01, 0.0]]))[0]
    assert grid.log_odds[wall[0], wall[1]] > 0 and grid.occupied_since[wall[0], wall[1]] > 0
    field_before = grid.likelihood_field()[wall[0], wall[1]]
    assert field_before == 0.0
    # the body stands where the wall was mapped (as on the place an object was pushed from)
    _look_away(grid)
    grid.clear_footprint(0.0, 0.0, 0.12)
    assert grid.log_odds[wall[0], wall[1]] == grid.config.l_min
    assert grid.ever_clear[wall[0], wall[1]]
    assert grid.vacated[wall[0], wall[1]] == grid.n_updates
    assert grid.occupied_since[wall[0], wall[1]] == 0
    assert grid.likelihood_field()[wall[0], wall[1]] > 0.0  # the field forgets the cell
    # outside the radius the wall is whole
    far = grid.world_to_cell(np.array([[0.01, 0.3]]))[0]
    assert grid.log_odds[far[0], far[1]] > 0 and not grid.ever_clear[far[0], far[1]]


def test_a_cell_held_briefly_is_cleared_but_not_vacated_and_a_cell_hit_now_is_kept():
    grid = wall_at_x0(5)  # held for fewer updates than vacated_after: no evidence of a move
    wall = grid.world_to_cell(np.array([[0.01, 0.0]]))[0]
    _look_away(grid)
    grid.clear_footprint(0.0, 0.0, 0.12)
    assert grid.log_odds[wall[0], wall[1]] == grid.config.l_min
    assert grid.vacated[wall[0], wall[1]] == 0
    grid = wall_at_x0(5)  # the last update's readings ended on the wall: it is there
    before = grid.log_odds[wall[0], wall[1]]
    grid.clear_footprint(0.0, 0.0, 0.12)
    assert grid.log_odds[wall[0], wall[1]] == before
    assert not grid.ever_clear[wall[0], wall[1]]


def test_a_wall_the_body_touches_keeps_its_cells():
    # the robot's disc touching the wall (its centre body_radius from it, the pose off by 2 cm
    # towards it): the footprint's margin keeps every wall cell
    grid = wall_at_x0(70)
    occupied = grid.occupied().copy()
    radius = footprint_radius(0.2, GridConfig().footprint_margin, 2.0, 0.006)
    for y in np.linspace(-0.5, 0.5, 11):
        _look_away(grid)
        grid.clear_footprint(0.18, y, radius)
    assert (grid.occupied() | ~occupied).all()


def test_the_footprint_shrinks_with_the_pose_deviation_and_its_settings_are_checked():
    assert footprint_radius(0.2, 0.08, 2.0, 0.0) == pytest.approx(0.12)
    assert footprint_radius(0.2, 0.08, 2.0, 0.01) == pytest.approx(0.10)
    assert footprint_radius(0.2, 0.08, 2.0, 0.1) == 0.0  # a pose this uncertain clears nothing
    assert footprint_radius(0.2, 1.0, 2.0, 0.0) == 0.0  # a margin of the whole body: off
    with pytest.raises(ConfigurationError, match="footprint_margin"):
        GridConfig(footprint_margin=-0.01)


SCENE = {
    "room": {"width": 6.0, "height": 4.0},
    "robot": {"x": 1.5, "y": 2.0, "theta": 0.0},
    "objects": [{"kind": "cylinder", "name": "cylinder", "x": 2.3, "y": 2.0, "theta": 0.0}],
}
TURN = math.pi / 0.4  # half a turn at 0.4 rad/s


class BackIntoIt:
    """Face the cylinder 7 s (the map holds it longer than ``vacated_after``), turn round, back
    into it for 3 s (it is pushed about 15 cm, out of view all along), drive off 1.5 s and turn
    round again (a script by time: perception is not asked)."""

    def command(self, percepts) -> MotorCommand:  # noqa: ANN001 - the tick's Percepts
        t = percepts.t
        for until, command in (
            (7.0, STOP),
            (7.0 + TURN, MotorCommand(0.0, 0.4)),
            (10.0 + TURN, MotorCommand(-0.2, 0.0)),
            (11.5 + TURN, MotorCommand(0.2, 0.0)),
            (11.5 + 2 * TURN, MotorCommand(0.0, 0.4)),
        ):
            if t < until:
                return command
        return STOP


def _back_into_it(config: PerceptionConfig | None) -> list[tuple[int, int, bool]]:
    """Per tick after the push with the cylinder in view: its beams, how many are dynamic, and
    whether a tracked snapshot lies on it."""
    scenario = scenario_from_dict(SCENE, "backed-into test")
    experience = Experience.in_world(scenario, seed=0, driver=BackIntoIt(), config=config)
    start = experience.world.truth().objects["cylinder"].pose
    out = []
    for _frame, percepts, truth in experience.run(13.5 + 2 * TURN):
        cylinder = truth.objects["cylinder"].pose
        beams = [i for i, name in enumerate(truth.beam_object) if name == "cylinder"]
        if percepts.t > 11.5 + TURN and beams:
            tracked = any(
                s.tracker is not None and math.dist(s.center, cylinder[:2]) < 0.25
                for s in percepts.snapshots
            )
            out.append((len(beams), int(percepts.dynamic[beams].sum()), tracked))
    assert 0.12 < math.dist(start[:2], cylinder[:2]) < 0.2, "pushed about 15 cm"
    return out


def test_an_object_the_robot_backed_into_is_tracked_the_moment_it_comes_back_into_view():
    seen = _back_into_it(None)
    first = next(k for k, (beams, _, _) in enumerate(seen) if beams >= 3)
    assert seen[first][1] == seen[first][0], "its first readings are all dynamic"
    # from the first tick with readings enough to start a tracker (min_birth_points), tracked
    assert all(tracked for beams, _, tracked in seen[first:] if beams >= 4)
    # without the footprint, the map keeps the old face, and the first readings are static
    off = _back_into_it(PerceptionConfig(grid=GridConfig(footprint_margin=1.0)))
    first_off = next(k for k, (beams, _, _) in enumerate(off) if beams >= 4)
    assert not off[first_off][2] and off[first_off][1] == 0
