"""The object catalogue: kinds, cross-sections, masses, and floor friction that stops them."""

from __future__ import annotations

import itertools
import math

import pymunk
import pytest

from sim.objects import CATALOGUE, G, ObjectKind
from sim.robot import DRIVE_FORCE
from sim.sensors import Pose


def signature(kind: ObjectKind) -> tuple:
    """What tells cross-sections apart up to a rigid motion: parts, edge lengths, radii, area."""
    edges = sorted(
        round(math.dist(p[i], p[(i + 1) % len(p)]), 3) for p in kind.polygons for i in range(len(p))
    )
    radii = sorted(round(r, 3) for _, _, r in kind.circles)
    spread = sorted(round(math.hypot(cx, cy), 3) for cx, cy, _ in kind.circles)
    return (len(kind.polygons), tuple(edges), tuple(radii), tuple(spread), round(kind.area, 4))


def test_the_catalogue_has_the_kinds_the_issue_names() -> None:
    assert len(CATALOGUE) >= 12
    for name in ("recycle-bin", "cylinder", "tube", "triangle", "l-shape", "chair"):
        assert name in CATALOGUE
    assert sum(name.startswith("box-") for name in CATALOGUE) >= 3
    assert len(CATALOGUE["chair"].circles) == 4 and not CATALOGUE["chair"].polygons
    assert len(CATALOGUE["triangle"].polygons[0]) == 3
    assert len(CATALOGUE["l-shape"].polygons) == 2
    assert any(not kind.pushable for kind in CATALOGUE.values())
    assert all(name == kind.name for name, kind in CATALOGUE.items())


def test_cross_sections_are_distinct() -> None:
    for a, b in itertools.combinations(CATALOGUE.values(), 2):
        assert signature(a) != signature(b), (a.name, b.name)


@pytest.mark.parametrize("kind", list(CATALOGUE.values()), ids=list(CATALOGUE))
def test_each_kind_is_realistic_and_well_formed(kind: ObjectKind) -> None:
    assert 0.1 <= kind.size <= 0.8
    assert 0.2 <= kind.mass <= 150.0
    assert 0.2 <= kind.floor_mu <= 1.0
    assert kind.pushable == (kind.floor_mu * kind.mass * G < DRIVE_FORCE)
    for poly in kind.polygons:  # convex and counter-clockwise, as pymunk wants
        for i in range(len(poly)):
            (x0, y0), (x1, y1), (x2, y2) = poly[i - 2], poly[i - 1], poly[i]
            assert (x1 - x0) * (y2 - y1) - (y1 - y0) * (x2 - x1) > 0
    space = pymunk.Space()
    body, shapes = kind.build(Pose(1.0, 2.0, 0.7))
    space.add(body, *shapes)
    space.step(0.01)
    assert body.mass == pytest.approx(kind.mass)
    assert body.moment == pytest.approx(kind.moment)
    assert tuple(body.center_of_gravity) == pytest.approx((0.0, 0.0), abs=1e-9)  # pose = centroid
    assert body.position == pytest.approx((1.0, 2.0)) and body.angle == 0.7


def test_pushable_is_against_the_robot_and_the_heavy_kinds_are_too_heavy() -> None:
    heavy = [k for k in CATALOGUE.values() if not k.pushable]
    assert all(k.floor_force > 2 * DRIVE_FORCE for k in heavy)  # not a close call
    assert all(k.floor_force < DRIVE_FORCE / 4 for k in CATALOGUE.values() if k.pushable)


@pytest.mark.parametrize("name", ["box-medium", "cylinder", "chair", "l-shape"])
def test_floor_friction_stops_a_sliding_object_like_coulomb_friction(name: str) -> None:
    kind = CATALOGUE[name]
    space = pymunk.Space()
    body, shapes = kind.build(Pose(0.0, 0.0, 0.0))
    space.add(body, *shapes, *kind.floor_joints(space.static_body, body))
    body.velocity = (0.5, 0.0)
    body.angular_velocity = 1.0
    for _ in range(120):
        space.step(1 / 60)
    # v^2 / (2 mu g), plus the half substep of pymunk's integrator at the start speed.
    stop = 0.5**2 / (2 * kind.floor_mu * G) + 0.5 / 60 / 2
    assert body.position.x == pytest.approx(stop, rel=0.05)
    assert body.velocity.length == 0.0 and body.angular_velocity == pytest.approx(0.0, abs=1e-12)


def test_a_kind_needs_a_positive_mass_and_a_shape() -> None:
    with pytest.raises(ValueError, match="^thing: mass must be positive, actual value: 0$"):
        ObjectKind("thing", "", 0, 0.5, circles=((0.0, 0.0, 0.1),))
    with pytest.raises(ValueError, match="^thing: a kind needs at least one polygon or circle$"):
        ObjectKind("thing", "", 1.0, 0.5)
