"""The perception pipeline: one sensor frame in, the tick's pose, snapshots, trackers and percepts out.

Per tick, in this order (DESIGN.md's loop): clean the scan (``grounding.scan``);
localize against the map, seeded by odometry (``grounding.localization.localizer``); find the dynamic
readings (against the map, and against the last few scans: ``grounding.objects.motion``) and their
snapshots (``grounding.objects.snapshots``); associate them with trackers
(``grounding.objects.trackers``; a tracker born where the map lately released an object's outline takes
that outline's radius as its size: ``grounding.objects.extent``); compute the percepts
(``grounding.objects.percepts``); integrate the scan into the map, dynamic readings and those within a live tracker's circle not as obstacles
(``grounding.map.occupancy``; ``MotionConfig.keep_tracked_out``), and clear the cells under the
robot's body (``grounding.map.footprint``). It reads only the sensor
stream, so it runs the same on the simulator and on a recorded log.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from grounding.localization.localizer import Localizer, LocalizerConfig
from grounding.map.footprint import footprint_radius
from grounding.map.occupancy import GridConfig, OccupancyGrid
from grounding.objects.extent import ExtentConfig, released_outline
from grounding.objects.motion import MotionConfig, RecentScans, within_circles
from grounding.objects.percepts import DIST_WINDOW, Percepts, robot_percepts, tracker_percepts
from grounding.objects.snapshots import SnapshotConfig, endpoints, find_snapshots
from grounding.objects.trackers import TrackerConfig, Trackers, TrackerUpdate, place_in_view
from grounding.objects.unseen_floor import beside_dynamic, near_trackers, other_side
from grounding.scan import ScanSpec, SelfMask, SelfMaskConfig, clean_scan
from kb.errors import ConfigurationError
from kb.ontology import Percept, Snapshot, Tracker
from sim.sensors import RANGE_MAX, Odometry, Pose, SensorFrame

_NO_CIRCLES = np.zeros((0, 3))

if TYPE_CHECKING:
    from grounding.shapes.object_pose import ObjectPoses

STAGES = ("clean", "localize", "snapshots", "trackers", "percepts", "map")
"""The pipeline's stages, in order; the keys of ``Perception.timings``. A stage ``name`` is the
method ``Perception._stage_<name>(tick)``, which reads and fills the tick's ``_Tick``: adding a
stage is adding its name here (or to a subclass's ``stages``) and its method; ``update`` times it
like the others."""


@dataclass(eq=False, slots=True)
class _Tick:
    """What the stages of one tick hand each other; each stage sets its part, in ``STAGES`` order."""

    frame: SensorFrame
    ranges: np.ndarray = field(init=False)
    range_max: float = field(init=False)
    pose: Pose = field(init=False)
    points: np.ndarray = field(init=False)
    """The readings' endpoints at ``pose`` (``grounding.objects.snapshots.endpoints``), for every rule."""
    snapshots: tuple[Snapshot, ...] = field(init=False)
    held: np.ndarray = field(init=False)
    other_side: np.ndarray | None = field(init=False)
    dynamic: np.ndarray = field(init=False)
    tracked: TrackerUpdate = field(init=False)
    percepts: list[Percept] = field(init=False)


@dataclass(frozen=True)
class PerceptionConfig:
    """The whole pipeline's settings; every part has defaults that suit the simulator and loop5.

    ``scan`` is the laser's layout; None (the default) takes it from the first scan, so any
    laser works. ``snapshots.cell`` is taken from ``grid.resolution`` (the margin test steps by
    map cells).
    """

    scan: ScanSpec | None = None
    grid: GridConfig = field(default_factory=GridConfig)
    localizer: LocalizerConfig = field(default_factory=LocalizerConfig)
    snapshots: SnapshotConfig = field(default_factory=SnapshotConfig)
    trackers: TrackerConfig = field(default_factory=TrackerConfig)
    motion: MotionConfig = field(default_factory=MotionConfig)
    """Readings in space one of the last few scans saw clear are dynamic too (``scans=0``: off)."""
    extent: ExtentConfig = field(default_factory=ExtentConfig)
    """A tracker born where the map lately released an object's outline takes its radius as
    its size (``grounding.objects.extent``; ``ticks=0``: off)."""
    dist_window: int = DIST_WINDOW
    """Support beams averaged before dist's minimum (``grounding.objects.percepts``; 1 = Eq 7 exactly)."""
    keep_beside_out: bool = True
    """Readings on floor the map knows nothing of that continue a dynamic reading's surface, or
    lie within a live tracker's reach, are not integrated as hits (``grounding.objects.unseen_floor``)."""
    self_mask: SelfMaskConfig = field(default_factory=SelfMaskConfig)
    """The beams that see the robot's own body are masked (``grounding.scan.SelfMask``)."""
    motion_prior: str = "odometry"
    """What predicts each pose before the scan is matched: ``"odometry"`` (the frames'), or
    ``"constant-velocity"`` (a recording without odometry: the last matched motion repeats, as
    Hector SLAM does, and the frames' odometry is not read; after a scan that did not match
    at once, none: the pose is predicted unmoved)."""

    reach_correction: bool = True
    """With the constant-velocity prior, a tracker claims a snapshot up to the pose
    estimate's correction this tick farther (its shift, and its turn times the tracker's range:
    ``Trackers.update``'s ``jump``). With odometry it is not applied (not measured there)."""

    def __post_init__(self) -> None:
        if self.motion_prior not in MOTION_PRIORS:
            raise ConfigurationError(
                f"motion_prior must be one of {', '.join(MOTION_PRIORS)}, actual value: "
                f"{self.motion_prior!r}"
            )


MOTION_PRIORS = ("odometry", "constant-velocity")
"""``PerceptionConfig.motion_prior``'s values."""


def _position_sigma(covariance: np.ndarray) -> float:
    """The pose's position deviation, m: the root of the covariance's x-y trace (in plain floats,
    which round as ``numpy.trace`` and ``numpy.sqrt`` do: one sum, one correctly rounded root)."""
    return math.sqrt(max(float(covariance[0, 0]) + float(covariance[1, 1]), 0.0))


class Perception:
    """The grounding pipeline of one run.

    Its stages run in the order of ``stages`` (default ``STAGES``); each is the method
    ``_stage_<name>``, timed in ``timings[name]``.

    Args:
        initial_pose: where the robot starts in the map (room) frame; from then on it estimates
            its pose itself.
        config: the pipeline's settings.
    """

    stages: tuple[str, ...] = STAGES
    """The stages' names, in order (a subclass may add one: its name here and its method)."""

    def __init__(self, initial_pose: Pose, config: PerceptionConfig | None = None) -> None:
        self.config = config or PerceptionConfig()
        self.initial_pose = Pose(*map(float, initial_pose))
        self.grid = OccupancyGrid(
            self.config.grid, center=(self.initial_pose.x, self.initial_pose.y)
        )
        self.localizer = Localizer(self.initial_pose, self.config.localizer)
        # the motion gate bounds a correction by the wheels' reading; a constant-velocity
        # prior reads no wheels
        self.localizer.gate = self.config.motion_prior == "odometry"
        self.trackers = Trackers(self.config.trackers)
        self.recent = RecentScans(self.config.motion)
        self._last_snapshots: tuple[Snapshot, ...] = ()
        self._snapshot_config = replace(self.config.snapshots, cell=float(self.grid.resolution))
        self.spec: ScanSpec | None = self.config.scan
        """The laser's layout: the config's, else the first scan's (None until then); every
        scan must have it."""
        self._bearings = self.spec.bearings() if self.spec is not None else None
        self.self_mask: SelfMask | None = None
        """The beams found to see the robot's own body (set at the first scan)."""
        self._cv: list[tuple[float, Pose]] = []
        """The last two (t, pose) estimates, for the constant-velocity prior."""
        self._cv_odometry: Odometry | None = None
        self._stages: list[tuple[str, Callable[[_Tick], None]]] = [
            (name, getattr(self, f"_stage_{name}")) for name in self.stages
        ]
        self.timings: dict[str, float] = dict.fromkeys(self.stages, 0.0)
        """Cumulative seconds spent in each stage over ``timed`` frames (all but the first, which
        pays for loading the compiled code: about half a second)."""
        self.timed = 0
        self.objects: ObjectPoses | None = None
        """Set it to have loc and head percepts of trackers matched to concepts (Eq 14)."""
        self.cpu_seconds = 0.0
        """This thread's CPU seconds over the ``timed`` frames, all stages: unlike ``timings``
        (wall clock), not lengthened while other processes hold the core."""
        self.frames = 0
        self.last_t: float | None = None
        self.last_range_max: float = float(RANGE_MAX)
        """The laser's range_max, m (its no-return reading; the default laser's until a scan)."""

    @property
    def bearings(self) -> np.ndarray:
        """Each beam's bearing about the heading, rad (the default laser's before the first scan)."""
        return (self.spec or ScanSpec()).bearings()

    @property
    def pose(self) -> Pose:
        """The current pose estimate."""
        return self.localizer.pose

    def update(self, frame: SensorFrame) -> Percepts:
        """Perceive one frame: run the stages in order (``STAGES``), timing each."""
        tick = _Tick(frame)
        clock = time.perf_counter
        timings = self.timings if self.frames else None
        cpu = time.thread_time()
        for name, stage in self._stages:
            start = clock()
            stage(tick)
            if timings is not None:
                timings[name] += clock() - start
        if timings is not None:
            self.cpu_seconds += time.thread_time() - cpu
            self.timed += 1
        self.frames += 1
        self.last_t = frame.t
        self.last_range_max = tick.range_max
        tick.dynamic.flags.writeable = False
        tick.ranges.flags.writeable = False
        return Percepts(
            t=frame.t,
            pose=tick.pose,
            snapshots=tick.tracked.snapshots,
            trackers=tick.tracked.alive,
            ended=tick.tracked.ended,
            percepts=tuple(tick.percepts),
            dynamic=tick.dynamic,
            ranges=tick.ranges,
            unobserved=self.localizer.unobserved,
        )

    # -- the stages, one method each, named ``_stage_<name>`` for each name of ``STAGES`` ---------

    def _stage_clean(self, tick: _Tick) -> None:
        spec = self.spec
        if spec is None:  # the first scan gives the layout
            spec = self.spec = ScanSpec.of(tick.frame.scan)
            self._bearings = spec.bearings()
        tick.ranges = clean_scan(tick.frame.scan, spec)
        tick.range_max = spec.range_max
        if self.self_mask is None:
            self.self_mask = SelfMask(self.config.self_mask, spec)
        o = tick.frame.odometry
        if self.config.motion_prior == "odometry":
            self.self_mask.apply(tick.frame.t, (o.x, o.y, o.theta), tick.ranges)
        else:  # no odometry: the robot's motion is what the estimates say
            p = self.localizer.pose
            self.self_mask.apply(tick.frame.t, (p.x, p.y, p.theta), tick.ranges)

    def _stage_localize(self, tick: _Tick) -> None:
        odometry = tick.frame.odometry
        if self.config.motion_prior == "constant-velocity":
            odometry = self._constant_velocity(tick.frame.t)
        pose = self.localizer.update(
            odometry, tick.ranges, self._bearings, tick.range_max, self.grid
        )
        tick.pose = Pose(*map(float, pose))
        if self.config.motion_prior == "constant-velocity":
            loc = self.localizer
            if loc.matched and not loc.searched:
                self._cv = [*self._cv[-1:], (tick.frame.t, tick.pose)]
            else:
                # a scan that did not match at once (no match, or a search around a poor fit)
                # gives no motion to repeat: the next prediction is this pose, unmoved. Else
                # one bad match's jump repeats, and is matched on, tick after tick (on the
                # leg_tracker bag the estimate reached 40 m/s within 10 s and the map 310 m)
                self._cv = [(tick.frame.t, tick.pose)]

    def _constant_velocity(self, t: float) -> Odometry:
        """An odometry that repeats the last matched motion (scaled to this frame's interval):
        the localizer's prediction is then the constant-velocity one."""
        last = self._cv_odometry
        if last is None:
            p = self.initial_pose
            self._cv_odometry = Odometry(t, p.x, p.y, p.theta)
            return self._cv_odometry
        rx = ry = rth = 0.0
        if len(self._cv) == 2:
            (t0, a), (t1, b) = self._cv
            scale = (t - t1) / (t1 - t0) if t1 > t0 else 0.0
            c, s = math.cos(a.theta), math.sin(a.theta)
            dx, dy = b.x - a.x, b.y - a.y
            rx = scale * (c * dx + s * dy)
            ry = scale * (-s * dx + c * dy)
            rth = scale * math.remainder(b.theta - a.theta, 2 * math.pi)
        c, s = math.cos(last.theta), math.sin(last.theta)
        self._cv_odometry = Odometry(
            t, last.x + c * rx - s * ry, last.y + s * rx + c * ry, last.theta + rth
        )
        return self._cv_odometry

    def _stage_snapshots(self, tick: _Tick) -> None:
        tick.held = self._held_circles()
        tick.points = points = endpoints(tick.pose, tick.ranges, self._bearings)
        tick.other_side = None
        least = self.config.motion.other_side_least
        if least > 0 and self.trackers.any_alive():
            reach = self._reach_circles()
            if len(reach):
                # an object out of view seen from another side, on floor the map knows nothing of
                side = other_side(points, tick.ranges, tick.range_max, reach, self.grid, least)
                tick.other_side = side if side.any() else None
        tick.snapshots, tick.dynamic = find_snapshots(
            tick.frame.t,
            tick.pose,
            tick.ranges,
            self._bearings,
            tick.range_max,
            self.grid,
            self._snapshot_config,
            self.recent,
            tick.held,
            self._pose_sigma(),
            tick.other_side,
            tick.points,
            self.localizer.covariance,
        )

    def _pose_sigma(self) -> float:
        """The pose estimate's position deviation, m: the root of its covariance's trace."""
        return _position_sigma(self.localizer.covariance)

    def _held_circles(self) -> np.ndarray:
        """Where the live trackers' objects were last seen (with ``hold_untracked``, also the
        last tick's snapshots that started no tracker), each circle grown by the motion
        settings' ``hold_margin``: (k, 3) ``cx, cy, r`` (``grounding.objects.motion.held_readings``)."""
        grow = self.config.motion.hold_margin
        if grow < 0:
            return _NO_CIRCLES
        last = self.trackers.last_snapshots()
        if self.config.motion.hold_untracked:
            last += [s for s in self._last_snapshots if s.tracker is None]
        if not last:
            return _NO_CIRCLES
        return np.array(
            [(s.center[0], s.center[1], s.radius + grow) for s in last], dtype=np.float64
        )

    def _reach_circles(self) -> np.ndarray:
        """Where each live tracker out of view may have its object: its last circle grown by
        twice its size and ``hold_margin`` ((k, 3) ``cx, cy, r``;
        ``grounding.objects.unseen_floor.near_trackers``). Not the trackers in view: their circles hold
        their readings already, and unknown floor kept unmapped around a tracker on something
        static (a chair leg) would keep it alive."""
        grow = max(self.config.motion.hold_margin, 0.0)
        away = self.trackers.out_of_view_snapshots()
        if not away:
            return _NO_CIRCLES
        return np.array(
            [(s.center[0], s.center[1], s.radius + 2 * size + grow) for s, size in away],
            dtype=np.float64,
        )

    def _tracked_circles(self, tick: _Tick) -> np.ndarray:
        """The held circles of this tick and this tick's tracked snapshots' circles, grown by
        ``hold_margin``: (k, 3) ``cx, cy, r``."""
        grow = max(self.config.motion.hold_margin, 0.0)
        now = [
            (s.center[0], s.center[1], s.radius + grow)
            for s in tick.tracked.snapshots
            if s.tracker is not None
        ]
        if not now:
            return tick.held
        if not len(tick.held):
            return np.array(now, dtype=np.float64)
        return np.concatenate((tick.held.reshape(-1, 3), np.array(now, dtype=np.float64)))

    def _stage_trackers(self, tick: _Tick) -> None:
        pose, ranges, bearings, range_max = tick.pose, tick.ranges, self._bearings, tick.range_max

        def in_view(snapshot: Snapshot) -> bool:  # a tracker unseen there is evidence it left
            return place_in_view(snapshot, pose, ranges, bearings, range_max)

        increment = float(bearings[1] - bearings[0]) if len(bearings) > 1 else 0.0

        def spacing(snapshot: Snapshot) -> float:  # neighbouring beams' distance at it, m
            (cx, cy), (x, y) = snapshot.center, (pose[0], pose[1])
            return increment * math.hypot(cx - x, cy - y)

        side = tick.other_side
        seen_from_another_side = None
        if side is not None:

            def seen_from_another_side(snapshot: Snapshot) -> bool:  # only an object's other side
                return bool(side[list(snapshot.support)].all())

        jump = None
        if self.config.motion_prior == "constant-velocity" and self.config.reach_correction:
            # without odometry the matched pose jumps from its prediction by whole decimetres
            # and degrees: every object's place in the map moved with it this tick
            q = self.localizer.prediction
            jump = (
                pose[0], pose[1], math.hypot(pose[0] - q.x, pose[1] - q.y),
                abs(math.remainder(pose[2] - q.theta, math.tau)),
            )  # fmt: skip
        tick.tracked = self.trackers.update(
            tick.frame.t, tick.snapshots, in_view, spacing, seen_from_another_side, jump
        )
        self._last_snapshots = tick.tracked.snapshots
        if tick.tracked.started and self.config.extent.ticks > 0:
            # a tracker born where the map let go of an object's outline: the object is at
            # least that big, whatever part of it is in view
            for tracker in tick.tracked.started:
                outline = released_outline(
                    self.trackers.last_snapshot(tracker.id), self.grid, self.config.extent
                )
                if outline > 0:
                    self.trackers.grow(tracker.id, outline)

    def _stage_percepts(self, tick: _Tick) -> None:
        t = tick.frame.t
        percepts: list[Percept] = list(robot_percepts(t, tick.pose))
        for snapshot in sorted(
            (s for s in tick.tracked.snapshots if s.tracker is not None), key=lambda s: s.tracker
        ):
            percepts.extend(
                tracker_percepts(
                    t,
                    snapshot.tracker,
                    snapshot.support,
                    tick.ranges,
                    self.config.dist_window,
                    self.spec,
                )
            )
        if self.objects is not None:  # Eq 14: loc and head of the trackers matched to concepts
            percepts.extend(self.objects.update(t, tick.pose, tick.tracked.snapshots, tick.ranges))
        tick.percepts = percepts

    def _stage_map(self, tick: _Tick) -> None:
        static = ~tick.dynamic
        # the readings' endpoints, computed once per tick for every rule (a subset's endpoints
        # are these rows: the same arithmetic per beam)
        points = tick.points
        if self.config.keep_beside_out:
            # an object partly on floor never seen clear: the rest of its face is no wall, and
            # nor is unknown floor where a live tracker's object may show another side
            if tick.dynamic.any():
                static &= ~beside_dynamic(
                    points, tick.ranges, tick.range_max, tick.dynamic, self.grid
                )
            reach = self._reach_circles()
            if len(reach):
                static &= ~near_trackers(points, tick.ranges, tick.range_max, reach, self.grid)
        if self.config.motion.keep_tracked_out:
            # what is tracked stays out of the static map: the readings within a live tracker's
            # circle (or a snapshot tracked now), dynamic or not, are not integrated as hits
            circles = self._tracked_circles(tick)
            if len(circles):
                static &= ~within_circles(points, circles)
        # along a direction the scan did not pin, the pose is odometry's, drifted: endpoints
        # seen then count less in the map's patches (``GridConfig.pinned_sigma``)
        u = self.localizer.drift_direction
        weak = None if u is None else (u[0], u[1], self.localizer.drift)
        self.grid.update(tick.pose, tick.ranges, self._bearings, tick.range_max, static, weak)
        # the robot's body stands here: the cells under it are free, and what the map held
        # there has moved (``grounding.map.footprint``)
        grid = self.config.grid
        self.grid.clear_footprint(
            tick.pose[0],
            tick.pose[1],
            footprint_radius(
                self.config.localizer.body_radius,
                grid.footprint_margin,
                grid.footprint_sigmas,
                self._pose_sigma(),
            ),
        )
        moving = self.recent.last_moving
        if moving.shape == tick.ranges.shape and moving.any():
            # the recent scans saw these spots clear before something moved in: the map keeps
            # that, so the object stays dynamic once its tracker has ended
            self.grid.mark_ever_clear(points[moving])
        receding = self.recent.last_receding
        if receding.shape == tick.ranges.shape and receding.any():
            # what the map held there moved: it lets go, and the object stays dynamic
            self.grid.release(
                points[receding],
                held_since=self.grid.n_updates - self.config.motion.recede_hold,
            )
        through = self.recent.last_through
        if through is not None and through[0].shape == tick.ranges.shape and through[0].any():
            # the beams went through a surface the map long held: it moved away; the map lets
            # go of it, and of the cells around the endpoints made occupied after it
            went, crossed, since = through
            self.grid.release(crossed[went])
            gone = points[went]
            for held in np.unique(since[went]):
                self.grid.release(gone[since[went] == held], held_since=int(held) + 1)
            self.recent.last_through = None
        self.recent.push(tick.pose, tick.ranges, tick.range_max)

    def finish(self, t: float | None = None) -> tuple[Tracker, ...]:
        """End the live trackers with ``EndReason.END_OF_RUN`` (at ``t``, default the last frame's)."""
        when = t if t is not None else (self.last_t if self.last_t is not None else 0.0)
        return self.trackers.finish(when)
