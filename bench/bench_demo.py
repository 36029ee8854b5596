"""Benchmark of ``ontogeny demo``: wall and CPU seconds of each stage and of the whole demo.

The demo's default settings (30 s of babbling; two recycle bins and two crates inspected; 8
simulated minutes of babbling trials over 2 processes; the goal in ``push``), into a fresh
knowledge base in a temporary folder. Stage seconds are wall seconds (the stages fan out over
processes); ``cpu_s`` is this process's CPU seconds (the workers' not included).

    python bench/bench_demo.py            # figures as text
    python bench/bench_demo.py --json     # one JSON object
"""

from __future__ import annotations

import argparse
import io
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rich.console import Console  # noqa: E402

from ontogeny.commands.demo import run_demo  # noqa: E402

STAGES = {"1": "perceive + learn", "2": "concepts", "3": "actions", "4": "goal", "5": "SQL"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    wall, cpu = time.perf_counter(), time.process_time()
    with tempfile.TemporaryDirectory() as folder:
        found = run_demo(Path(folder), 30.0, args.seed, Console(file=io.StringIO()))
    result = {
        "wall_s": round(time.perf_counter() - wall, 2),
        "cpu_s": round(time.process_time() - cpu, 2),
        "stage_s": {STAGES[k]: v for k, v in found["stage_s"].items()},  # type: ignore[union-attr]
        "goal_status": found["goal"]["status"],  # type: ignore[index]
        "goal_sim_s": found["goal"]["sim_s"],  # type: ignore[index]
        "actions": len(found["actions"]["actions"]),  # type: ignore[index]
        "concepts": found["concepts"]["concepts"],  # type: ignore[index]
    }
    if args.json:
        print(json.dumps(result))
        return
    print(
        f"ontogeny demo: {result['wall_s']:.1f} s wall, {result['cpu_s']:.1f} s CPU (this process)"
    )
    for name, seconds in result["stage_s"].items():
        print(f"  {name:<18} {seconds:6.1f} s")
    print(
        f"  goal {result['goal_status']} in {result['goal_sim_s']:.1f} simulated s; "
        f"{result['actions']} actions, {result['concepts']} concepts"
    )


if __name__ == "__main__":
    main()
