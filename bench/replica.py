"""Benchmark of the wheelchair bag's replica: ``sim.replica``'s corridors written as a ROS 1 bag and perceived from it.

The replica (a building loop of corridors, a laser 0.85 m ahead of the base, 0.24 m to its left,
turned 42 degrees, 768 beams over 270 degrees at 7.5 Hz, +inf, NaN and the chair's own 0
readings, a robot at 1 m/s, people walking) is written with rosbags' ROS 1 writer (the tests'
``sim.bag_writer.write_bag``, the mount in ``tf_static``) and replayed as ``ontogeny perceive
--bag`` replays a bag (``ontogeny.experience.Experience.from_recording``). Figures: the estimated
laser path against the replica's truth (max and final, m, and as a share of the distance
driven), the odometry's alone, the share of dynamic readings, the trackers, the pipeline's
scans per second (its stages' time, compilation excluded: a warm-up replay first).

    python bench/replica.py                      # a whole loop (75 s, 70 m)
    python bench/replica.py --seconds 20 --start 12 --json
    python bench/replica.py --door-every 0 --odom-drift 0.05 --people 12   # harder variants
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from ontogeny.experience import Experience  # noqa: E402
from ontogeny.recording import Recording  # noqa: E402
from sim.bag_writer import write_bag  # noqa: E402
from sim.replica import LoopConfig, corridor_loop  # noqa: E402
from sim.sensors import Pose  # noqa: E402


def measure(seconds: float, start: float, seed: int, **loop: object) -> dict[str, object]:
    config = LoopConfig(**loop)  # type: ignore[arg-type]
    run = corridor_loop(seconds, config, seed=seed, start=start)
    with tempfile.TemporaryDirectory() as tmp:
        bag = write_bag(Path(tmp) / "wheelchair", run.frames, ros=1, mount=run.config.mount)
        list(Experience.from_recording(Recording(bag, "bag")).run(1.0))  # warm-up
        experience = Experience.from_recording(Recording(bag, "bag"))
        est, dynamic, returned, ids = [], 0, 0, set()
        for frame, percepts, _truth in experience.run():
            est.append(tuple(percepts.pose))
            r = np.asarray(percepts.ranges)
            ok = (r > 0) & (r < frame.scan.range_max)
            dynamic += int((np.asarray(percepts.dynamic) & ok).sum())
            returned += int(ok.sum())
            ids.update(t.id for t in percepts.trackers)
        perception = experience.perception
    est_a = np.array(est)
    n = len(est_a)
    err = np.hypot(*(est_a[:, :2] - run.laser[:n, :2]).T)
    odo = np.array(
        [tuple(Pose(*f.odometry.pose).compose(run.config.mount)) for f in run.frames[:n]]
    )
    odo_err = np.hypot(*(odo[:, :2] - run.laser[:n, :2]).T)
    driven = float(np.hypot(*np.diff(run.base[:n, :2], axis=0).T).sum())
    spent = sum(perception.timings.values())
    return {
        "scans": n,
        "seconds": seconds,
        "start_m": start,
        "seed": seed,
        "loop": {k: v for k, v in loop.items()},
        "driven_m": driven,
        "path_err_max_m": float(err.max()),
        "path_err_final_m": float(err[-1]),
        "path_err_max_share_of_driven": float(err.max() / driven) if driven else None,
        "odometry_err_max_m": float(odo_err.max()),
        "odometry_err_final_m": float(odo_err[-1]),
        "dynamic_share": dynamic / returned if returned else 0.0,
        "trackers": len(ids),
        "people": run.config.people,
        "pipeline_scans_per_s": n / spent if spent > 0 else None,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=75.0, help="the run's length, s")
    parser.add_argument("--start", type=float, default=0.0, help="m along the loop")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--door-every", type=float, default=None, help="m (0: plain walls)")
    parser.add_argument("--odom-drift", type=float, default=None, help="share per step")
    parser.add_argument("--people", type=int, default=None)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    loop = {
        k: v
        for k, v in (
            ("door_every", args.door_every),
            ("odom_drift", args.odom_drift),
            ("people", args.people),
        )
        if v is not None
    }
    out = measure(args.seconds, args.start, args.seed, **loop)
    if args.json:
        print(json.dumps(out))
    else:
        for key, value in out.items():
            print(f"{key:<30} {value:.4g}" if isinstance(value, float) else f"{key:<30} {value}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
