"""The perception pipeline: one sensor frame in, the tick's pose, snapshots, trackers and percepts out.

Per tick, in this order (DESIGN.md's loop): clean the scan (``grounding.scan``);
localize against the map, seeded by odometry (``grounding.localization``); find the dynamic
readings (against the map, and against the last few scans: ``grounding.motion``) and their
snapshots (``grounding.snapshots``); associate them with trackers
(``grounding.trackers``); compute the percepts (``grounding.percepts``); integrate the scan into
the map, dynamic readings not as obstacles (``grounding.occupancy``). It reads only the sensor
stream, so it runs the same on the simulator and on a recorded log.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from grounding.localization import Localizer, LocalizerConfig
from grounding.motion import MotionConfig, RecentScans
from grounding.occupancy import GridConfig, OccupancyGrid
from grounding.percepts import DIST_WINDOW, robot_percepts, tracker_percepts
from grounding.scan import ScanSpec, clean_scan
from grounding.snapshots import SnapshotConfig, find_snapshots
from grounding.trackers import TrackerConfig, Trackers
from kb.ontology import Percept, Snapshot, Tracker
from sim.sensors import RANGE_MAX, Pose, SensorFrame

STAGES = ("clean", "localize", "snapshots", "trackers", "percepts", "map")
"""The pipeline's stages, in order; the keys of ``Perception.timings``."""


@dataclass(frozen=True)
class PerceptionConfig:
    """The whole pipeline's settings; every part has defaults that suit the simulator and loop5.

    ``snapshots.cell`` is taken from ``grid.resolution`` (the margin test steps by map cells).
    """

    scan: ScanSpec = field(default_factory=ScanSpec)
    grid: GridConfig = field(default_factory=GridConfig)
    localizer: LocalizerConfig = field(default_factory=LocalizerConfig)
    snapshots: SnapshotConfig = field(default_factory=SnapshotConfig)
    trackers: TrackerConfig = field(default_factory=TrackerConfig)
    motion: MotionConfig = field(default_factory=MotionConfig)
    """Readings in space one of the last few scans saw clear are dynamic too (``scans=0``: off)."""
    dist_window: int = DIST_WINDOW
    """Support beams averaged before dist's minimum (``grounding.percepts``; 1 = Eq 7 exactly)."""


@dataclass(frozen=True, eq=False)
class Percepts:
    """What perception made of one tick: plain data for the knowledge base and the learners.

    Args:
        t: time of the frame, s.
        pose: the robot's pose estimate (x, y, theta) in the map frame.
        snapshots: this tick's snapshots, each with ``tracker`` set (None when it started none).
        trackers: the trackers alive after this tick, by id (a tracker within its grace of one
            unseen tick is alive but has no snapshot and no percepts this tick).
        ended: the trackers that ended at this tick, with ``end_reason`` (``ended`` is the time
            each was last seen).
        percepts: loc and head of the robot (subject None), then supp, angle, dist per tracker
            seen this tick, by tracker id.
        dynamic: bool[n], the readings classified dynamic.
        ranges: float64[n], the cleaned ranges, m.
    """

    t: float
    pose: Pose
    snapshots: tuple[Snapshot, ...]
    trackers: tuple[Tracker, ...]
    ended: tuple[Tracker, ...]
    percepts: tuple[Percept, ...]
    dynamic: np.ndarray
    ranges: np.ndarray

    def of(self, tracker: int | None) -> dict[str, object]:
        """This tick's percepts of one subject (a tracker id, or None for the robot) by name."""
        return {p.name: p.value for p in self.percepts if p.subject == tracker}


class Perception:
    """The grounding pipeline of one run.

    Args:
        initial_pose: where the robot starts in the map (room) frame; from then on it estimates
            its pose itself.
        config: the pipeline's settings.
    """

    def __init__(self, initial_pose: Pose, config: PerceptionConfig | None = None) -> None:
        self.config = config or PerceptionConfig()
        self.initial_pose = Pose(*map(float, initial_pose))
        self.grid = OccupancyGrid(
            self.config.grid, center=(self.initial_pose.x, self.initial_pose.y)
        )
        self.localizer = Localizer(self.initial_pose, self.config.localizer)
        self.trackers = Trackers(self.config.trackers)
        self.recent = RecentScans(self.config.motion)
        self._snapshot_config = replace(self.config.snapshots, cell=float(self.grid.resolution))
        self._bearings = self.config.scan.bearings()
        self.timings: dict[str, float] = dict.fromkeys(STAGES, 0.0)
        """Cumulative seconds spent in each stage over ``timed`` frames (all but the first, which
        pays for loading the compiled code: about half a second)."""
        self.timed = 0
        self.frames = 0
        self.last_t: float | None = None
        self.last_range_max: float = float(RANGE_MAX)
        """The last scan's range_max, m (its no-return reading)."""

    @property
    def pose(self) -> Pose:
        """The current pose estimate."""
        return self.localizer.pose

    def update(self, frame: SensorFrame) -> Percepts:
        """Perceive one frame."""
        clock = time.perf_counter
        t0 = clock()
        scan = frame.scan
        ranges = clean_scan(scan, self.config.scan)
        range_max = float(scan.range_max)
        bearings = self._bearings
        t1 = clock()
        pose = Pose(
            *map(
                float, self.localizer.update(frame.odometry, ranges, bearings, range_max, self.grid)
            )
        )
        t2 = clock()
        snapshots, dynamic = find_snapshots(
            frame.t,
            pose,
            ranges,
            bearings,
            range_max,
            self.grid,
            self._snapshot_config,
            self.recent,
        )
        t3 = clock()
        tracked = self.trackers.update(frame.t, snapshots)
        t4 = clock()
        percepts: list[Percept] = list(robot_percepts(frame.t, pose))
        for snapshot in sorted(
            (s for s in tracked.snapshots if s.tracker is not None), key=lambda s: s.tracker
        ):
            percepts.extend(
                tracker_percepts(
                    frame.t, snapshot.tracker, snapshot.support, ranges, self.config.dist_window
                )
            )
        t5 = clock()
        self.grid.update(pose, ranges, bearings, range_max, ~dynamic)
        self.recent.push(pose, ranges, range_max)
        t6 = clock()
        if self.frames:
            self._time(t0, t1, t2, t3, t4, t5, t6)
        self.frames += 1
        self.last_t = frame.t
        self.last_range_max = range_max
        dynamic.flags.writeable = False
        ranges.flags.writeable = False
        return Percepts(
            t=frame.t,
            pose=pose,
            snapshots=tracked.snapshots,
            trackers=tracked.alive,
            ended=tracked.ended,
            percepts=tuple(percepts),
            dynamic=dynamic,
            ranges=ranges,
        )

    def _time(self, *marks: float) -> None:
        timings = self.timings
        for stage, start, end in zip(STAGES, marks, marks[1:], strict=False):
            timings[stage] += end - start
        self.timed += 1

    def finish(self, t: float | None = None) -> tuple[Tracker, ...]:
        """End the live trackers with ``EndReason.END_OF_RUN`` (at ``t``, default the last frame's)."""
        when = t if t is not None else (self.last_t if self.last_t is not None else 0.0)
        return self.trackers.finish(when)
