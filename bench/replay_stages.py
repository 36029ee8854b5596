"""Per-stage CPU time of the perception pipeline on the real recordings, against a baseline checkout.

Each case is one real recording in ../shared/data (``loop5``, ``aces``, ``csail``: the whole
log; ``people_bag``: the leg_tracker bag's first ``--bag-seconds``), replayed in a child process
pinned to one core, the kernels warmed up first (compilation excluded: ``includes_compilation``
says whether the run still loaded any). Each stage's time (``Perception.timings``) is taken as
CPU time of the pipeline's thread, not wall time, so that other processes on a shared machine
slow it as little as they can. With ``--baseline-checkout DIR``, each run of ours is followed at
once by the same run of DIR's code on the same core (``repeat`` pairs, interleaved), so both see
the same load; the figures that must not change (dynamic share, map consistency, trackers) are
printed for both.

    python bench/replay_stages.py --baseline-checkout DIR --json
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"
CASES: dict[str, tuple[str, float | None, bool]] = {
    "loop5": ("loop5.log", None, False),
    "aces": ("aces-corrected.log", 50.0, False),
    "csail": ("csail-corrected.log", 81.91, False),
    "people_bag": ("person_following_outdoor_1.bag", None, True),
}
"""Each case: its file in ../shared/data, its --range-max (None: the log's), whether a bag."""

CHILD = r"""
import json, sys, time, types
from pathlib import Path
import grounding.pipeline as pipeline
from grounding.jit import loaded_kernels, warm_up
from grounding.scan import ScanSpec
from ontogeny.experience import Experience
from ontogeny.experiments.perception import run_perception
from ontogeny.recording import recording_of
path, range_max, bag, seconds = Path(sys.argv[1]), json.loads(sys.argv[2]), sys.argv[3] == "1", json.loads(sys.argv[4])
# the stages' clock is this thread's CPU time
pipeline.time = types.SimpleNamespace(perf_counter=time.thread_time, thread_time=time.thread_time)
rec = recording_of(None if bag else path, path if bag else None, fov=None, range_max=range_max,
                   scan_topic=None, odom_topic=None, laser_mount=None, footprint=None)
exp = Experience.of("recycle-bin", seed=0, recording=rec)
warm_up(exp.perception.config.scan or ScanSpec.of(exp.first.scan))
kernels = loaded_kernels()
run = run_perception(seconds=seconds, measure_consistency=True, experience=exp)
p = run.perception
print(json.dumps({
    "scans": p.timed,
    "stage_cpu_us_per_scan": {k: 1e6 * v / p.timed for k, v in p.timings.items()},
    "cpu_us_per_scan": 1e6 * sum(p.timings.values()) / p.timed,
    "includes_compilation": loaded_kernels() > kernels,
    "dynamic_share": run.dynamic_share,
    "map_consistency": run.consistency,
    "trackers": len(run.trackers),
    "map_cells": int(p.grid.log_odds.size),
}))
"""


def _core() -> int:
    if hasattr(os, "sched_getaffinity"):
        return sorted(os.sched_getaffinity(0))[0]
    return 0


def run_child(checkout: Path, case: str, bag_seconds: float, core: int) -> dict:
    """One replay of ``case`` by ``checkout``'s code, pinned to ``core``; its figures, or the
    error it ended with."""
    file, range_max, bag = CASES[case]
    seconds = bag_seconds if bag else None
    command = [sys.executable, "-c", CHILD, str(DATA / file), json.dumps(range_max)]
    command += ["1" if bag else "0", json.dumps(seconds)]
    if hasattr(os, "sched_setaffinity"):
        command = ["taskset", "-c", str(core), *command]
    env = {**os.environ, "PYTHONPATH": str(checkout), "NUMBA_NUM_THREADS": "1"}
    done = subprocess.run(command, capture_output=True, text=True, cwd=checkout, env=env)
    if done.returncode != 0:
        return {"error": (done.stderr.strip().splitlines() or ["(no message)"])[-1]}
    return json.loads(done.stdout.strip().splitlines()[-1])


def summarise(runs: list[dict]) -> dict:
    """The runs' figures: each stage's and the total's median (min-max) CPU us per scan, and
    the rest of the median run's."""
    good = [r for r in runs if "error" not in r]
    if not good:
        return {"error": runs[0]["error"]}
    totals = [r["cpu_us_per_scan"] for r in good]
    middle = sorted(good, key=lambda r: r["cpu_us_per_scan"])[len(good) // 2]
    return {
        "cpu_us_per_scan": {
            "min": min(totals),
            "median": statistics.median(totals),
            "max": max(totals),
        },
        "scans_per_cpu_s": 1e6 / statistics.median(totals),
        "stage_cpu_us_per_scan": {
            k: statistics.median(r["stage_cpu_us_per_scan"][k] for r in good)
            for k in middle["stage_cpu_us_per_scan"]
        },
        "includes_compilation": any(r["includes_compilation"] for r in good),
        **{k: middle[k] for k in ("scans", "dynamic_share", "map_consistency", "trackers")},
        "map_cells": middle["map_cells"],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--repeat", type=int, default=2, help="runs (pairs) per case")
    parser.add_argument("--cases", nargs="*", default=list(CASES), choices=list(CASES))
    parser.add_argument("--bag-seconds", type=float, default=60.0, help="the bag's first seconds")
    parser.add_argument("--baseline-checkout", type=Path, default=None, help="another checkout")
    args = parser.parse_args(argv)
    core = _core()
    out: dict[str, object] = {"repeat": args.repeat, "bag_seconds": args.bag_seconds}
    cases: dict[str, dict] = {}
    for case in args.cases:
        if not (DATA / CASES[case][0]).is_file():
            print(f"skipped {case}: {DATA / CASES[case][0]} is not there", file=sys.stderr)
            continue
        ours, theirs = [], []
        for _ in range(args.repeat):
            ours.append(run_child(ROOT, case, args.bag_seconds, core))
            if args.baseline_checkout is not None:
                theirs.append(run_child(args.baseline_checkout, case, args.bag_seconds, core))
        cases[case] = {"ours": summarise(ours)}
        if theirs:
            cases[case]["baseline"] = summarise(theirs)
    out["load_average"] = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    out["cases"] = cases
    if args.json:
        print(json.dumps(out))
        return 0
    for case, sides in cases.items():
        for side, c in sides.items():
            if "error" in c:
                print(f"{case:<11} {side:<8} failed: {c['error']}")
                continue
            t = c["cpu_us_per_scan"]
            stages = ", ".join(f"{k} {v:.0f}" for k, v in c["stage_cpu_us_per_scan"].items())
            print(
                f"{case:<11} {side:<8} {t['median']:,.0f} us/scan ({t['min']:,.0f}-"
                f"{t['max']:,.0f}), {c['scans_per_cpu_s']:,.0f} scans per CPU s; {stages}; "
                f"dynamic {c['dynamic_share']:.5f}, consistency {c['map_consistency']:.5f}, "
                f"{c['trackers']} trackers"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
