"""Push faces: the faces of a concept's shape, the face a push meets, and docking onto its line."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.faces import face_normals, push_heading
from planner.paper_actions import PUSH
from planner.pose_simulation import simulate_poses
from planner.situation import Situation
from planner.skills.dock import dock_error
from sim.sensors import Pose


def outline(width: float, depth: float, theta: float, n: int = 40) -> np.ndarray:
    """Readings along a box's four sides, the box turned by ``theta``."""
    w, d = width / 2, depth / 2
    t = np.linspace(-1.0, 1.0, n)
    sides = [
        np.column_stack((np.full(n, w), d * t)),
        np.column_stack((np.full(n, -w), d * t)),
        np.column_stack((w * t, np.full(n, d))),
        np.column_stack((w * t, np.full(n, -d))),
    ]
    c, s = math.cos(theta), math.sin(theta)
    return np.vstack(sides) @ np.array([[c, s], [-s, c]])


def test_the_faces_of_a_turned_box_are_its_sides_normals():
    normals = face_normals(outline(0.38, 0.28, math.radians(20.0)))
    got = sorted(round(math.degrees(a)) % 360 for a in normals)
    assert got == [20, 110, 200, 290]
    assert face_normals(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]])) == ()  # no area


def test_the_face_whose_push_direction_is_nearest_the_goal_is_chosen():
    """The goal due east of the object; the box turned 17 deg: pushing on its west face moves it
    at +17 deg (its other faces at 107, -163, -73), so the slant is +17 deg, and the heading
    leans towards it (or away) by at most the bound."""
    normals = face_normals(outline(0.38, 0.28, 0.0))
    head = math.radians(17.0)
    way, slant = push_heading((2.0, 2.0), (4.0, 2.0), head, normals, math.radians(5.0))
    assert math.degrees(slant) == pytest.approx(17.0, abs=1e-6)
    assert math.degrees(way) == pytest.approx(5.0, abs=1e-6)
    away, _ = push_heading((2.0, 2.0), (4.0, 2.0), head, normals, math.radians(5.0), away=True)
    assert math.degrees(away) == pytest.approx(-5.0, abs=1e-6)
    # A face within the bound: the heading is that face's push direction exactly.
    way, slant = push_heading((2.0, 2.0), (4.0, 2.0), math.radians(-93.0), normals, 0.1)
    assert math.degrees(slant) == pytest.approx(-3.0, abs=1e-6)
    assert way == pytest.approx(slant)
    # Without head(tau) or faces: the direction to the goal, no slant.
    assert push_heading((2.0, 2.0), (4.0, 2.0), None, normals, 0.1) == (0.0, None)
    assert push_heading((2.0, 2.0), (4.0, 2.0), head, (), 0.1) == (0.0, None)


def test_the_push_poses_take_the_faces_heading():
    normals = face_normals(outline(0.38, 0.28, 0.0))
    way, _ = push_heading((2.0, 2.0), (4.0, 2.0), math.radians(17.0), normals, math.radians(5.0))
    sim = simulate_poses(
        PUSH, Pose(5.0, 3.0, 0.0), (2.0, 2.0), 0.2, target=(4.0, 2.0), band=0.04, rng=1,
        heading=way,
    )  # fmt: skip
    behind = [c for c in sim.kept if abs(c.pose.theta - way) < 0.1]
    assert len(behind) > 5
    assert float(np.median([c.pose.theta for c in behind])) == pytest.approx(way, abs=0.01)


def test_docking_steers_back_onto_the_push_line():
    """The push line due east through the object at (2, 2): a robot 5 cm left of it, heading
    east, turns right (negative); on it, heading along it, it goes straight; facing off it,
    it turns back; without a line it centres the object."""
    seen = {"angle": 90.0, "dist": 0.3}
    left = Situation(0.0, Pose(1.5, 2.05, 0.0), 1, seen, (2.0, 2.0), 0.2)
    assert dock_error(left, 0.0) < -0.1
    on = Situation(0.0, Pose(1.5, 2.0, 0.0), 1, seen, (2.0, 2.0), 0.2)
    assert dock_error(on, 0.0) == pytest.approx(0.0, abs=1e-9)
    turned = Situation(0.0, Pose(1.5, 2.0, 0.2), 1, seen, (2.0, 2.0), 0.2)
    assert dock_error(turned, 0.0) == pytest.approx(-0.2)
    # No line: the bearing of loc(tau) (0.05 m left at 0.5 m), not the readings' angle.
    assert dock_error(Situation(0.0, Pose(1.5, 1.95, 0.0), 1, seen, (2.0, 2.0), 0.2), None) == (
        pytest.approx(math.atan2(0.05, 0.5))
    )
