"""Benchmark of the simulator: our ray caster against pymunk's queries, real-time factor, memory.

Run ``python bench/bench_sim.py`` (``--json`` prints one JSON object). Everything runs in one process
pinned to one core; numba is compiled and warmed up before any timing. Each timing is the best of
several repeats (the least disturbed by other processes on a shared machine).

- ``raycast_scans_per_s``: ``sim.lidar.cast_rays`` over the 181 beams, noise-free, in a walled
  6 x 4 m room with five objects (a bin, a box, a triangle, an L-shape, a four-legged chair), from
  poses spread over the free floor. ``lidar_scan_us`` is the whole ``Lidar.scan`` (noise,
  dropouts, the LaserScan record) over the same geometry.
- ``pymunk_scans_per_s``: a plain Python loop of ``space.segment_query_first`` over the same beams
  from the same poses in a pymunk space holding the same shapes; ``raycast_speedup`` the ratio.
- ``realtime_factor``: simulated seconds per wall second of ``sim.world.World`` (physics, laser at
  10 Hz, odometry) on ``recycle-bin`` and ``clutter``, driven by motor babbling (a command from
  {-0.2, 0, 0.2} m/s x {-0.4, 0, 0.4} rad/s held for 1 s).
- ``peak_rss_mb``: the process's peak resident memory (``resource.getrusage``).
"""

from __future__ import annotations

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
if hasattr(os, "sched_setaffinity"):
    os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import resource  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402

import numpy as np  # noqa: E402
import pymunk  # noqa: E402

from sim.lidar import Lidar, LidarConfig, cast_rays, shape_geometry  # noqa: E402
from sim.sensors import TICK, MotorCommand, Pose  # noqa: E402

SCENARIOS = ("recycle-bin", "clutter")
ROOM = (6.0, 4.0)


def bench_room() -> tuple[pymunk.Space, list[pymunk.Shape]]:
    """A 6 x 4 m room with 0.3 m thick walls and five objects, as a pymunk space and its shapes."""
    w, h = ROOM
    space = pymunk.Space()
    shapes: list[pymunk.Shape] = []

    def static_box(cx: float, cy: float, sx: float, sy: float) -> None:
        body = pymunk.Body(body_type=pymunk.Body.STATIC)
        body.position = (cx, cy)
        shape = pymunk.Poly.create_box(body, (sx, sy))
        space.add(body, shape)
        shapes.append(shape)

    t = 0.3
    static_box(w / 2, -t / 2, w + 2 * t, t)
    static_box(w / 2, h + t / 2, w + 2 * t, t)
    static_box(-t / 2, h / 2, t, h)
    static_box(w + t / 2, h / 2, t, h)

    def body_at(x: float, y: float, angle: float) -> pymunk.Body:
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        body.position = (x, y)
        body.angle = angle
        space.add(body)
        return body

    bin_body = body_at(3.0, 2.0, 0.0)
    shapes.append(pymunk.Circle(bin_body, 0.2))
    box_body = body_at(4.5, 1.0, 0.4)
    shapes.append(pymunk.Poly.create_box(box_body, (0.5, 0.3)))
    tri_body = body_at(4.8, 3.0, 1.0)
    shapes.append(pymunk.Poly(tri_body, [(0.25, 0.0), (-0.15, 0.2), (-0.15, -0.2)]))
    ell_body = body_at(1.8, 3.1, -0.3)
    shapes.append(pymunk.Poly(ell_body, [(-0.3, -0.05), (0.3, -0.05), (0.3, 0.05), (-0.3, 0.05)]))
    shapes.append(pymunk.Poly(ell_body, [(-0.3, 0.05), (-0.2, 0.05), (-0.2, 0.4), (-0.3, 0.4)]))
    chair_body = body_at(2.0, 0.8, 0.2)
    for lx, ly in ((-0.2, -0.2), (0.2, -0.2), (0.2, 0.2), (-0.2, 0.2)):
        shapes.append(pymunk.Circle(chair_body, 0.02, (lx, ly)))
    for shape in shapes[4:]:
        space.add(shape)
    return space, shapes


def free_poses(space: pymunk.Space, n: int, seed: int = 0) -> list[Pose]:
    """``n`` poses at least a robot radius from every shape, with random headings."""
    rng = np.random.default_rng(seed)
    poses: list[Pose] = []
    while len(poses) < n:
        x, y = rng.uniform(0.25, ROOM[0] - 0.25), rng.uniform(0.25, ROOM[1] - 0.25)
        if space.point_query_nearest((x, y), 0.2, pymunk.ShapeFilter()) is None:
            poses.append(Pose(float(x), float(y), float(rng.uniform(-math.pi, math.pi))))
    return poses


def best_time(run: Callable[[], None], repeats: int) -> float:
    """The least wall time of ``repeats`` calls of ``run``, s."""
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return best


def bench_raycast(n_poses: int = 200, repeats: int = 7) -> dict[str, float]:
    space, shapes = bench_room()
    geometry = shape_geometry(shapes)
    poses = free_poses(space, n_poses)
    config = LidarConfig()
    bearings = config.bearings()
    lidar = Lidar(config)
    rng = np.random.default_rng(0)
    range_max = config.range_max
    segments, circles = geometry.segments, geometry.circles

    def ours() -> None:
        for p in poses:
            cast_rays(p.x, p.y, p.theta, bearings, segments, circles, range_max)

    def ours_full() -> None:
        for p in poses:
            lidar.scan(0.0, p, geometry, rng)

    query = space.segment_query_first
    shape_filter = pymunk.ShapeFilter()
    angles = bearings.tolist()

    def theirs() -> None:
        for p in poses:
            ranges = []
            for b in angles:
                a = p.theta + b
                end = (p.x + range_max * math.cos(a), p.y + range_max * math.sin(a))
                hit = query((p.x, p.y), end, 0.0, shape_filter)
                ranges.append(hit.alpha * range_max if hit is not None else range_max)

    # warm-up: numba compiles (or loads its cache) on the first call
    ours()
    ours_full()
    # the two agree before either is timed
    for p in poses[:20]:
        r, _ = cast_rays(p.x, p.y, p.theta, bearings, segments, circles, range_max)
        for i, b in enumerate(angles):
            a = p.theta + b
            end = (p.x + range_max * math.cos(a), p.y + range_max * math.sin(a))
            hit = query((p.x, p.y), end, 0.0, shape_filter)
            want = hit.alpha * range_max if hit is not None else range_max
            assert abs(r[i] - want) < 1e-6, (p, i, r[i], want)

    t_ours = best_time(ours, repeats) / n_poses
    t_full = best_time(ours_full, repeats) / n_poses
    t_theirs = best_time(theirs, max(2, repeats // 3)) / n_poses
    return {
        "raycast_scans_per_s": 1.0 / t_ours,
        "raycast_scan_us": t_ours * 1e6,
        "lidar_scan_us": t_full * 1e6,
        "pymunk_scans_per_s": 1.0 / t_theirs,
        "pymunk_scan_us": t_theirs * 1e6,
        "raycast_speedup": t_theirs / t_ours,
        "n_beams": float(config.n_beams),
        "n_segments": float(segments.shape[0]),
        "n_circles": float(circles.shape[0]),
    }


def babbling(seed: int, n_ticks: int, hold_ticks: int = 10) -> list[MotorCommand]:
    """Motor babbling: a command from the DESIGN's set, held for ``hold_ticks`` ticks."""
    rng = np.random.default_rng(seed)
    drives, turns = (-0.2, 0.0, 0.2), (-0.4, 0.0, 0.4)
    commands: list[MotorCommand] = []
    while len(commands) < n_ticks:
        cmd = MotorCommand(drives[rng.integers(3)], turns[rng.integers(3)])
        commands.extend([cmd] * hold_ticks)
    return commands[:n_ticks]


def bench_realtime(sim_seconds: float = 300.0, repeats: int = 3) -> dict[str, float | None]:
    """Simulated seconds per wall second of World on each scenario (None where World is missing)."""
    try:
        from sim.world import World
    except ImportError as error:
        print(f"note: sim.world is not available ({error}); no real-time factor", file=sys.stderr)
        return dict.fromkeys(SCENARIOS)
    n_ticks = round(sim_seconds / TICK)
    commands = babbling(1, n_ticks)
    factors: dict[str, float | None] = {}
    for name in SCENARIOS:
        world = World(name, seed=0)
        world.reset(seed=0)
        for cmd in commands[:20]:  # warm-up: the first scans compile or load numba code
            world.step(cmd)

        def run(world: World = world) -> None:
            world.reset(seed=0)
            for cmd in commands:
                world.step(cmd)

        factors[name] = n_ticks * TICK / best_time(run, repeats)
    return factors


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument(
        "--sim-seconds", type=float, default=300.0, help="simulated seconds per real-time run"
    )
    args = parser.parse_args(argv)
    figures: dict[str, object] = dict(bench_raycast())
    figures["realtime_factor"] = bench_realtime(args.sim_seconds)
    figures["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    figures["cores_used"] = (
        len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    )
    figures["machine"] = f"{platform.machine()} {platform.processor() or platform.system()}"
    figures["python"] = platform.python_version()
    if args.json:
        print(json.dumps(figures, sort_keys=True))
        return 0
    f = figures
    print(
        f"ray caster : {f['raycast_scans_per_s']:10.0f} scans/s  ({f['raycast_scan_us']:.1f} us a "
        f"scan of {f['n_beams']:.0f} beams over {f['n_segments']:.0f} segments and "
        f"{f['n_circles']:.0f} circles; whole Lidar.scan {f['lidar_scan_us']:.1f} us)"
    )
    print(
        f"pymunk loop: {f['pymunk_scans_per_s']:10.0f} scans/s  ({f['pymunk_scan_us']:.1f} us a "
        f"scan)   speed-up {f['raycast_speedup']:.1f}x"
    )
    for name, factor in f["realtime_factor"].items():  # type: ignore[union-attr]
        shown = "n/a (sim.world missing)" if factor is None else f"{factor:.0f}x real time"
        print(f"world {name:12s}: {shown}")
    print(f"peak RSS   : {f['peak_rss_mb']:.0f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
