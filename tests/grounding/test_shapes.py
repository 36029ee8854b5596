"""Shapes: the error-vector kernel against its plain-Python reference, mu, consistent shapes, d."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.shapes.shape import (
    ShapeModel,
    consistent_shape,
    error_vector_reference,
    error_vectors,
    inconsistency,
    pack,
)
from grounding.shapes.shape_search import shape_distance
from kb.errors import ShapeError
from kb.ontology import SituatedView
from ontogeny.experiments.synthetic_views import circle_views
from sim.sensors import ANGLE_INCREMENT, ANGLE_MIN, Pose


def _wall_view(pose: Pose = Pose(0.0, 0.0, 0.0)) -> SituatedView:  # noqa: B008
    """A view whose support is beams 80..100, all reading 1 m; every other beam reads 8 m."""
    ranges = [8.0] * 181
    for i in range(80, 101):
        ranges[i] = 1.0
    return SituatedView(1, 0.0, (pose.x, pose.y), pose.theta, tuple(range(80, 101)), tuple(ranges))


def test_reference_left_right_interior_and_consistent() -> None:
    view = _wall_view()
    pose = Pose(0.0, 0.0, 0.0)
    left = ANGLE_MIN + ANGLE_INCREMENT * 101  # the left bounding ray: beam 101's bearing
    # Beyond the left ray at 1 m: e_L is the perpendicular onto the ray.
    angle = left + math.radians(5)
    kind, e = error_vector_reference(
        (math.cos(angle), math.sin(angle)), pose, view.support, view.ranges
    )
    assert kind == "L"
    assert math.hypot(*e) == pytest.approx(math.sin(math.radians(5)), rel=1e-9)
    # Beyond the right ray: e_R.
    kind, e = error_vector_reference((1.0, -0.5), pose, view.support, view.ranges)
    assert kind == "R"
    # Straight ahead, 0.7 m: in space the view saw empty up to 1 m; e_I is 0.3 m along the beam.
    kind, e = error_vector_reference((0.7, 0.0), pose, view.support, view.ranges)
    assert kind == "I"
    assert e == pytest.approx((0.3, 0.0), abs=1e-9)
    # Behind the reading: consistent.
    assert error_vector_reference((1.2, 0.0), pose, view.support, view.ranges) == ("", (0.0, 0.0))
    # Behind the sensor, to its left: onto the left ray's foot, which is the sensor itself.
    kind, e = error_vector_reference((-0.5, 0.1), pose, view.support, view.ranges)
    assert kind == "L" and e == pytest.approx((0.5, -0.1))


def test_kernel_agrees_with_the_reference() -> None:
    rng = np.random.default_rng(3)
    views = circle_views("l-shape", Pose(1.0, 2.0, 0.4), n_views=8, pose_noise=(0.03, 0.05), rng=4)
    model = pack(views)
    # Move the readings about so that every kind of vector occurs.
    model = model.with_poses(model.poses + rng.normal(0, [0.08, 0.08, 0.1], model.poses.shape))
    vectors = error_vectors(model, model)
    world = model.world_points()
    kinds = set()
    for k in range(len(world)):
        for j in range(model.n_views):
            if j == model.owner[k]:
                continue
            pose = Pose(*model.poses[j])
            kind, e = error_vector_reference(
                tuple(world[k]), pose, model.supports[j], model.ranges[j]
            )
            kinds.add(kind)
            # The kernel's vectors are in b's frame; the reference's in the map's.
            local = np.array(e) @ np.array(
                [
                    [math.cos(pose.theta), -math.sin(pose.theta)],
                    [math.sin(pose.theta), math.cos(pose.theta)],
                ]
            )
            assert np.hypot(*vectors[k, j]) == pytest.approx(math.hypot(*e), abs=1e-9)
            assert vectors[k, j] == pytest.approx(local, abs=1e-9)
    assert {"L", "R", "I", ""} <= kinds


def test_mu_is_a_mean_per_reading_and_view_pair() -> None:
    views = circle_views("box-small", n_views=6, noise=0.0, rng=0)
    model = pack(views)
    assert inconsistency(model) == pytest.approx(model.mu)
    assert model.pairs == model.points.shape[0] * 5
    # Exact views of the true object are nearly consistent (only the beams' width remains).
    assert model.mu < 1e-6
    # Doubling the views leaves a mean, not a sum: the same order of size.
    twice = pack(circle_views("box-small", n_views=12, noise=0.0, rng=0))
    assert twice.mu < 1e-6


def test_consistent_shape_undoes_pose_errors() -> None:
    views = circle_views("recycle-bin", Pose(2.0, 1.0, 0.3), pose_noise=(0.02, 0.02), rng=1)
    raw = pack(views)
    fixed = consistent_shape(views)
    assert fixed.mu < raw.mu / 3
    assert fixed.mu < 5e-5
    # The object frame: the readings' centroid at the origin.
    assert np.abs(fixed.world_points().mean(axis=0)).max() < 1e-9


def test_distance_same_kind_small_different_kinds_large() -> None:
    a = consistent_shape(circle_views("recycle-bin", Pose(0.0, 0.0, 0.0), rng=1))
    b = consistent_shape(circle_views("recycle-bin", Pose(3.0, -1.0, 1.0), rng=2, start=0.3))
    c = consistent_shape(circle_views("box-medium", Pose(1.0, 1.0, 0.2), rng=3))
    same = shape_distance(a, b)
    assert same.distance < 3e-5
    assert shape_distance(a, c).distance > 10 * same.distance
    # T maps b's object frame onto a's: the bin turned by 1 rad, up to its half-turn symmetry.
    turn = (same.transform.theta + 1.0) % math.pi
    assert min(turn, math.pi - turn) < 0.05


def test_bad_shapes_are_one_clear_error() -> None:
    views = circle_views("box-small", n_views=3, rng=0)
    with pytest.raises(ShapeError, match="at least 2 situated views, actual count: 1"):
        pack(views[:1])
    edge = SituatedView(1, 0.0, (0.0, 0.0), 0.0, (0, 1, 2), tuple([1.0] * 181))
    with pytest.raises(ShapeError, match="support must lie inside the scan"):
        pack([views[0], edge])
    other = SituatedView(2, *tuple(views[1].__dict__.values())[1:])
    with pytest.raises(ShapeError, match="one tracker"):
        pack([views[0], other])


def test_shape_round_trips_as_kb_records() -> None:
    model = consistent_shape(circle_views("cylinder", rng=0))
    shape = model.to_shape()
    assert len(shape.views) == model.n_views and shape.inconsistency == pytest.approx(model.mu)
    again = pack(shape.views)
    assert isinstance(again, ShapeModel)
    assert again.mu == pytest.approx(model.thinned(10).mu, rel=1e-6)
