"""Scenarios: the room, its furniture, the robot's start, the objects and the experimenter's timeline.

A scenario is a TOML file (``sim/scenarios/<name>.toml`` for the built-in ones)::

    description = "a recycle bin appears in front of the robot"

    [room]                      # metres; walls on the four sides
    width = 6.0
    height = 4.0

    [robot]                     # start pose: metres, radians (counter-clockwise from +x)
    x = 1.0
    y = 2.0
    theta = 0.0

    [[furniture]]               # static boxes the robot cannot move (optional)
    name = "desk"
    x = 5.4
    y = 0.5
    width = 1.2                 # along the box's own x axis, before theta
    depth = 0.6
    theta = 0.0

    [[kinds]]                   # kinds of the scenario's own, beside the catalogue's (optional)
    name = "cart"               # a new name: not one of sim.objects.CATALOGUE's
    description = "a trolley"   # optional
    mass = 8.0                  # kg, positive
    floor_mu = 0.3              # Coulomb friction against the floor, positive: pushable when
                                # floor_mu * mass * 9.81 N is below the robot's drive force
    polygons = [[[0.0, 0.0], [0.6, 0.0], [0.6, 0.4], [0.0, 0.4]]]  # convex, counter-clockwise
    circles = [[0.7, 0.2, 0.05]]                                   # [cx, cy, r]

    [[objects]]                 # kinds from sim.objects.CATALOGUE, or the file's [[kinds]]
    name = "bin"                # optional: defaults to the kind (kind-2, kind-3 for repeats)
    kind = "recycle-bin"
    x = 2.5
    y = 2.0
    theta = 0.0
    present = false             # not in the room at t = 0 (the experimenter places it)

    [[events]]                  # the experimenter changes the scene (place / remove / move)
    t = 10.0
    action = "place"
    object = "bin"              # x, y, theta: where to; a place defaults to the declared pose

    [[walkers]]                 # people (or carried things) walking a route, kinematic bodies
    name = "alice"              # optional: defaults to the kind, as for objects
    kind = "person"             # optional: sim.objects.WALKER_KINDS or any kind of the file
    waypoints = [[1.5, 1.0], [4.5, 1.0], [4.5, 3.0]]   # m; the walker starts at the first
    speed = 0.8                 # m/s along the route
    loop = true                 # back to the first waypoint and round again (false: walk it back)
    start = 0.0                 # s: stands at the first waypoint until then (optional)

A kind's polygons and circles are in the object's own frame, m (an L is two boxes: every
polygon convex, its vertices counter-clockwise; parts may touch, and should not overlap); its
parts are shifted so that their common centroid is the origin, so an object's x, y is its
centroid's, as for the catalogue's kinds. A kind obeys the catalogue's rules
(``sim.objects.check_kind``), and its name may not shadow a catalogue kind.

A walker is in the room from t = 0 and never stops, except that it waits while the robot or an
object stands within reach of where it would step next (people let a robot pass, and do not kick
bins along); walkers pass through one another. Its route must keep clear of the walls and
furniture over its whole sweep (a route through a wall is an error naming the leg).

Every rule broken is a ``ScenarioError`` naming the file, the key and the rule, e.g.
``push.toml: objects[0].kind: unknown kind 'bn'; known kinds: box-long, ...`` or
``cart.toml: kinds[0].polygons[0]: is clockwise: list its vertices counter-clockwise ...``.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
import pymunk

from sim.errors import ObjectKindError, ScenarioError
from sim.objects import CATALOGUE, PERSON, WALKER_KINDS, ObjectKind
from sim.robot import ROBOT_RADIUS
from sim.sensors import Pose
from sim.walkers import WalkPath

WALL_THICKNESS = 0.3
"""How thick the walls are, m: far more than the robot moves in a substep, so nothing tunnels."""
OVERLAP_TOLERANCE = 1e-3
"""Shapes may touch, or overlap by less than this, m, without counting as overlapping."""

SCENARIO_NAMES: tuple[str, ...] = (
    "empty-room",
    "recycle-bin",
    "clutter",
    "push",
    "custom-kind",
    "hall",
    "corridor",
    "walking",
    "l-room",
    "pillars",
)
"""The built-in scenarios, loadable by name (and ``random(SEED)``)."""
DEFAULT_SCENARIO = "recycle-bin"

Action = Literal["place", "remove", "move"]
ACTIONS: tuple[str, ...] = ("place", "remove", "move")
_RANDOM = re.compile(r"^random\((\d+)\)$")

Point = tuple[float, float]


@dataclass(frozen=True)
class Furniture:
    """A static box: the robot and objects collide with it, nothing moves it.

    Args:
        name: what to call it.
        pose: the box's centre and orientation, world frame.
        width: extent along the box's own x axis, m.
        depth: extent along its own y axis, m.
    """

    name: str
    pose: Pose
    width: float
    depth: float

    def polygon(self) -> tuple[Point, ...]:
        """The box's corners in the world frame, counter-clockwise."""
        return _box_corners(self.pose, self.width, self.depth)


@dataclass(frozen=True)
class ObjectSpec:
    """An object of the scenario: its name, kind, declared pose and whether it starts in the room."""

    name: str
    kind: str
    pose: Pose
    present: bool = True


@dataclass(frozen=True)
class Event:
    """The experimenter's act at time ``t``: place, remove or move the named object.

    ``pose`` is where a place or move puts the object (``None`` for a remove).
    """

    t: float
    action: Action
    object: str
    pose: Pose | None = None


MAX_WALK_SPEED = 3.0
"""The fastest a walker may walk, m/s (a brisk run)."""


@dataclass(frozen=True)
class WalkerSpec:
    """A walker of the scenario: it walks ``path`` at ``speed`` from time ``start`` on.

    Args:
        name: the scenario's name for it (truth names it so).
        kind: its kind's name (``person``, or any kind of the scenario, carried).
        path: its route through the waypoints.
        speed: m/s.
        start: s; until then it stands at the first waypoint.
    """

    name: str
    kind: str
    path: WalkPath
    speed: float
    start: float = 0.0

    @property
    def pose(self) -> Pose:
        """Where it stands at t = 0: the first waypoint, facing along the first leg."""
        return Pose(*self.path.at(0.0))


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (build one with ``load_scenario`` or ``scenario_from_dict``).

    ``own_kinds`` are the file's ``[[kinds]]``; ``kinds`` (and ``kind(name)``) are every kind its
    objects may be, the catalogue's and its own.
    """

    name: str
    source: str
    width: float
    height: float
    robot: Pose
    furniture: tuple[Furniture, ...] = ()
    objects: tuple[ObjectSpec, ...] = ()
    events: tuple[Event, ...] = ()
    description: str = ""
    own_kinds: tuple[ObjectKind, ...] = ()
    walkers: tuple[WalkerSpec, ...] = ()
    _by_name: dict[str, ObjectSpec] = field(default_factory=dict, repr=False, compare=False)
    _kinds: Mapping[str, ObjectKind] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_by_name", {o.name: o for o in self.objects})
        kinds = _with_own(self.own_kinds)
        kinds.update({w.kind: WALKER_KINDS[w.kind] for w in self.walkers if w.kind in WALKER_KINDS})
        object.__setattr__(self, "_kinds", MappingProxyType(kinds))

    @property
    def kinds(self) -> Mapping[str, ObjectKind]:
        """Every kind this scenario's objects may be, by name: the catalogue's and its own."""
        return self._kinds

    def kind(self, name: str) -> ObjectKind:
        """The kind called ``name`` (the catalogue's, or one of the scenario's own).

        Raises:
            ScenarioError: no such kind in this scenario.
        """
        try:
            return self._kinds[name]
        except KeyError:
            known = ", ".join(sorted(self._kinds))
            raise ScenarioError(
                f"{self.source}: unknown kind {name!r}; known kinds: {known}"
            ) from None

    @property
    def room(self) -> tuple[float, float]:
        """The room's (width, height), m; its corners are (0, 0) and (width, height)."""
        return (self.width, self.height)

    def object(self, name: str) -> ObjectSpec:
        """The object called ``name``."""
        return self._by_name[name]


def wall_polygons(width: float, height: float) -> tuple[tuple[Point, ...], ...]:
    """The four walls as boxes outside the room, each ``WALL_THICKNESS`` thick, overlapping at
    the corners so no gap opens there."""
    t = WALL_THICKNESS
    return (
        _rect(-t, -t, 0.0, height + t),  # left
        _rect(width, -t, width + t, height + t),  # right
        _rect(-t, -t, width + t, 0.0),  # bottom
        _rect(-t, height, width + t, height + t),  # top
    )


def _rect(x0: float, y0: float, x1: float, y1: float) -> tuple[Point, ...]:
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def _box_corners(pose: Pose, width: float, depth: float) -> tuple[Point, ...]:
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    w, d = width / 2, depth / 2
    return tuple(
        (pose.x + c * x - s * y, pose.y + s * x + c * y)
        for x, y in ((-w, -d), (w, -d), (w, d), (-w, d))
    )


# --- geometric checks -------------------------------------------------------------------------


def overlaps_deeply(points: Sequence[pymunk.ContactPoint], tolerance: float) -> bool:
    """Whether a pymunk shape query's contact means a real overlap, not a graze.

    pymunk reports a circle whose centre lies inside a polygon with distance 0 (no separating
    direction): only contacts that are all shallow (-tolerance <= d < 0) are a graze.
    """
    return not points or any(not (-tolerance <= p.distance < 0.0) for p in points)


class _Layout:
    """A scratch pymunk space for checking that the scene's shapes do not overlap."""

    def __init__(
        self, width: float, height: float, kinds: Mapping[str, ObjectKind] = CATALOGUE
    ) -> None:
        self.kinds = kinds
        self.space = pymunk.Space()
        self.labels: dict[pymunk.Shape, str] = {}
        self.bodies: dict[str, pymunk.Body] = {}
        for poly in wall_polygons(width, height):
            self._add_static(pymunk.Poly(self.space.static_body, poly), "a wall")

    def _add_static(self, shape: pymunk.Shape, label: str) -> None:
        self.space.add(shape)
        self.labels[shape] = label

    def add_furniture(self, furniture: Furniture, label: str) -> None:
        self._add_static(pymunk.Poly(self.space.static_body, furniture.polygon()), label)

    def shapes_at(self, kind: str, pose: Pose) -> tuple[pymunk.Body, tuple[pymunk.Shape, ...]]:
        """A kinematic body of ``kind`` at ``pose`` in the space (not yet labelled)."""
        body, shapes = self.kinds[kind].build(pose, pymunk.Body.KINEMATIC)
        self.space.add(body, *shapes)
        return body, shapes

    def robot_at(self, pose: Pose, radius: float = ROBOT_RADIUS) -> tuple[pymunk.Body, tuple]:
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        body.position = (pose.x, pose.y)
        shape = pymunk.Circle(body, radius)
        self.space.add(body, shape)
        return body, (shape,)

    def overlaps(self, shapes: tuple[pymunk.Shape, ...], tolerance: float) -> list[str]:
        """The labels of the labelled shapes that ``shapes`` overlap by more than ``tolerance``."""
        found: list[str] = []
        for shape in shapes:
            self.space.reindex_shapes_for_body(shape.body)
            for info in self.space.shape_query(shape):
                label = self.labels.get(info.shape)
                if label is None or label in found:
                    continue
                if overlaps_deeply(info.contact_point_set.points, tolerance):
                    found.append(label)
        return found

    def swept(self, a: Point, b: Point, radius: float) -> str | None:
        """The label of a labelled shape that a disc of ``radius`` swept from ``a`` to ``b``
        touches, or None."""
        for info in self.space.segment_query(a, b, max(radius, 0.0), pymunk.ShapeFilter()):
            label = self.labels.get(info.shape)
            if label is not None:
                return label
        body, shapes = self.robot_at(Pose(a[0], a[1], 0.0), max(radius, 1e-3))
        hits = self.overlaps(shapes, OVERLAP_TOLERANCE)  # a leg that starts inside a shape
        self.discard(body, shapes)
        return hits[0] if hits else None

    def label(self, shapes: tuple[pymunk.Shape, ...], label: str) -> None:
        for shape in shapes:
            self.labels[shape] = label

    def discard(self, body: pymunk.Body, shapes: tuple[pymunk.Shape, ...]) -> None:
        for shape in shapes:
            self.labels.pop(shape, None)
        self.space.remove(body, *shapes)


# --- parsing ----------------------------------------------------------------------------------


class _Reader:
    """Reads tables with the file's name at hand, so every error names file, key and rule."""

    def __init__(self, source: str) -> None:
        self.source = source

    def error(self, key: str, rule: str) -> ScenarioError:
        return ScenarioError(f"{self.source}: {key}: {rule}" if key else f"{self.source}: {rule}")

    def table(self, data: Any, key: str, allowed: tuple[str, ...]) -> dict[str, Any]:
        if not isinstance(data, dict):
            raise self.error(key, f"must be a table, actual value: {data!r}")
        unknown = sorted(set(data) - set(allowed))
        if unknown:
            where = f"{key}.{unknown[0]}" if key else unknown[0]
            raise self.error(
                where, f"unknown key {unknown[0]!r}; allowed keys: {', '.join(allowed)}"
            )
        return data

    def array(self, data: dict[str, Any], key: str) -> list[Any]:
        value = data.get(key, [])
        if not isinstance(value, list):
            raise self.error(key, f"must be an array of tables, actual value: {value!r}")
        return value

    def number(
        self, data: dict[str, Any], key: str, where: str, default: float | None = None
    ) -> float:
        if key not in data:
            if default is None:
                raise self.error(f"{where}.{key}", "is required")
            return default
        value = data[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(f"{where}.{key}", f"must be a number, actual value: {value!r}")
        if not math.isfinite(value):
            raise self.error(f"{where}.{key}", f"must be finite, actual value: {value!r}")
        return float(value)

    def positive(self, data: dict[str, Any], key: str, where: str) -> float:
        value = self.number(data, key, where)
        if value <= 0:
            raise self.error(f"{where}.{key}", f"must be positive, actual value: {value!r}")
        return value

    def string(self, data: dict[str, Any], key: str, where: str, default: str | None = None) -> str:
        if key not in data:
            if default is None:
                raise self.error(f"{where}.{key}", "is required")
            return default
        value = data[key]
        if not isinstance(value, str) or not value.strip():
            raise self.error(
                f"{where}.{key}", f"must be a non-empty string, actual value: {value!r}"
            )
        return value

    def pose(self, data: dict[str, Any], where: str) -> Pose:
        return Pose(
            self.number(data, "x", where),
            self.number(data, "y", where),
            self.number(data, "theta", where, 0.0),
        )


_TOP = ("description", "room", "robot", "kinds", "furniture", "objects", "events", "walkers")
_KIND = ("name", "description", "mass", "floor_mu", "polygons", "circles")
_ROOM = ("width", "height")
_ROBOT = ("x", "y", "theta")
_FURNITURE = ("name", "x", "y", "width", "depth", "theta")
_OBJECT = ("name", "kind", "x", "y", "theta", "present")
_EVENT = ("t", "action", "object", "x", "y", "theta")
_WALKER = ("name", "kind", "waypoints", "speed", "loop", "start")


def scenario_from_dict(data: dict[str, Any], source: str, name: str | None = None) -> Scenario:
    """Validate a scenario given as a dict (a parsed TOML file) and build it.

    Args:
        data: the scenario's tables, as ``tomllib`` returns them.
        source: what to name in errors (the file's path, or ``random(7)``).
        name: the scenario's name; defaults to the file stem of ``source``.

    Raises:
        ScenarioError: naming ``source``, the key and the rule broken.
    """
    r = _Reader(source)
    r.table(data, "", _TOP)
    description = data.get("description", "")
    if not isinstance(description, str):
        raise r.error("description", f"must be a string, actual value: {description!r}")
    if "room" not in data:
        raise r.error("room", "is required (a table with width and height, m)")
    room = r.table(data["room"], "room", _ROOM)
    width = r.positive(room, "width", "room")
    height = r.positive(room, "height", "room")
    if "robot" not in data:
        raise r.error("robot", "is required (a table with x, y and theta)")
    robot = r.pose(r.table(data["robot"], "robot", _ROBOT), "robot")
    own_kinds = _read_kinds(r, data)
    kinds = _with_own(own_kinds)

    # the layout places walkers too, of the kinds that only walk
    layout = _Layout(width, height, {**WALKER_KINDS, **kinds})
    furniture: list[Furniture] = []
    for i, item in enumerate(r.array(data, "furniture")):
        where = f"furniture[{i}]"
        item = r.table(item, where, _FURNITURE)
        piece = Furniture(
            r.string(item, "name", where, f"furniture-{i}"),
            r.pose(item, where),
            r.positive(item, "width", where),
            r.positive(item, "depth", where),
        )
        if not (0 < piece.pose.x < width and 0 < piece.pose.y < height):
            raise r.error(
                where,
                f"the centre ({piece.pose.x:g}, {piece.pose.y:g}) must be inside the "
                f"{width:g} x {height:g} m room",
            )
        layout.add_furniture(piece, f"{where} ({piece.name!r})")
        furniture.append(piece)

    walker_items = r.array(data, "walkers")
    objects: list[ObjectSpec] = []
    names: set[str] = set()
    for i, item in enumerate(r.array(data, "objects")):
        where = f"objects[{i}]"
        item = r.table(item, where, _OBJECT)
        kind = r.string(item, "kind", where)
        if kind not in kinds:
            raise r.error(
                f"{where}.kind",
                f"unknown kind {kind!r}; known kinds: {', '.join(sorted(kinds))}",
            )
        default_name = kind
        n = 2
        while default_name in names:
            default_name = f"{kind}-{n}"
            n += 1
        obj_name = r.string(item, "name", where, default_name)
        if obj_name in names:
            raise r.error(f"{where}.name", f"duplicate object name {obj_name!r}")
        present = item.get("present", True)
        if not isinstance(present, bool):
            raise r.error(f"{where}.present", f"must be true or false, actual value: {present!r}")
        names.add(obj_name)
        objects.append(ObjectSpec(obj_name, kind, r.pose(item, where), present))

    walkers = [
        _read_walker(r, layout, item, i, names, width, height)
        for i, item in enumerate(walker_items)
    ]

    events: list[Event] = []
    for i, item in enumerate(r.array(data, "events")):
        where = f"events[{i}]"
        item = r.table(item, where, _EVENT)
        t = r.number(item, "t", where)
        if t < 0:
            raise r.error(f"{where}.t", f"must be >= 0, actual value: {t!r}")
        action = r.string(item, "action", where)
        if action not in ACTIONS:
            raise r.error(
                f"{where}.action", f"must be one of {', '.join(ACTIONS)}, actual value: {action!r}"
            )
        target = r.string(item, "object", where)
        if target not in {o.name for o in objects}:
            known = ", ".join(o.name for o in objects) or "none"
            raise r.error(f"{where}.object", f"no object is called {target!r}; objects: {known}")
        pose: Pose | None = None
        if action == "remove":
            if any(k in item for k in ("x", "y", "theta")):
                raise r.error(where, "a remove takes no x, y or theta")
        elif action == "move" or any(k in item for k in ("x", "y", "theta")):
            pose = r.pose(item, where)
        else:
            pose = next(o.pose for o in objects if o.name == target)
        events.append(Event(t, action, target, pose))  # type: ignore[arg-type]
    # The timeline in time order; simultaneous events keep the file's order.
    order = sorted(range(len(events)), key=lambda k: events[k].t)

    _check_timeline(r, layout, robot, objects, walkers, events, order, width, height)
    stem = Path(source).stem if name is None else name
    return Scenario(
        stem,
        source,
        width,
        height,
        robot,
        tuple(furniture),
        tuple(objects),
        tuple(events[k] for k in order),
        description,
        tuple(own_kinds),
        tuple(walkers),
    )


def _read_walker(
    r: _Reader,
    layout: _Layout,
    item: Any,
    i: int,
    names: set[str],
    width: float,
    height: float,
) -> WalkerSpec:
    """One ``[[walkers]]`` table, validated: its kind, route, speed, and a sweep clear of the
    walls and furniture (``layout`` holds only those yet)."""
    where = f"walkers[{i}]"
    item = r.table(item, where, _WALKER)
    kind = r.string(item, "kind", where, PERSON.name)
    if kind not in layout.kinds:
        raise r.error(
            f"{where}.kind",
            f"unknown kind {kind!r}; known kinds: {', '.join(sorted(layout.kinds))}",
        )
    default_name = kind
    n = 2
    while default_name in names:
        default_name = f"{kind}-{n}"
        n += 1
    walker_name = r.string(item, "name", where, default_name)
    if walker_name in names:
        raise r.error(f"{where}.name", f"duplicate object name {walker_name!r}")
    names.add(walker_name)
    speed = r.positive(item, "speed", where)
    if speed > MAX_WALK_SPEED:
        raise r.error(
            f"{where}.speed", f"must be at most {MAX_WALK_SPEED:g} m/s, actual value: {speed!r}"
        )
    start = r.number(item, "start", where, 0.0)
    if start < 0:
        raise r.error(f"{where}.start", f"must be >= 0, actual value: {start!r}")
    loop = item.get("loop", True)
    if not isinstance(loop, bool):
        raise r.error(f"{where}.loop", f"must be true or false, actual value: {loop!r}")
    if "waypoints" not in item:
        raise r.error(f"{where}.waypoints", "is required (an array of at least two [x, y])")
    raw = item["waypoints"]
    if not isinstance(raw, list) or len(raw) < 2:
        raise r.error(
            f"{where}.waypoints", f"must be an array of at least two [x, y], actual value: {raw!r}"
        )
    points: list[Point] = []
    for k, p in enumerate(raw):
        key = f"{where}.waypoints[{k}]"
        if (
            not isinstance(p, list)
            or len(p) != 2
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in p)
            or not all(math.isfinite(v) for v in p)
        ):
            raise r.error(key, f"must be [x, y], two finite numbers, actual value: {p!r}")
        x, y = float(p[0]), float(p[1])
        if not (0 < x < width and 0 < y < height):
            raise r.error(key, f"({x:g}, {y:g}) must be inside the {width:g} x {height:g} m room")
        if points and points[-1] == (x, y):
            raise r.error(key, f"repeats the waypoint before it, ({x:g}, {y:g})")
        points.append((x, y))
    if loop and points[0] == points[-1]:
        points.pop()  # a closed route written out in full
        if len(points) < 2:
            raise r.error(f"{where}.waypoints", "a looped route needs two different waypoints")
    path = WalkPath(points, loop)
    radius = layout.kinds[kind].radius
    label = f"{where} ({walker_name!r}, {kind}, radius {radius:g} m)"
    for k, (a, b) in enumerate(path.legs()):
        hit = layout.swept(a, b, radius - OVERLAP_TOLERANCE)
        if hit is not None:
            leg = f"waypoints[{k}] -> waypoints[{(k + 1) % len(points)}]"
            raise r.error(
                f"{where}.waypoints",
                f"the route of {label} runs through {hit}: the leg {leg}, from "
                f"({a[0]:g}, {a[1]:g}) to ({b[0]:g}, {b[1]:g})",
            )
    return WalkerSpec(walker_name, kind, path, speed, start)


def _with_own(own: Sequence[ObjectKind]) -> dict[str, ObjectKind]:
    """Every kind a scenario with its ``own`` kinds may place: the catalogue's and those."""
    return {**CATALOGUE, **{k.name: k for k in own}}


def _read_kinds(r: _Reader, data: dict[str, Any]) -> list[ObjectKind]:
    """The file's ``[[kinds]]``, each checked as the catalogue's kinds are (``check_kind``)."""
    own: list[ObjectKind] = []
    for i, item in enumerate(r.array(data, "kinds")):
        where = f"kinds[{i}]"
        item = r.table(item, where, _KIND)
        name = r.string(item, "name", where)
        if name in CATALOGUE:
            raise r.error(
                f"{where}.name",
                f"{name!r} is a catalogue kind: a scenario's kind needs a name of its own",
            )
        if any(k.name == name for k in own):
            raise r.error(f"{where}.name", f"duplicate kind name {name!r}")
        description = item.get("description", "")
        if not isinstance(description, str):
            raise r.error(
                f"{where}.description", f"must be a string, actual value: {description!r}"
            )
        mass = r.number(item, "mass", where)
        floor_mu = r.number(item, "floor_mu", where)
        polygons: list[tuple[Point, ...]] = []
        parts = _list(r, item.get("polygons", []), f"{where}.polygons", "an array of polygons")
        for k, poly in enumerate(parts):
            key = f"{where}.polygons[{k}]"
            vertices = _list(r, poly, key, "an array of [x, y]")
            polygons.append(
                tuple(_numbers(r, v, f"{key}[{j}]", "[x, y]") for j, v in enumerate(vertices))
            )
        parts = _list(r, item.get("circles", []), f"{where}.circles", "an array of [cx, cy, r]")
        circles = tuple(
            _numbers(r, circle, f"{where}.circles[{k}]", "[cx, cy, r]")
            for k, circle in enumerate(parts)
        )
        try:
            kind = ObjectKind(name, description, mass, floor_mu, tuple(polygons), circles)
        except ObjectKindError as error:
            raise r.error(f"{where}.{error.field}" if error.field else where, error.rule) from None
        own.append(kind)
    return own


def _list(r: _Reader, value: Any, key: str, what: str) -> list[Any]:
    if not isinstance(value, list):
        raise r.error(key, f"must be {what}, actual value: {value!r}")
    return value


def _numbers(r: _Reader, value: Any, key: str, form: str) -> tuple[float, ...]:
    """``value`` as a tuple of finite floats of ``form``'s length (``[x, y]``: two)."""
    n = form.count(",") + 1
    if (
        not isinstance(value, list)
        or len(value) != n
        or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)
        or not all(math.isfinite(v) for v in value)
    ):
        raise r.error(key, f"must be {form}, {n} finite numbers, actual value: {value!r}")
    return tuple(float(v) for v in value)


def _check_robot(r: _Reader, layout: _Layout, robot: Pose, width: float, height: float) -> None:
    clear = min(robot.x, width - robot.x, robot.y, height - robot.y)
    if clear < ROBOT_RADIUS:
        raise r.error(
            "robot",
            f"the robot (a disc of radius {ROBOT_RADIUS:g} m) at ({robot.x:g}, {robot.y:g}) is "
            f"inside a wall of the {width:g} x {height:g} m room; its centre must be at least "
            f"{ROBOT_RADIUS:g} m from every wall",
        )
    body, shapes = layout.robot_at(robot)
    hits = layout.overlaps(shapes, OVERLAP_TOLERANCE)
    layout.discard(body, shapes)
    if hits:
        raise r.error(
            "robot", f"the robot at ({robot.x:g}, {robot.y:g}) overlaps {hits[0]} at t = 0 s"
        )


def _check_timeline(
    r: _Reader,
    layout: _Layout,
    robot: Pose,
    objects: list[ObjectSpec],
    walkers: list[WalkerSpec],
    events: list[Event],
    order: list[int],
    width: float,
    height: float,
) -> None:
    """Play the experimenter's timeline on the declared poses: nothing may overlap, ever, and
    the robot must start clear of everything (walkers too, where they stand at t = 0)."""
    here: dict[str, tuple[pymunk.Body, tuple[pymunk.Shape, ...]]] = {}

    def put(name: str, kind: str, pose: Pose, where: str, key: str, when: float) -> None:
        if not (0 < pose.x < width and 0 < pose.y < height):
            raise r.error(
                key,
                f"{name!r} at ({pose.x:g}, {pose.y:g}) must be inside the "
                f"{width:g} x {height:g} m room",
            )
        body, shapes = layout.shapes_at(kind, pose)
        hits = layout.overlaps(shapes, OVERLAP_TOLERANCE)
        if hits:
            raise r.error(
                key,
                f"{name!r} ({kind}) at ({pose.x:g}, {pose.y:g}) overlaps {hits[0]} at t = {when:g} s",
            )
        layout.label(shapes, where)
        here[name] = (body, shapes)

    labels = {o.name: f"objects[{i}] ({o.name!r})" for i, o in enumerate(objects)}
    kinds = {o.name: o.kind for o in objects}
    for i, o in enumerate(objects):
        if o.present:
            put(o.name, o.kind, o.pose, labels[o.name], f"objects[{i}]", 0.0)
    for i, w in enumerate(walkers):
        put(w.name, w.kind, w.pose, f"walkers[{i}] ({w.name!r})", f"walkers[{i}]", 0.0)
    _check_robot(r, layout, robot, width, height)
    for w in walkers:  # they walk on: the experimenter's spots are theirs to wait for
        layout.discard(*here.pop(w.name))
    for k in order:
        event = events[k]
        key = f"events[{k}]"
        name = event.object
        if event.action == "place":
            if name in here:
                raise r.error(
                    key, f"cannot place {name!r} at t = {event.t:g} s: it is already in the room"
                )
        elif name not in here:
            raise r.error(
                key,
                f"cannot {event.action} {name!r} at t = {event.t:g} s: it is not in the room "
                f"(place it first)",
            )
        if name in here:
            layout.discard(*here.pop(name))
        if event.pose is not None:
            put(name, kinds[name], event.pose, labels[name], key, event.t)


# --- loading ----------------------------------------------------------------------------------


def builtin_path(name: str) -> Path:
    """The TOML file of the built-in scenario ``name``."""
    return Path(str(resources.files("sim") / "scenarios" / f"{name}.toml"))


def load_scenario(name_or_path: str | Path = DEFAULT_SCENARIO) -> Scenario:
    """A scenario by built-in name (``SCENARIO_NAMES``), ``random(SEED)``, or TOML file path.

    Raises:
        ScenarioError: no such scenario, a file that is not TOML, or a rule broken.

    >>> load_scenario("recycle-bin").room
    (6.0, 4.0)
    """
    text = str(name_or_path)
    match = _RANDOM.match(text.strip())
    if match:
        return random_scenario(int(match.group(1)))
    if isinstance(name_or_path, str) and text in SCENARIO_NAMES:
        path = builtin_path(text)
    else:
        path = Path(text)
        if not path.is_file():
            raise ScenarioError(
                f"{text}: no such scenario: not a built-in name ({', '.join(SCENARIO_NAMES)}), "
                f"nor random(SEED), nor a file"
            )
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{path}: not valid TOML: {error}") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ScenarioError(f"{path}: cannot read the file: {error}") from None
    return scenario_from_dict(data, str(path), name=path.stem)


def random_scenario(seed: int) -> Scenario:
    """A random valid scenario: a room, a robot pose, furniture, objects of random kinds.

    Shapes keep at least 0.1 m apart (bounding circles), the robot at least 0.3 m; one
    object in two scenarios starts outside the room and the experimenter places it later.
    Same seed, same scenario.
    """
    rng = np.random.default_rng(seed)
    width = round(float(rng.uniform(4.0, 8.0)), 2)
    height = round(float(rng.uniform(3.0, 6.0)), 2)
    layout = _Layout(width, height)
    furniture: list[dict[str, Any]] = []
    for i in range(int(rng.integers(0, 3))):
        w = round(float(rng.uniform(0.4, 1.2)), 2)
        d = round(float(rng.uniform(0.3, 0.6)), 2)
        side = int(rng.integers(4))
        # Flush against one wall, its long side along it.
        if side in (0, 1):
            x = d / 2 if side == 0 else width - d / 2
            y = round(float(rng.uniform(w / 2, height - w / 2)), 2)
            piece = {"name": f"shelf-{i}", "x": x, "y": y, "width": d, "depth": w}
        else:
            x = round(float(rng.uniform(w / 2, width - w / 2)), 2)
            y = d / 2 if side == 2 else height - d / 2
            piece = {"name": f"shelf-{i}", "x": x, "y": y, "width": w, "depth": d}
        layout.add_furniture(
            Furniture("", Pose(piece["x"], piece["y"], 0.0), piece["width"], piece["depth"]),
            f"furniture[{i}]",
        )
        furniture.append(piece)

    def free(x: float, y: float, radius: float) -> bool:
        if min(x, width - x, y, height - y) < radius:
            return False
        body, shapes = layout.robot_at(Pose(x, y, 0.0), radius)
        hits = layout.overlaps(shapes, 0.0)
        layout.discard(body, shapes)
        return not hits

    margin = 0.3
    for _ in range(1000):
        rx = round(float(rng.uniform(0.0, width)), 2)
        ry = round(float(rng.uniform(0.0, height)), 2)
        if free(rx, ry, ROBOT_RADIUS + margin):
            break
    else:  # pragma: no cover - a 4 x 3 m room with two shelves always has room
        raise ScenarioError(f"random({seed}): found no free pose for the robot")
    robot = {"x": rx, "y": ry, "theta": round(float(rng.uniform(-math.pi, math.pi)), 3)}
    body, shapes = layout.robot_at(Pose(rx, ry, 0.0), ROBOT_RADIUS + margin)
    layout.label(shapes, "robot")

    kinds = sorted(CATALOGUE)
    objects: list[dict[str, Any]] = []
    for _ in range(int(rng.integers(1, 7))):
        kind = kinds[int(rng.integers(len(kinds)))]
        radius = CATALOGUE[kind].radius + 0.1
        for _ in range(200):
            x = round(float(rng.uniform(0.0, width)), 2)
            y = round(float(rng.uniform(0.0, height)), 2)
            if free(x, y, radius):
                theta = round(float(rng.uniform(-math.pi, math.pi)), 3)
                objects.append({"kind": kind, "x": x, "y": y, "theta": theta})
                body, shapes = layout.robot_at(Pose(x, y, 0.0), radius)
                layout.label(shapes, kind)
                break
    events: list[dict[str, Any]] = []
    data: dict[str, Any] = {
        "description": f"a random room (seed {seed})",
        "room": {"width": width, "height": height},
        "robot": robot,
        "furniture": furniture,
        "objects": objects,
        "events": events,
    }
    if objects and rng.random() < 0.5:
        # The experimenter brings the last object in later (names as scenario_from_dict gives).
        scenario = scenario_from_dict(data, f"random({seed})", name=f"random({seed})")
        late = scenario.objects[-1].name
        objects[-1]["present"] = False
        events.append(
            {"t": round(float(rng.uniform(2.0, 20.0)), 1), "action": "place", "object": late}
        )
    return scenario_from_dict(data, f"random({seed})", name=f"random({seed})")
