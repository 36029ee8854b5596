"""The catalogue of object kinds the experimenter can place, and how each becomes a pymunk body.

Each kind is its cross-section at laser height (about 30 cm above the floor, as on the paper's
Magellan Pro): convex polygons and circles in the object's own frame, centred on the centroid, with
a realistic mass and floor friction. The floor is not in the (top-down) physics; it acts through
a pivot joint and a gear joint from the static body to each object (pymunk's tank example), whose
force limits are the Coulomb friction ``mu m g`` and its torque. An object is pushable when that
friction is below what the robot's wheels can deliver (``sim.robot.DRIVE_FORCE``).

Walkers (``WALKER_KINDS``: a person) are kinematic bodies: they follow their path whatever they
meet, as the robot's own control body does, and push what stands in their way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from numbers import Real
from typing import Any

import pymunk

from sim.errors import ObjectKindError
from sim.robot import DRIVE_FORCE
from sim.sensors import Pose

G = 9.81
"""Gravity, m/s^2 (only for floor friction: the physics is top-down)."""
CONTACT_FRICTION = 0.5
"""Coulomb friction of an object's surface against the robot, walls and other objects."""

Point = tuple[float, float]
_SAMPLE_ANGLES = tuple(2 * math.pi * k / 64 for k in range(64))


def _polygon_area_centroid(points: tuple[Point, ...]) -> tuple[float, float, float]:
    area = cx = cy = 0.0
    for (x1, y1), (x2, y2) in zip(points, points[1:] + points[:1], strict=True):
        cross = x1 * y2 - x2 * y1
        area += cross
        cx += (x1 + x2) * cross
        cy += (y1 + y2) * cross
    area /= 2.0
    return abs(area), cx / (6.0 * area), cy / (6.0 * area)


def _finite(value: Any) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)


def _polygon_rule(points: tuple[Point, ...]) -> str | None:
    """What is wrong with ``points`` as a convex, counter-clockwise polygon, or None."""
    n = len(points)
    if n < 3:
        return f"must have at least 3 vertices, actual value: {points!r}"
    for i, p in enumerate(points):
        if not (isinstance(p, (tuple, list)) and len(p) == 2 and all(_finite(v) for v in p)):
            return f"vertex {i} must be (x, y), two finite numbers, actual value: {p!r}"
    for i in range(n):
        if points[i - 1] == points[i]:
            return f"repeats vertex {(i - 1) % n} at vertex {i}, {tuple(points[i])!r}"
    ring = zip(points, points[1:] + points[:1], strict=True)
    signed = sum(x1 * y2 - x2 * y1 for (x1, y1), (x2, y2) in ring)
    scale = max(math.dist(a, b) for a in points for b in points)
    turns: list[float] = []
    winding = 0.0
    for i in range(n):
        (x0, y0), (x1, y1), (x2, y2) = points[i - 1], points[i], points[(i + 1) % n]
        ax, ay, bx, by = x1 - x0, y1 - y0, x2 - x1, y2 - y1
        cross = ax * by - ay * bx
        # Collinear to within a micrometre over the polygon's size: pymunk would drop the vertex.
        turns.append(0.0 if abs(cross) <= 1e-6 * scale * math.hypot(bx, by) else cross)
        winding += math.atan2(cross, ax * bx + ay * by)
    at = next((i for i, c in enumerate(turns) if c == 0.0), None)
    if at is not None:
        return (
            f"has three vertices in a line at vertex {at}, {tuple(points[at])!r}: drop it "
            f"(a convex polygon turns at every vertex)"
        )
    left = [i for i, c in enumerate(turns) if c > 0]
    right = [i for i, c in enumerate(turns) if c < 0]
    if signed < 0 and not left:
        return (
            "is clockwise: list its vertices counter-clockwise (the same vertices in reverse "
            f"order), actual value: {points!r}"
        )
    if left and right:
        bad = right if signed > 0 else left
        k = bad[0]
        return (
            f"is not convex: it turns the wrong way at vertex {k}, {tuple(points[k])!r}; split "
            f"it into convex polygons, counter-clockwise (an L is two boxes)"
        )
    if abs(winding) > 3 * math.pi:
        return (
            f"winds round {round(abs(winding) / (2 * math.pi))} times (a star): a convex "
            f"polygon winds round once, actual value: {points!r}"
        )
    return None


def check_kind(kind: ObjectKind) -> None:
    """Check the rules every kind keeps, the catalogue's and a scenario's alike.

    A kind has a non-empty name, a finite positive mass and floor friction, at least one part;
    each polygon at least three vertices of finite coordinates, convex (turning at every
    vertex, winding round once) and counter-clockwise; each circle a finite centre and a
    positive radius.

    Raises:
        ObjectKindError: the first rule broken, naming the field and the value.
    """
    name = kind.name
    if not isinstance(name, str) or not name.strip():
        raise ObjectKindError(repr(name), "name", "must be a non-empty string")
    for key in ("mass", "floor_mu"):
        value = getattr(kind, key)
        if not _finite(value):
            raise ObjectKindError(name, key, f"must be a finite number, actual value: {value!r}")
        if value <= 0:
            raise ObjectKindError(name, key, f"must be positive, actual value: {value!r}")
    if not kind.polygons and not kind.circles:
        raise ObjectKindError(name, "", "a kind needs at least one polygon or circle")
    for i, poly in enumerate(kind.polygons):
        rule = _polygon_rule(tuple(tuple(p) if isinstance(p, list) else p for p in poly))
        if rule is not None:
            raise ObjectKindError(name, f"polygons[{i}]", rule)
    for i, circle in enumerate(kind.circles):
        if not (
            isinstance(circle, (tuple, list))
            and len(circle) == 3
            and all(_finite(v) for v in circle)
        ):
            raise ObjectKindError(
                name,
                f"circles[{i}]",
                f"must be (cx, cy, r), three finite numbers, actual value: {circle!r}",
            )
        if circle[2] <= 0:
            raise ObjectKindError(
                name, f"circles[{i}]", f"radius must be positive, actual value: {circle[2]!r}"
            )


@dataclass(frozen=True)
class ObjectKind:
    """A kind of object: its cross-section at laser height, mass and floor friction.

    Polygons must be convex and counter-clockwise (an L is two boxes); parts may touch but should
    not overlap (an overlap's area would count twice). The parts are shifted on construction so
    that their common centroid is the origin: an object's pose is its centroid's. Every rule
    (``check_kind``) is checked on construction.

    Args:
        name: the catalogue name (``recycle-bin``).
        description: what it is, in words.
        mass: kg.
        floor_mu: Coulomb friction coefficient against the floor.
        polygons: convex polygons, each a tuple of (x, y) vertices, m, object frame.
        circles: circles, each ``(cx, cy, r)``, m, object frame.

    Raises:
        ObjectKindError: a rule broken (a ``ValueError``), naming the field and the value.
    """

    name: str
    description: str
    mass: float
    floor_mu: float
    polygons: tuple[tuple[Point, ...], ...] = ()
    circles: tuple[tuple[float, float, float], ...] = ()
    areas: tuple[float, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        check_kind(self)
        parts = [_polygon_area_centroid(tuple(p)) for p in self.polygons]
        parts += [(math.pi * r * r, cx, cy) for cx, cy, r in self.circles]
        total = sum(a for a, _, _ in parts)
        gx = sum(a * x for a, x, _ in parts) / total
        gy = sum(a * y for a, _, y in parts) / total
        polygons = tuple(tuple((x - gx, y - gy) for x, y in p) for p in self.polygons)
        circles = tuple((cx - gx, cy - gy, r) for cx, cy, r in self.circles)
        object.__setattr__(self, "polygons", polygons)
        object.__setattr__(self, "circles", circles)
        object.__setattr__(self, "areas", tuple(a for a, _, _ in parts))

    @cached_property
    def area(self) -> float:
        """The cross-section's area, m^2."""
        return sum(self.areas)

    @cached_property
    def radius(self) -> float:
        """The bounding radius about the centroid, m."""
        far = [math.hypot(x, y) for p in self.polygons for x, y in p]
        far += [math.hypot(cx, cy) + r for cx, cy, r in self.circles]
        return max(far)

    @cached_property
    def size(self) -> float:
        """The largest extent of the cross-section (the diameter of its outline), m."""
        points = [(x, y) for p in self.polygons for x, y in p]
        for cx, cy, r in self.circles:
            points += [(cx + r * math.cos(a), cy + r * math.sin(a)) for a in _SAMPLE_ANGLES]
        return max(math.dist(a, b) for a in points for b in points)

    @cached_property
    def moment(self) -> float:
        """The moment of inertia about the centroid, kg m^2 (mass spread over the parts by area)."""
        total = self.area
        masses = [self.mass * a / total for a in self.areas]
        moment = sum(
            pymunk.moment_for_poly(m, p) for m, p in zip(masses, self.polygons, strict=False)
        )
        for m, (cx, cy, r) in zip(masses[len(self.polygons) :], self.circles, strict=True):
            moment += pymunk.moment_for_circle(m, 0.0, r, (cx, cy))
        return moment

    @property
    def floor_force(self) -> float:
        """The floor's sliding friction on the object, N."""
        return self.floor_mu * self.mass * G

    @property
    def pushable(self) -> bool:
        """Whether the robot's wheels can overcome the floor friction."""
        return self.floor_force < DRIVE_FORCE

    def build(
        self, pose: Pose, body_type: int = pymunk.Body.DYNAMIC
    ) -> tuple[pymunk.Body, tuple[pymunk.Shape, ...]]:
        """A new body of this kind at ``pose`` and its shapes (polygons first, then circles).

        The mass is spread over the parts by area, so pymunk computes a matching moment. The
        caller adds the body and the shapes to a space.
        """
        body = pymunk.Body(body_type=body_type)
        body.position = (pose.x, pose.y)
        body.angle = pose.theta
        total = self.area
        shapes: list[pymunk.Shape] = [pymunk.Poly(body, p) for p in self.polygons]
        shapes += [pymunk.Circle(body, r, (cx, cy)) for cx, cy, r in self.circles]
        for shape, area in zip(shapes, self.areas, strict=True):
            if body_type == pymunk.Body.DYNAMIC:
                shape.mass = self.mass * area / total
            shape.friction = CONTACT_FRICTION
            shape.elasticity = 0.0
        return body, tuple(shapes)

    def floor_joints(self, static: pymunk.Body, body: pymunk.Body) -> tuple[pymunk.Constraint, ...]:
        """The top-down floor friction of ``body``: a pivot and a gear joint to ``static``.

        ``max_bias = 0`` makes them pure velocity constraints, and their force limits make them
        Coulomb friction: the object slides only while something pushes harder than
        ``floor_force``, and stops as soon as it stops being pushed (no ice).
        """
        pivot = pymunk.PivotJoint(static, body, (0.0, 0.0), (0.0, 0.0))
        pivot.max_bias = 0.0
        pivot.max_force = self.floor_force
        gear = pymunk.GearJoint(static, body, 0.0, 1.0)
        gear.max_bias = 0.0
        # Friction torque ~ force times the radius of gyration (2/3 R for a uniform disc,
        # R/sqrt 2 for its gyration radius: close enough for a floor).
        gear.max_force = self.floor_force * math.sqrt(self.moment / self.mass)
        return pivot, gear


def _box(width: float, depth: float) -> tuple[Point, ...]:
    w, d = width / 2, depth / 2
    return ((-w, -d), (w, -d), (w, d), (-w, d))


def _regular(n: int, radius: float) -> tuple[Point, ...]:
    return tuple(
        (radius * math.cos(2 * math.pi * k / n), radius * math.sin(2 * math.pi * k / n))
        for k in range(n)
    )


def _legs(span_x: float, span_y: float, r: float) -> tuple[tuple[float, float, float], ...]:
    x, y = span_x / 2, span_y / 2
    return ((-x, -y, r), (x, -y, r), (x, y, r), (-x, y, r))


_KINDS = (
    ObjectKind(
        "recycle-bin",
        "a plastic office recycling bin, rectangular",
        2.5,
        0.45,
        polygons=(_box(0.38, 0.28),),
    ),
    ObjectKind("box-small", "a small cardboard cube", 1.5, 0.45, polygons=(_box(0.25, 0.25),)),
    ObjectKind("box-medium", "a square cardboard box", 4.0, 0.45, polygons=(_box(0.45, 0.45),)),
    ObjectKind("box-long", "a long narrow box", 4.0, 0.45, polygons=(_box(0.70, 0.20),)),
    ObjectKind("box-wide", "a wide flat-sided box", 5.0, 0.45, polygons=(_box(0.60, 0.40),)),
    ObjectKind("cylinder", "a round bucket", 3.0, 0.4, circles=((0.0, 0.0, 0.15),)),
    ObjectKind("trash-can", "a large round bin", 5.0, 0.4, circles=((0.0, 0.0, 0.25),)),
    ObjectKind("tube", "a thin cardboard tube standing on end", 0.5, 0.4, circles=((0, 0, 0.05),)),
    ObjectKind(
        "triangle",
        "a triangular prism, 0.5 m sides",
        3.0,
        0.45,
        polygons=(((0.0, 0.0), (0.5, 0.0), (0.25, 0.25 * math.sqrt(3))),),
    ),
    ObjectKind(
        "l-shape",
        "an L-shaped corner unit, two arms 0.6 and 0.5 m long, 0.15 m thick",
        5.0,
        0.45,
        polygons=(
            ((0.0, 0.0), (0.6, 0.0), (0.6, 0.15), (0.0, 0.15)),
            ((0.0, 0.15), (0.15, 0.15), (0.15, 0.5), (0.0, 0.5)),
        ),
    ),
    ObjectKind(
        "chair",
        "a chair, seen at laser height as four legs 0.38 m apart",
        6.0,
        0.4,
        circles=_legs(0.38, 0.38, 0.02),
    ),
    ObjectKind("hexagon", "a hexagonal planter", 4.0, 0.5, polygons=(_regular(6, 0.2),)),
    ObjectKind(
        "crate",
        "a heavy wooden crate of tools: too heavy for the robot to push",
        85.0,
        0.6,
        polygons=(_box(0.55, 0.55),),
    ),
    ObjectKind(
        "filing-cabinet",
        "a full steel filing cabinet: too heavy for the robot to push",
        70.0,
        0.6,
        polygons=(_box(0.47, 0.62),),
    ),
)

CATALOGUE: dict[str, ObjectKind] = {kind.name: kind for kind in _KINDS}
"""Every object kind the experimenter places, by name."""

PERSON = ObjectKind(
    "person",
    "a person, seen at laser height (about 30 cm) as one round outline of their legs, 0.3 m",
    70.0,
    0.8,
    circles=((0.0, 0.0, 0.15),),
)
WALKER_KINDS: dict[str, ObjectKind] = {PERSON.name: PERSON}
"""The kinds that walk along waypoints (scenario ``[[walkers]]``), by name; any catalogue kind
may walk too (a box someone carries)."""

KINDS: dict[str, ObjectKind] = {**CATALOGUE, **WALKER_KINDS}
"""Every kind a scenario can hold, placed or walking, by name."""
