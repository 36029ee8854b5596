"""Tests of scan prediction: against the ray caster on a mapped room, and the simulator's real scan."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.map.occupancy import OccupancyGrid
from grounding.map.scan_prediction import Shapes, predict_scan
from kb.errors import PerceptionError
from sim.lidar import cast_rays
from sim.sensors import Pose

BEARINGS = -math.pi / 2 + math.pi / 180 * np.arange(181)
ROOM = np.array(
    [[0, 0, 6, 0], [6, 0, 6, 4], [6, 4, 0, 4], [0, 4, 0, 0], [4, 3, 4.5, 3.5], [1, 0, 1, 0.6]],
    dtype=np.float64,
)
NO_CIRCLES = np.zeros((0, 3))
CELL = 0.05


def true_scan(pose: Pose, circles=NO_CIRCLES) -> np.ndarray:
    return cast_rays(pose.x, pose.y, pose.theta, BEARINGS, ROOM, circles, 8.0)[0]


def mapped_room(n=60, seed=0) -> OccupancyGrid:
    rng = np.random.default_rng(seed)
    grid = OccupancyGrid(center=(3.0, 2.0))
    for _ in range(n):
        pose = Pose(1.5 + 3 * rng.random(), 1.0 + 2 * rng.random(), rng.uniform(-math.pi, math.pi))
        ranges = true_scan(pose)
        grid.update(
            pose, np.where(ranges < 8, ranges + rng.normal(0, 0.01, 181), 8.0), BEARINGS, 8.0
        )
    return grid


@pytest.mark.parametrize("pose", [Pose(3.0, 2.0, 0.3), Pose(1.8, 1.2, 2.5), Pose(4.4, 2.6, -1.9)])
def test_the_predicted_scan_matches_the_ray_caster_on_a_mapped_room(pose):
    grid = mapped_room()
    error = np.abs(predict_scan(grid, pose, BEARINGS, 8.0) - true_scan(pose))
    assert np.mean(error < 2 * CELL) > 0.95
    assert np.median(error) < 0.02  # the surface patches place the walls below the cell size


def test_an_empty_map_predicts_no_returns_and_extra_shapes_are_cast_exactly():
    grid = OccupancyGrid(center=(3.0, 2.0))
    pose = Pose(1.0, 1.0, 0.2)
    assert (predict_scan(grid, pose, BEARINGS, 8.0) == 8.0).all()
    post = np.array([[2.0, 1.3, 0.2]])
    wall = np.array([[0.0, 3.0, 4.0, 3.0]])
    got = predict_scan(grid, pose, BEARINGS, 8.0, Shapes.of(segments=wall, circles=post))
    expected = cast_rays(pose.x, pose.y, pose.theta, BEARINGS, wall, post, 8.0)[0]
    np.testing.assert_allclose(got, expected, atol=1e-9)


def test_an_object_shape_moved_to_its_pose_cuts_the_beams_it_blocks():
    grid = mapped_room()
    pose = Pose(2.0, 2.0, 0.0)
    # a 0.4 m square crate, given in its own frame, put 1.5 m ahead and turned
    square = np.array(
        [
            [-0.2, -0.2, 0.2, -0.2],
            [0.2, -0.2, 0.2, 0.2],
            [0.2, 0.2, -0.2, 0.2],
            [-0.2, 0.2, -0.2, -0.2],
        ]
    )
    crate = Pose(3.5, 2.0, 0.4)
    shape = Shapes.of(segments=square).moved(crate)
    world_square = np.column_stack([crate.to_world(square[:, :2]), crate.to_world(square[:, 2:])])
    np.testing.assert_allclose(shape.segments, world_square)
    got = predict_scan(grid, pose, BEARINGS, 8.0, shape)
    walls_and_crate = np.vstack([ROOM, world_square])
    truth = cast_rays(pose.x, pose.y, pose.theta, BEARINGS, walls_and_crate, NO_CIRCLES, 8.0)[0]
    on_crate = truth < true_scan(pose) - 0.01
    assert on_crate.sum() > 10
    np.testing.assert_allclose(got[on_crate], truth[on_crate], atol=1e-9)
    assert np.mean(np.abs(got - truth) < 2 * CELL) > 0.95


def test_bad_input_is_a_clear_error():
    grid = OccupancyGrid()
    with pytest.raises(PerceptionError, match="pose must be finite, actual value"):
        predict_scan(grid, Pose(math.nan, 0.0, 0.0), BEARINGS, 8.0)
    with pytest.raises(PerceptionError, match="range_max must be positive, actual value: 0.0"):
        predict_scan(grid, Pose(0.0, 0.0, 0.0), BEARINGS, 0.0)
    with pytest.raises(PerceptionError, match=r"circles must be an array \(k, 3\), actual shape"):
        Shapes.of(circles=np.ones((2, 2)))
    with pytest.raises(PerceptionError, match="a circle's radius must be >= 0"):
        Shapes.of(circles=np.array([[0.0, 0.0, -1.0]]))


def test_on_a_learned_map_most_beams_agree_with_the_simulators_scan():
    from grounding.actions.babbling import Babbler
    from grounding.pipeline import Perception
    from sim.world import World

    world = World("recycle-bin", seed=0)
    frame = world.reset(seed=0)
    perception = Perception(world.truth().robot)
    babbler = Babbler(0)
    plain, with_objects = [], []
    for k in range(400):
        frame = world.step(babbler.command(perception.update(frame)))
        if k % 50 == 49:
            # the test may read truth: the pose the scan was taken at and the objects' shapes
            truth = world.truth().robot
            real = np.asarray(frame.scan.ranges, dtype=np.float64)
            bearings, rmax = frame.scan.bearings(), frame.scan.range_max
            geometry = world.geometry
            walls = len(world._static_segments)
            objects = Shapes.of(segments=geometry.segments[walls:], circles=geometry.circles)
            seen = real < rmax
            for out, extra in ((plain, None), (with_objects, objects)):
                pred = predict_scan(perception.grid, truth, bearings, rmax, extra)
                out.append(np.mean(np.abs(pred[seen] - real[seen]) < 2 * CELL))
    assert np.mean(with_objects) > 0.95
    assert min(with_objects) > 0.9
    assert np.mean(with_objects) > np.mean(plain)  # the bin is not in the static map
