"""Benchmark of action learning: babbling collection's real-time factor and learning's time, one core.

1. Collection: ``--minutes`` of babbling trials of one seed (``ontogeny.experiments.action_trials``)
   run in this process; ``collect_realtime_factor`` is simulated seconds per CPU second of the
   trials (numba's compiled code is loaded by a warm-up trial first, as a worker does once).
2. Learning: the seed's actions from those trials (cutting steps, thresholds, greedy searches,
   control laws, pushability): ``learn_s``, wall-clock on one core, median of ``--repeats``.

    python bench/actions.py            # figures as text
    python bench/actions.py --json     # one JSON object: collect_realtime_factor, learn_s, ...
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

from ontogeny.experiments.action_trials import TrialSpec, run_trial  # noqa: E402
from ontogeny.experiments.actions import (  # noqa: E402
    TRIAL_SECONDS,
    collect,
    learn_seed,
    specs_for,
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=30.0, help="simulated minutes (one seed)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3, help="learning repeats (median)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    run_trial(TrialSpec(10**6, 0, 3.0))  # load the compiled code
    specs = specs_for(args.seed, args.minutes, TRIAL_SECONDS, 0.25)
    wall = time.perf_counter()
    results = collect(specs, workers=1)
    wall = time.perf_counter() - wall
    simulated = sum(r.simulated_s for r in results)
    cpu = sum(r.cpu_s for r in results)
    times = []
    learned = None
    for _ in range(args.repeats):
        clock = time.perf_counter()
        learned = learn_seed(args.seed, results)
        times.append(time.perf_counter() - clock)
    assert learned is not None
    figures = {
        "simulated_minutes": round(simulated / 60.0, 2),
        "trials": len(results),
        "collect_realtime_factor": round(simulated / cpu, 1),
        "collect_wall_realtime_factor": round(simulated / wall, 1),
        "learn_s": round(statistics.median(times), 3),
        "samples": learned.learning.samples,
        "actions": len(learned.learning.actions),
        "found": sum(learned.found.values()),
        "command": "python bench/actions.py --json",
    }
    if args.json:
        print(json.dumps(figures))
    else:
        for key, value in figures.items():
            print(f"{key:30s} {value}")


if __name__ == "__main__":
    main()
