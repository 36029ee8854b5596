"""The simulated world: a pymunk space with walls, furniture, objects and the robot, as a ``Body``.

Each tick (``TICK`` = 0.1 s) the world fires the experimenter's due events, holds the motor
command for six physics substeps of 1/60 s, integrates the wheels into odometry and sweeps the
laser. The world owns its random generator (odometry noise, then laser noise, in that order each
tick), seeded in ``reset``: the same seed gives the same frames, bit for bit.

Speed matters (thousands of trials): walls and furniture are turned into laser primitives once per
reset; each tick only the objects' primitives are moved to their bodies' poses, by a small numba
function over arrays kept from the last event, into one ``Geometry`` rewritten in place. Objects
at rest fall asleep in pymunk (a contact wakes them), so a still object costs next to nothing.

The experimenter's place and move events wait while the spot is taken (by the robot, or by an
object pushed there), and the events after them wait too.

Walkers (the scenario's ``[[walkers]]``) are kinematic bodies: each tick the world sets a walker's
velocity so that it ends the tick ``speed * TICK`` further along its route (a kinematic body
would push whatever is in its way), unless the robot or an object stands within reach of where it
would step, when it waits, as people do; walkers pass through one another.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np
import pymunk
from pymunk._chipmunk import lib as _chipmunk

from sim.lidar import Geometry, Lidar, LidarConfig, shape_geometry
from sim.objects import ObjectKind
from sim.odometry import OdometryNoise, WheelOdometry, wrap_angle
from sim.robot import Robot
from sim.scenario import (
    OVERLAP_TOLERANCE,
    Event,
    Scenario,
    WalkerSpec,
    load_scenario,
    overlaps_deeply,
    wall_polygons,
)
from sim.sensors import TICK, MotorCommand, Pose, SensorFrame

SUBSTEPS = 6
"""Physics substeps per tick."""
DT = TICK / SUBSTEPS
"""One physics substep, s (1/60)."""
SLEEP_TIME = 0.5
"""An object idle this long (s) falls asleep: pymunk stops simulating it until it is touched."""
IDLE_SPEED = 0.005
"""Below this speed (m/s) a body counts as idle."""
COLLISION_SLOP = 0.001
"""How far shapes may overlap before pymunk pushes them apart, m (its default, 0.1, is for pixels)."""
WALL_FRICTION = 0.5
WALKER_CLEARANCE = 0.1
"""A walker waits while the robot or an object is closer than this (m, from the walker's
bounding circle) to where it would step next, and the step would bring it nearer."""


@dataclass(frozen=True)
class ObjectTruth:
    """Where an object really is (evaluation only).

    Attributes:
        name: the scenario's name for it.
        kind: its catalogue kind.
        pose: its centroid and orientation, world frame (where it was last, when absent).
        present: whether it is in the room now.
        radius: its bounding radius about the centroid, m.
        walking: whether it is one of the scenario's walkers.
    """

    name: str
    kind: str
    pose: Pose
    present: bool
    radius: float
    walking: bool = False


@dataclass(frozen=True)
class Truth:
    """The world as it really is at time ``t``: for evaluation and tests, never for the robot.

    Attributes:
        t: s.
        robot: the robot's true pose (heading wrapped to [-pi, pi)).
        objects: every object of the scenario by name, present or not.
        beam_object: for each beam of the last scan, the name of the object it hit, or None
            (a wall, furniture, or no return).
    """

    t: float
    robot: Pose
    objects: dict[str, ObjectTruth]
    beam_object: tuple[str | None, ...]


@numba.njit(cache=True)
def place_primitives(
    seg_local: np.ndarray,
    seg_body: np.ndarray,
    circ_local: np.ndarray,
    circ_body: np.ndarray,
    poses: np.ndarray,
    segments: np.ndarray,
    circles: np.ndarray,
) -> None:
    """Move bodies' primitives to the bodies' poses, writing the world-frame primitives in place.

    Args:
        seg_local: float64 (K, 4), segments in their bodies' frames.
        seg_body: int64[K], the row of ``poses`` each segment belongs to.
        circ_local: float64 (L, 3), circles ``cx, cy, r`` in their bodies' frames.
        circ_body: int64[L].
        poses: float64 (P, 3), rows ``x, y, theta``.
        segments: float64 (S + K, 4), out: rows ``S..S+K-1`` are written (the first ``S``, the
            static segments, are left as they are).
        circles: float64 (L, 3), out.
    """
    n_static = segments.shape[0] - seg_local.shape[0]
    for k in range(seg_local.shape[0]):
        b = seg_body[k]
        x, y, theta = poses[b, 0], poses[b, 1], poses[b, 2]
        c, s = np.cos(theta), np.sin(theta)
        for j in (0, 2):
            u, v = seg_local[k, j], seg_local[k, j + 1]
            segments[n_static + k, j] = x + c * u - s * v
            segments[n_static + k, j + 1] = y + s * u + c * v
    for k in range(circ_local.shape[0]):
        b = circ_body[k]
        x, y, theta = poses[b, 0], poses[b, 1], poses[b, 2]
        c, s = np.cos(theta), np.sin(theta)
        u, v = circ_local[k, 0], circ_local[k, 1]
        circles[k, 0] = x + c * u - s * v
        circles[k, 1] = y + s * u + c * v
        circles[k, 2] = circ_local[k, 2]


class _PoseReader:
    """Reads the poses of some bodies into a (k, 3) array ``x, y, theta``, skipping sleepers.

    A body pymunk has put to sleep has not moved since it fell asleep, so its row is still
    right: at rest, an object costs one call a tick instead of three.
    """

    def __init__(self, bodies: list[pymunk.Body]) -> None:
        self.bodies = bodies
        self.out = np.zeros((len(bodies), 3), dtype=np.float64)
        for i, body in enumerate(bodies):
            self._read(i, body)

    def _read(self, i: int, body: pymunk.Body) -> None:
        position = body.position
        out = self.out
        out[i, 0] = position[0]
        out[i, 1] = position[1]
        out[i, 2] = body.angle

    def read(self) -> np.ndarray:
        """The bodies' current poses (the same array each time, rewritten)."""
        for i, body in enumerate(self.bodies):
            if not body.is_sleeping:
                self._read(i, body)
        return self.out


class _Thing:
    """An object of the scenario in the space: body, shapes, floor joints, laser primitives."""

    def __init__(self, name: str, kind: ObjectKind, pose: Pose, static: pymunk.Body) -> None:
        self.name = name
        self.kind = kind
        self.body, self.shapes = kind.build(pose)
        self.joints = kind.floor_joints(static, self.body)
        self.present = False
        self.last_pose = pose
        # The laser's view in the body frame: polygon edges as segments, circles as circles.
        segments = []
        for poly in kind.polygons:
            for j, (x1, y1) in enumerate(poly):
                x2, y2 = poly[(j + 1) % len(poly)]
                segments.append((x1, y1, x2, y2))
        self.seg_local = np.array(segments, dtype=np.float64).reshape(-1, 4)
        self.circ_local = np.array(kind.circles, dtype=np.float64).reshape(-1, 3)

    def pose(self) -> Pose:
        if not self.present:
            return self.last_pose
        position = self.body.position
        return Pose(float(position[0]), float(position[1]), float(self.body.angle))


class _Walker(_Thing):
    """A walker: a kinematic body of its kind that walks its route (no floor joints)."""

    def __init__(self, spec: WalkerSpec, kind: ObjectKind) -> None:
        self.name = spec.name
        self.kind = kind
        self.spec = spec
        self.body, self.shapes = self.kind.build(spec.pose, pymunk.Body.KINEMATIC)
        self.joints = ()
        self.present = False
        self.last_pose = spec.pose
        self.walked = 0.0
        """How far along its route it has walked, m."""
        segments = []
        for poly in self.kind.polygons:
            for j, (x1, y1) in enumerate(poly):
                x2, y2 = poly[(j + 1) % len(poly)]
                segments.append((x1, y1, x2, y2))
        self.seg_local = np.array(segments, dtype=np.float64).reshape(-1, 4)
        self.circ_local = np.array(self.kind.circles, dtype=np.float64).reshape(-1, 3)

    def before_tick(self, t: float, space: pymunk.Space, walkers: frozenset[pymunk.Body]) -> None:
        """Set the velocity that brings it to its next spot at the end of the tick that ends at
        ``t``, or to rest while the robot or an object stands within ``WALKER_CLEARANCE`` of that
        spot and the step would bring it nearer (walkers pass through one another)."""
        body = self.body
        spec = self.spec
        x, y = body.position
        step = spec.speed * TICK if t > spec.start + 1e-9 else 0.0
        nx, ny, heading = spec.path.at(self.walked + step)
        if step:
            reach = self.kind.radius + WALKER_CLEARANCE
            for info in space.point_query((nx, ny), reach, pymunk.ShapeFilter()):
                other = info.shape.body
                if other is body or other in walkers or other.body_type == pymunk.Body.STATIC:
                    continue
                if info.distance < info.shape.point_query((x, y)).distance:
                    step = 0.0  # the robot or an object in the way: wait
                    nx, ny, heading = spec.path.at(self.walked)
                    break
        self.walked += step
        body.velocity = ((nx - x) / TICK, (ny - y) / TICK)
        body.angular_velocity = wrap_angle(heading - body.angle) / TICK if step else 0.0


_STATIC_SEGMENTS: dict[tuple[tuple[tuple[float, float], ...], ...], np.ndarray] = {}
"""The last room's walls and furniture as laser segments (read-only), by their polygons: the
static bodies sit at the origin, so their polygons alone give the segments."""


def _plain(space: pymunk.Space) -> bool:
    """Whether ``space`` has nothing pending that ``pymunk.Space.step`` does besides chipmunk's
    step: no body to check, no shape removed since the last step, nothing to add or remove
    after the step, no post-step callback, not threaded (False with a pymunk whose insides
    differ from 7.x's: its own step then)."""
    try:
        return not (
            space._bodies_to_check
            or space._removed_shapes
            or space._add_later
            or space._remove_later
            or space._post_step_callbacks
            or space.threaded
        )
    except AttributeError:
        return False


class World:
    """The simulator, a ``Body``: ``reset`` it, then ``step`` it one tick at a time.

    Args:
        scenario: a ``Scenario``, or a name or path for ``load_scenario``.
        lidar: the laser's configuration (the default: 181 beams, sigma 0.01 m, rare dropouts).
        odometry: the odometry's noise (the default ``OdometryNoise()``).
        seed: the seed ``reset`` uses when it is given none (None: fresh entropy).

    The world is reset on construction, so ``World().step(command)`` works at once.

    >>> world = World("empty-room", seed=1)
    >>> frame = world.step(MotorCommand(0.2, 0.0))
    >>> frame.t, frame.scan.n
    (0.1, 181)
    """

    def __init__(
        self,
        scenario: Scenario | str | Path = "recycle-bin",
        *,
        lidar: LidarConfig | None = None,
        odometry: OdometryNoise | None = None,
        seed: int | None = None,
    ) -> None:
        self.scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        self.lidar = Lidar(lidar)
        self.odometry_noise = odometry if odometry is not None else OdometryNoise()
        self._seed = seed
        self._rng: np.random.Generator | None = None
        self.frame = self.reset(seed=seed)

    # --- the Body protocol --------------------------------------------------------------------

    def reset(self, *, seed: int | None = None) -> SensorFrame:
        """Put everything back to the scenario's start and return the first frame (t = 0).

        Args:
            seed: seeds the world's generator; None keeps the generator going (on the first
                reset: the constructor's seed).
        """
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(seed if seed is not None else self._seed)
        sc = self.scenario
        self._tick = 0
        self.t = 0.0
        self.space = space = pymunk.Space()
        space.collision_slop = COLLISION_SLOP
        # Objects at rest sleep (most of them, most of the time), which halves the physics'
        # cost in a cluttered room; a contact wakes them, and the robot, joined to its
        # kinematic control body, never sleeps.
        space.sleep_time_threshold = SLEEP_TIME
        space.idle_speed_threshold = IDLE_SPEED
        static = space.static_body
        polygons = wall_polygons(sc.width, sc.height)
        polygons += tuple(piece.polygon() for piece in sc.furniture)
        walls = [pymunk.Poly(static, poly) for poly in polygons]
        for wall in walls:
            wall.friction = WALL_FRICTION
            wall.elasticity = 0.0
        space.add(*walls)
        segments = _STATIC_SEGMENTS.get(polygons)
        if segments is None:  # the same room as the last world's: the same segments
            segments = np.ascontiguousarray(shape_geometry(walls).segments)
            segments.flags.writeable = False
            _STATIC_SEGMENTS.clear()
            _STATIC_SEGMENTS[polygons] = segments
        self._static_segments = segments

        self.robot = Robot(space, sc.robot)
        self.wheels = WheelOdometry(sc.robot, self.odometry_noise)
        self._things: dict[str, _Thing] = {
            o.name: _Thing(o.name, sc.kind(o.kind), o.pose, static) for o in sc.objects
        }
        for o in sc.objects:
            if o.present:
                self._place(self._things[o.name], o.pose)
        self._walkers = [_Walker(w, sc.kind(w.kind)) for w in sc.walkers]
        for walker in self._walkers:
            self._things[walker.name] = walker
            self._place(walker, walker.spec.pose)
        self._pending = list(sc.events)
        self._fire_events(0.0)
        self._refresh_layout()
        self._command = MotorCommand()
        self.frame = self._sense()
        return self.frame

    def step(self, command: MotorCommand) -> SensorFrame:
        """Hold ``command`` for one tick and return what the robot senses at its end."""
        if not isinstance(command, MotorCommand):
            raise TypeError(
                f"command must be a MotorCommand, actual type: {type(command).__name__}"
            )
        tick = self._tick + 1
        t = round(tick * TICK, 9)
        if self._pending and self._pending[0].t <= t + 1e-9:
            before = len(self._pending)
            self._fire_events(t)
            if len(self._pending) != before:
                self._refresh_layout()
        robot = self.robot
        robot.command(command)
        robot.before_tick(TICK)
        if self._walkers:
            bodies = frozenset(w.body for w in self._walkers)
            for walker in self._walkers:
                walker.before_tick(t, self.space, bodies)
        space = self.space
        if _plain(space):
            # pymunk's Space.step is chipmunk's cpSpaceStep wrapped in bookkeeping for bodies
            # just added, shapes removed, and additions, removals and callbacks left for after
            # a step: with none of them pending, chipmunk's own step is the same step (the
            # same floats) without some 2 us of Python a substep
            handle = space._space
            for _ in range(SUBSTEPS):
                _chipmunk.cpSpaceStep(handle, DT)
        else:
            step = space.step
            for _ in range(SUBSTEPS):
                step(DT)
        self._tick = tick
        self.t = t
        self._command = command
        self.wheels.advance(command.drive * TICK, command.turn * TICK, self._rng)
        self.frame = self._sense()
        return self.frame

    # --- ground truth -------------------------------------------------------------------------

    @property
    def room(self) -> tuple[float, float]:
        """The room's (width, height), m."""
        return self.scenario.room

    def truth(self) -> Truth:
        """Where everything really is now. For evaluation and tests only: the robot's mind
        must never read it."""
        pose = self.robot.pose
        objects = {
            name: ObjectTruth(
                name, th.kind.name, th.pose(), th.present, th.kind.radius, isinstance(th, _Walker)
            )
            for name, th in self._things.items()
        }
        beam_object = tuple(self._hit_names[self._hit].tolist())  # hit -1 reads the last: None
        return Truth(self.t, Pose(pose.x, pose.y, wrap_angle(pose.theta)), objects, beam_object)

    def object_truth(self, name: str) -> ObjectTruth:
        """``truth().objects[name]`` alone (evaluation only): for a caller that reads one object
        every tick, without building the rest of ``truth()``.

        Raises:
            KeyError: the scenario has no object of that name.
        """
        th = self._things[name]
        return ObjectTruth(
            name, th.kind.name, th.pose(), th.present, th.kind.radius, isinstance(th, _Walker)
        )

    def object_position(self, name: str) -> tuple[float, float] | None:
        """Where the object's centroid really is, ``truth().objects[name].pose``'s x and y, or
        None while it is absent (evaluation only): for a caller that reads it every tick.

        Raises:
            KeyError: the scenario has no object of that name.
        """
        th = self._things[name]
        if not th.present:
            return None
        position = th.body.position
        return position[0], position[1]

    def beam_owners(self) -> np.ndarray:
        """For each beam of the last scan, what it hit (evaluation only): 0 nothing or the room
        (walls, furniture), 1 + i the i-th present object (``beam_objects`` names them), as an
        int64 array (a fresh array each call)."""
        return self._hit_owners[self._hit]

    def beam_objects(self) -> np.ndarray:
        """``truth().beam_object`` as an object array (evaluation only): for each beam of the
        last scan, the name of the object it hit, or None (a fresh array each call)."""
        return self._hit_names[self._hit]

    @property
    def geometry(self) -> Geometry:
        """What the laser saw on the last sweep (walls, furniture, present objects).

        The world rewrites its arrays in place on the next step: copy them to keep them.
        """
        return self._geometry

    # --- internals ----------------------------------------------------------------------------

    def _place(self, thing: _Thing, pose: Pose) -> None:
        body = thing.body
        body.position = (pose.x, pose.y)
        body.angle = pose.theta
        body.velocity = (0.0, 0.0)
        body.angular_velocity = 0.0
        if not thing.present:
            self.space.add(body, *thing.shapes, *thing.joints)
            thing.present = True
        else:
            body.activate()  # moved by the experimenter: simulate it again
            self.space.reindex_shapes_for_body(body)

    def _fire_events(self, t: float) -> None:
        """Apply the events due by ``t``, in order. A place or move waits while its spot is
        taken (by the robot, or by an object pushed there), as an experimenter would, and the
        events after it wait with it."""
        pending = self._pending
        while pending and pending[0].t <= t + 1e-9:
            if not self._spot_is_free(pending[0]):
                return
            self._apply(pending.pop(0))

    def _spot_is_free(self, event: Event) -> bool:
        if event.pose is None:
            return True
        thing = self._things[event.object]
        static = self.space.static_body
        _, probes = thing.kind.build(event.pose, pymunk.Body.KINEMATIC)
        for probe in probes:
            probe.cache_bb()
            for hit in self.space.shape_query(probe):
                body = hit.shape.body
                if body is thing.body or body is static:  # itself; walls checked by the scenario
                    continue
                if overlaps_deeply(hit.contact_point_set.points, OVERLAP_TOLERANCE):
                    return False
        return True

    def _apply(self, event: Event) -> None:
        thing = self._things[event.object]
        if event.action == "remove":
            if thing.present:
                thing.last_pose = thing.pose()
                self.space.remove(thing.body, *thing.shapes, *thing.joints)
                thing.present = False
        else:
            assert event.pose is not None  # the scenario gives every place and move a pose
            self._place(thing, event.pose)

    def _refresh_layout(self) -> None:
        """Rebuild the arrays of the present objects' laser primitives (after an event)."""
        present = [th for th in self._things.values() if th.present]
        self._present = present
        # Row 0 is the robot, row 1 + i the i-th present object.
        self._reader = _PoseReader([self.robot.body] + [th.body for th in present])
        empty4 = np.zeros((0, 4))
        empty3 = np.zeros((0, 3))
        self._seg_local = np.concatenate([th.seg_local for th in present] or [empty4])
        self._circ_local = np.concatenate([th.circ_local for th in present] or [empty3])
        self._seg_body = np.concatenate(
            [np.full(len(th.seg_local), 1 + i, dtype=np.int64) for i, th in enumerate(present)]
            or [np.zeros(0, dtype=np.int64)]
        )
        self._circ_body = np.concatenate(
            [np.full(len(th.circ_local), 1 + i, dtype=np.int64) for i, th in enumerate(present)]
            or [np.zeros(0, dtype=np.int64)]
        )
        # Owner 0 is the room (walls, furniture); owner 1 + i the i-th present object.
        self._owners = np.concatenate(
            (
                np.zeros(len(self._static_segments), dtype=np.int64),
                self._seg_body,
                self._circ_body,
            )
        )
        self._owner_names: list[str | None] = [None] + [th.name for th in present]
        # Each primitive's owner's name (None: the room), then None for hit -1 (no hit).
        self._hit_names = np.array(
            [self._owner_names[o] for o in self._owners.tolist()] + [None], dtype=object
        )
        self._hit_owners = np.append(self._owners, 0)  # the same, by owner (0: none, the room)
        # One Geometry per layout, its arrays rewritten in place each tick: a per-tick Geometry
        # would cost more than the physics substeps do.
        n_static = len(self._static_segments)
        self._segments = np.empty((n_static + len(self._seg_local), 4), dtype=np.float64)
        self._segments[:n_static] = self._static_segments
        self._circles = self._circ_local.copy()
        self._move_primitives(self._reader.read())
        self._geometry = Geometry(
            self._segments, self._circles, self._owners, len(self._owner_names)
        )

    def _move_primitives(self, poses: np.ndarray) -> None:
        """Move the present objects' primitives to ``poses`` (row 1 + i: the i-th object)."""
        segments, circles = self._segments, self._circles
        # Geometry marks its arrays read-only (views of ours, today); ours must stay writable.
        if not (segments.flags.writeable and circles.flags.writeable):
            segments.flags.writeable = circles.flags.writeable = True
        place_primitives(
            self._seg_local,
            self._seg_body,
            self._circ_local,
            self._circ_body,
            poses,
            segments,
            circles,
        )

    def _sense(self) -> SensorFrame:
        poses = self._reader.read()
        if self._present:
            self._move_primitives(poses)
        x, y, theta = poses[0].tolist()
        scan, self._hit = self.lidar.sweep(self.t, x, y, theta, self._geometry, self._rng)
        return SensorFrame(self.t, scan, self.wheels.reading(self.t), self._command)
