"""Numba's compilation kept out of speed figures: a warm-up of the pipeline's kernels, and their count.

The pipeline's hot loops are ``numba.njit(cache=True)`` functions. The first call of each
compiles it (seconds, once per install) or loads it from numba's cache (milliseconds, once per
process), and some are first called only when something first happens (the first dynamic
reading, the first tracker): a speed figure taken over a run's first scans would count that.
``warm_up`` runs a throwaway pipeline over a few synthetic scans of a given layout that reach
every kernel, so a run timed after it pays for none; ``loaded_kernels`` counts the compiled
specialisations held, so a figure can say whether its run loaded or compiled any
(``includes_compilation``).
"""

from __future__ import annotations

import math
import sys

import numpy as np

from grounding.localization.matching import correlative_search, scan_points
from grounding.map.beam_model import short_readings
from grounding.objects.motion import receding_readings
from grounding.objects.snapshots import min_enclosing_circle
from grounding.objects.through import through_readings
from grounding.objects.unseen_floor import near_trackers
from grounding.pipeline import Perception
from grounding.scan import ScanSpec
from sim.sensors import LaserScan, Odometry, Pose, SensorFrame

WARM_UP_SCANS = 24
"""Synthetic scans of the warm-up: the room is seen clear, then an object stands in it."""


def loaded_kernels(packages: tuple[str, ...] = ("grounding",)) -> int:
    """How many compiled specialisations the numba functions of ``packages`` hold now.

    A specialisation is added when a function is first called with new argument types, whether
    numba compiles it or loads it from its cache; a count that grew over a timed run means the
    run's time includes that work.
    """
    from numba.core.dispatcher import Dispatcher

    seen: set[int] = set()
    total = 0
    for name, module in list(sys.modules.items()):
        if module is None or not any(name == p or name.startswith(p + ".") for p in packages):
            continue
        for value in list(vars(module).values()):
            if isinstance(value, Dispatcher) and id(value) not in seen:
                seen.add(id(value))
                total += len(value.overloads)
    return total


def warm_up_frames(spec: ScanSpec, scans: int = WARM_UP_SCANS) -> list[SensorFrame]:
    """Synthetic frames of ``spec``'s layout: a robot standing in a round room, then an object.

    The room's wall is at 3 m (or 60 % of ``range_max``); from the middle of the scans on, the
    beams within 5 degrees of the middle beam (at least 5 of them) see an object at half that.
    """
    wall = min(3.0, 0.6 * spec.range_max)
    middle = (spec.n_beams - 1) / 2
    half = max(2.5, math.radians(5.0) / spec.angle_increment)
    on_object = np.abs(np.arange(spec.n_beams) - middle) <= half
    frames = []
    for k in range(scans):
        ranges = np.full(spec.n_beams, wall, dtype=np.float32)
        if k >= scans // 2:
            ranges[on_object] = wall / 2
        t = 0.1 * k
        scan = LaserScan(
            t, ranges, spec.angle_min, spec.angle_increment, spec.range_min, spec.range_max
        )
        frames.append(SensorFrame(t, scan, Odometry(t, 0.0, 0.0, 0.0)))
    return frames


def warm_up(spec: ScanSpec | None = None) -> int:
    """Load (or compile) every kernel of the perception pipeline for ``spec``'s layout.

    Runs a throwaway ``Perception`` (with a ``ConsistencyMeter`` on its map) over
    ``warm_up_frames``; the caller's own pipelines are untouched. Returns the number of
    specialisations this loaded (0 when all were loaded already).

    Args:
        spec: the laser's layout (None: the default laser).
    """
    from grounding.map.consistency import ConsistencyMeter

    before = loaded_kernels()
    perception = Perception(Pose(0.0, 0.0, 0.0))
    ConsistencyMeter(perception.grid)  # what ``perceive`` measures on a recording, in its map stage
    frames = warm_up_frames(spec or ScanSpec())
    for frame in frames:
        perception.update(frame)
    # a tracker out of view (its object turned away from or hidden) is first met only far into
    # a run: reach its kernel on the last frame directly
    scan = frames[-1].scan
    ranges = np.asarray(scan.ranges, dtype=np.float64)
    bearings = scan.angle_min + scan.angle_increment * np.arange(len(ranges))
    points = np.column_stack((ranges * np.cos(bearings), ranges * np.sin(bearings)))
    near_trackers(points, ranges, scan.range_max, np.array([[0.0, 0.0, 1.0]]), perception.grid)
    # the snapshots' circles are drawn inside their compiled pass: a tracker's fragments
    # joined (``grounding.objects.trackers.fuse_snapshots``) ask for one directly
    min_enclosing_circle(points[:3])
    # the receding and through rules are skipped while the map is young (no cell can qualify
    # within the first ``vacated_after`` / ``through_held`` updates): reach them directly too
    pose, grid, motion = Pose(0.0, 0.0, 0.0), perception.grid, perception.config.motion
    receding_readings(pose, points, ranges, scan.range_max, grid, motion, ask_young=True)
    through_readings(pose, points, ranges, scan.range_max, grid, motion, ask_young=True)
    # the beam model's test (``SnapshotConfig.beam``, off by default), over sigma poses
    short_readings(grid.clear_view(), pose, ranges, bearings, scan.range_max, np.eye(3) * 1e-6)
    # a localizer that finds its match poor searches around the prediction (a real log's
    # turn, a scan of clutter): reach its search directly, as it calls it
    cfg = perception.localizer.config
    pts, _ = scan_points(ranges, bearings, scan.range_max, cfg.near_range, cfg.near_weight, 0)
    correlative_search(
        grid.field_view(), pts, 0.0, 0.0, 0.0, cfg.search_xy, cfg.search_theta, 1,
        cfg.robust_scale,
    )  # fmt: skip
    # what the map held and was seen to move is let go of (``OccupancyGrid.release``): the
    # room's wall, in the throwaway map, is
    grid.release(points[:1])
    grid.likelihood_field()  # the field redone near the cells let go of
    return loaded_kernels() - before
