"""Benchmark of the planner: one pose simulation, one A* path, and one trial of each Table 1 task.

On the push scenario's map after the robot has watched the room for 4 s (the bin placed at 3 s):

1. Pose simulation: ``simulate_poses`` of the push action around the bin, the percepts predicted
   with the map's scan prediction (``MapPredictor``), ``--repeats`` times (``simulate_ms``, median).
2. Path: ``FreeSpace.from_grid`` and ``find_path`` (networkx A*) from the robot to behind the bin
   (``path_ms``, median).
3. Trials: one trial of face, approach and push (``trial_s``: wall seconds, ``trial_cpu_s``: this
   process's CPU seconds, steadier on a shared machine; ``sim_s``: simulated seconds).

    python bench/bench_planner.py            # figures as text
    python bench/bench_planner.py --json     # one JSON object
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from grounding.loop import Hold  # noqa: E402
from ontogeny.experience import Experience  # noqa: E402
from ontogeny.experiments.tasks import run_trial  # noqa: E402
from planner.navigate import FreeSpace, find_path  # noqa: E402
from planner.paper_actions import PUSH  # noqa: E402
from planner.pose_simulation import MapPredictor, simulate_poses  # noqa: E402
from planner.situation import Observer  # noqa: E402
from sim.sensors import STOP  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    experience = Experience.in_world("push", seed=0, driver=Hold(STOP))
    observer = Observer()
    situation = None
    for _, percepts, _ in experience.run(4.0):
        if observer.tracker is None and percepts.trackers:
            observer.bind(percepts.trackers[0].id)
        situation = observer.observe(percepts, percepts.snapshots)
    assert situation is not None and situation.loc is not None
    frame = experience.loop.frame
    predictor = MapPredictor(
        experience.perception.grid, frame.scan.bearings(), frame.scan.range_max
    )
    times, kept = [], 0
    for i in range(args.repeats):
        t0 = time.perf_counter()
        sim = simulate_poses(
            PUSH,
            situation.pose,
            situation.loc,
            situation.size,
            target=(3.0, 2.0),
            band=0.0375,
            predictor=predictor,
            rng=i,
        )
        times.append(time.perf_counter() - t0)
        kept = len(sim.kept)
    paths = []
    goal = sim.kept[0].pose if sim.kept else situation.pose
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        space = FreeSpace.from_grid(
            experience.perception.grid, avoid=[(situation.loc, situation.size)]
        )
        find_path(space, (situation.pose.x, situation.pose.y), (goal.x - 0.3, goal.y))
        paths.append(time.perf_counter() - t0)
    trials = {}
    for task in ("face", "approach", "push"):
        w0, c0 = time.perf_counter(), time.process_time()
        row = run_trial(task, 0)
        trials[task] = {"trial_s": round(time.perf_counter() - w0, 2), "trial_cpu_s": round(time.process_time() - c0, 2),
                        "sim_s": round(row["time"], 1), "outcome": row["outcome"]}  # fmt: skip
    out = {
        "simulate_ms": round(1000 * statistics.median(times), 1),
        "simulated_poses": sim.sampled,
        "kept_poses": kept,
        "path_ms": round(1000 * statistics.median(paths), 1),
        "trials": trials,
    }
    if args.json:
        print(json.dumps(out))
        return
    print(
        f"pose simulation: {out['simulate_ms']} ms for {sim.sampled} poses ({kept} kept), median of {args.repeats}"
    )
    print(f"free space + A* path: {out['path_ms']} ms, median of {args.repeats}")
    for task, t in trials.items():
        print(
            f"{task}: {t['trial_s']} s wall, {t['trial_cpu_s']} s CPU, {t['sim_s']} s simulated, {t['outcome']}"
        )


if __name__ == "__main__":
    main()
