"""A tracked object pushed against a wall stays tracked, and far objects start trackers (issue 12).

The corridor's seed 1: the bin, pushed against the north wall, had its readings beside the wall's
cells taken as static (the held readings' map test), lost its tracker and joined the map for
32 s; a bucket 5.2 m off gave three readings one beam (9 cm) apart, short of the 10 cm a far
tracker's birth asked.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.map.occupancy import OccupancyGrid
from grounding.objects.motion import MotionConfig, held_readings
from grounding.objects.trackers import TrackerConfig, Trackers
from kb.errors import ConfigurationError
from kb.ontology import Snapshot
from ontogeny.experiments.perception import run_perception
from sim.sensors import Pose
from tests.grounding.mapped_wall import wall_at_x0


def _readings(laser: tuple[float, float], points: np.ndarray) -> np.ndarray:
    return np.hypot(points[:, 0] - laser[0], points[:, 1] - laser[1])


def test_readings_of_a_tracked_object_beside_a_wall_are_held_and_the_walls_are_not():
    grid = wall_at_x0()
    # an object's face 7 cm in front of the wall (beside the wall's cells), and the wall itself
    face = np.column_stack((np.full(9, 0.07), np.linspace(-0.1, 0.1, 9)))
    wall = np.column_stack((np.full(5, 0.003), np.linspace(-0.2, 0.2, 5)))
    points = np.vstack((face, wall))
    ranges = _readings((1.0, 0.0), points)
    circles = np.array([[0.15, 0.0, 0.35]])  # the tracker's circle, reaching over the wall
    assert grid.near_occupied_at(face).all()  # the old test: static by the wall's cells
    held = held_readings(points, ranges, 8.0, circles, grid, MotionConfig())
    assert held[:9].all() and not held[9:].any()
    old = held_readings(points, ranges, 8.0, circles, grid, MotionConfig(hold_surface=-1.0))
    assert not old.any()
    # outside every tracker's circle nothing is held
    far = held_readings(points, ranges, 8.0, np.array([[0.5, 2.0, 0.2]]), grid, MotionConfig())
    assert not far.any()


def test_a_held_reading_on_a_mapped_corner_is_the_maps():
    # a point-like patch (no line): within hold_surface of an occupied cell's endpoints' mean
    grid = OccupancyGrid(center=(1.0, 0.0))
    bearings = np.radians(np.arange(-90.0, 90.5, 1.0))
    leg = np.array([0.0, 0.0])  # a post 1 m ahead of the laser at (1, 0) facing -x
    ranges = np.full(bearings.shape, 8.0)
    ranges[90] = 1.0
    for _ in range(10):
        grid.update(Pose(1.0, 0.0, np.pi), ranges, bearings, 8.0)
    points = np.array([[leg[0] + 0.005, leg[1]], [leg[0] + 0.06, leg[1] + 0.02]])
    held = held_readings(
        points, _readings((1.0, 0.0), points), 8.0, np.array([[0.0, 0.0, 0.3]]), grid
    )
    assert held.tolist() == [False, True]


def _snap(r: float, n: int = 3, x: float = 5.2) -> Snapshot:
    return Snapshot(t=0.0, support=tuple(range(40, 40 + n)), center=(x, 0.0), radius=r)


def test_three_readings_a_beam_apart_far_off_start_a_tracker():
    increment = math.radians(1.0)

    def spacing(snapshot: Snapshot) -> float:  # the laser at the origin
        return increment * math.hypot(*snapshot.center)

    bucket = _snap(0.091)  # 5.2 m off: beams 9.1 cm apart, three readings a beam apart
    assert Trackers().update(0.0, (bucket,), spacing=spacing).started
    assert not Trackers().update(0.0, (bucket,)).started  # without the spacing: the 10 cm rule
    assert (
        not Trackers(TrackerConfig(far_birth_share=0.0))
        .update(0.0, (bucket,), spacing=spacing)
        .started
    )
    # bunched readings far off (less than the beams' spacing) are no far object
    assert not Trackers().update(0.0, (_snap(0.04),), spacing=spacing).started
    # near, where beams lie densely (1.2 cm at 0.7 m), the absolute 10 cm still rules: a face
    # seen edge-on spreads three readings along the beams over 8 cm
    assert not Trackers().update(0.0, (_snap(0.08, x=0.7),), spacing=spacing).started
    assert not Trackers().update(0.0, (_snap(0.2, n=2),), spacing=spacing).started


def test_far_birth_holds_from_where_beams_lie_a_chair_leg_apart():
    # pillars, seed 1: a long box 3.5 m off, half hidden by a pillar, showed three readings a
    # beam (6.1 cm) apart, an 8 cm circle, short of the 10 cm rule: beams farther apart than a
    # chair leg is thick (the map's dense range, 2.25 m for 1-degree beams) put at most one
    # reading on a leg, so three a beam apart are a face
    from grounding.map.occupancy import GridConfig

    increment = math.radians(1.0)

    def spacing(snapshot: Snapshot) -> float:  # the laser at the origin
        return increment * math.hypot(*snapshot.center)

    assert TrackerConfig().far_birth_spacing == GridConfig().dense_spacing
    assert Trackers().update(0.0, (_snap(0.08, x=3.5),), spacing=spacing).started
    # within the dense range (3.5 cm apart at 2 m) the 10 cm rule still holds
    assert not Trackers().update(0.0, (_snap(0.05, x=2.0),), spacing=spacing).started


def test_the_far_birth_settings_are_checked():
    with pytest.raises(ConfigurationError, match="far_birth_spacing"):
        TrackerConfig(far_birth_spacing=0.0)
    with pytest.raises(ConfigurationError, match="far_birth_share"):
        TrackerConfig(far_birth_share=-1.0)


@pytest.mark.slow
def test_the_corridors_bin_pushed_against_the_wall_stays_tracked():
    # corridor, seed 1, the first 112 s: the bin is pushed against the north wall (74-111 s) and
    # a bucket stands 5.2 m off (40-41.5 s). 99.9 % measured; 86.2 % with the old held test
    # (hold_surface < 0), 99.0 % without the far birth.
    score = run_perception("corridor", 112.0, seed=1).score
    assert score.detection_pairs > 1500
    assert score.detection_recall >= 0.995
    assert score.spurious_trackers == 0
