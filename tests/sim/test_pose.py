"""The one SE(2) algebra on ``sim.sensors.Pose``: closed forms and properties."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.sensors import Pose, wrap_angle

coord = st.floats(-50.0, 50.0, allow_nan=False)
angle = st.floats(-10.0, 10.0, allow_nan=False)
poses = st.builds(Pose, coord, coord, angle)


def close(a: Pose, b: Pose, tol: float = 1e-9) -> bool:
    return (
        math.isclose(a.x, b.x, abs_tol=tol)
        and math.isclose(a.y, b.y, abs_tol=tol)
        and abs(wrap_angle(a.theta - b.theta)) < tol
    )


def test_closed_forms():
    a = Pose(1.0, 2.0, math.pi / 2)
    assert close(a.compose(Pose(1.0, 0.0, 0.0)), Pose(1.0, 3.0, math.pi / 2))
    assert close(a.compose(Pose(0.0, 1.0, math.pi / 2)), Pose(0.0, 2.0, -math.pi))
    assert close(a.inverse(), Pose(-2.0, 1.0, -math.pi / 2))
    assert close(a.relative(Pose(1.0, 5.0, 0.0)), Pose(3.0, 0.0, -math.pi / 2))
    assert close(Pose.identity().compose(a), a)
    np.testing.assert_allclose(
        a.to_world([(1.0, 0.0), (0.0, 1.0)]), [(1.0, 3.0), (0.0, 2.0)], atol=1e-12
    )
    np.testing.assert_allclose(
        a.to_local([(1.0, 3.0), (0.0, 2.0)]), [(1.0, 0.0), (0.0, 1.0)], atol=1e-12
    )


def test_wrap_angle_is_half_open():
    assert wrap_angle(math.pi) == pytest.approx(-math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(-math.pi)
    assert wrap_angle(7.0) == pytest.approx(7.0 - 2 * math.pi)


@given(poses)
def test_a_pose_composed_with_its_inverse_is_the_identity(a):
    assert close(a.compose(a.inverse()), Pose.identity(), 1e-7)
    assert close(a.inverse().compose(a), Pose.identity(), 1e-7)
    assert close(a.inverse().inverse(), a, 1e-7)


@given(poses, poses, poses)
def test_composition_is_associative(a, b, c):
    assert close(a.compose(b).compose(c), a.compose(b.compose(c)), 1e-6)


@given(poses, poses)
def test_relative_undoes_compose(a, b):
    assert close(a.relative(a.compose(b)), b, 1e-6)
    assert close(a.compose(a.relative(b)), b, 1e-6)
    assert close(a.relative(b), a.inverse().compose(b), 1e-6)


@given(poses, st.lists(st.tuples(coord, coord), min_size=1, max_size=8))
def test_points_into_and_out_of_a_frame(a, points):
    pts = np.array(points)
    world = a.to_world(pts)
    np.testing.assert_allclose(a.to_local(world), pts, atol=1e-8)
    # A point moves with the frame as a pose at that point does.
    for (px, py), (wx, wy) in zip(points, world, strict=True):
        moved = a.compose(Pose(px, py, 0.0))
        assert math.isclose(moved.x, wx, abs_tol=1e-8) and math.isclose(moved.y, wy, abs_tol=1e-8)
    # Distances are kept (a rigid transform).
    if len(pts) > 1:
        np.testing.assert_allclose(
            np.linalg.norm(world[1:] - world[0], axis=1),
            np.linalg.norm(pts[1:] - pts[0], axis=1),
            atol=1e-8,
        )
