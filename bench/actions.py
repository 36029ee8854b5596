"""Benchmark of action learning: babbling collection's real-time factor and learning's time, one core.

1. Collection: ``--minutes`` of babbling trials of one seed (``ontogeny.experiments.action_trials``)
   run in this process; ``collect_realtime_factor`` is simulated seconds per CPU second of the
   trials with loc(tau) by Eq 14 (numba's compiled code is loaded and the kinds' shapes learned
   by a warm-up trial first, as a worker does once).
2. The baseline, measured back to back with it: each trial is run a second time right after
   its first run, by the baseline, on the same core, so that the machine's load slows both
   alike; ``baseline_collect_realtime_factor`` is its figure and ``speedup`` ours over it
   (``speedup_trial_quartiles``: the quartiles of the trials' own ratios, the spread the load
   leaves).
   ``--baseline snapshot-centre`` (the default) runs the trial with loc(tau) from the snapshot
   circle's centre (no shape matching); ``--baseline-checkout DIR`` runs the same Eq 14 trial
   with another checkout's code (e.g. a ``git worktree`` of main) in a child process pinned to
   the same core (its own ``.venv`` when it has one); ``--baseline none`` measures ours alone.
3. Learning: the seed's actions from those trials (cutting steps, thresholds, greedy searches,
   control laws, pushability): ``learn_s``, wall-clock on one core, median of ``--repeats``.

    python bench/actions.py            # figures as text
    python bench/actions.py --json     # one JSON object: collect_realtime_factor, learn_s, ...
    python bench/actions.py --baseline-checkout ../main --minutes 10   # against main's code
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import json
import statistics
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from grounding.actions.action_data import LOC_SOURCE  # noqa: E402
from ontogeny.experiments.action_trials import TrialSpec, run_trial  # noqa: E402
from ontogeny.experiments.actions import (  # noqa: E402
    TRIAL_SECONDS,
    learn_seed,
    specs_for,
)

# The child that runs trials with another checkout's code: one spec a line on stdin, one line
# "simulated_s cpu_s" back; only API main has had since Eq 14 came to the trials.
_CHILD = """
import os, sys
os.environ.setdefault("NUMBA_NUM_THREADS", "1")
sys.path.insert(0, os.getcwd())
from ontogeny.experiments.action_trials import TrialSpec, run_trial
run_trial(TrialSpec(10**6, 0, 3.0))
print("ready", flush=True)
for line in sys.stdin:
    seed, index, seconds, heavy, source = line.split()
    r = run_trial(TrialSpec(int(seed), int(index), float(seconds), float(heavy), source))
    print(r.simulated_s, r.cpu_s, flush=True)
"""


class _Checkout:
    """Trials run by another checkout's code in a child process on this process's core."""

    def __init__(self, root: Path, core: int | None) -> None:
        python = root / ".venv" / "bin" / "python"
        command = [str(python if python.exists() else sys.executable), "-c", _CHILD]
        if core is not None:
            command = ["taskset", "-c", str(core), *command]
        self.process = subprocess.Popen(
            command, cwd=root, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
        )
        if self._line() != "ready":
            raise SystemExit(f"the baseline checkout {root} did not start its trials")

    def _line(self) -> str:
        assert self.process.stdout is not None
        line = self.process.stdout.readline().strip()
        if not line:
            raise SystemExit("the baseline checkout's child ended early")
        return line

    def run(self, spec: TrialSpec) -> tuple[float, float]:
        assert self.process.stdin is not None
        fields = (spec.seed, spec.index, spec.seconds, spec.heavy_share, spec.loc_source)
        self.process.stdin.write(" ".join(map(str, fields)) + "\n")
        self.process.stdin.flush()
        simulated, cpu = self._line().split()
        return float(simulated), float(cpu)

    def close(self) -> None:
        assert self.process.stdin is not None
        self.process.stdin.close()
        self.process.wait(timeout=60)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=30.0, help="simulated minutes (one seed)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3, help="learning repeats (median)")
    parser.add_argument(
        "--baseline",
        choices=("snapshot-centre", "none"),
        default="snapshot-centre",
        help="what each trial is run by a second time, back to back (without --baseline-checkout)",
    )
    parser.add_argument(
        "--baseline-checkout",
        type=Path,
        default=None,
        help="run each Eq 14 trial a second time with this checkout's code (e.g. main's worktree)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    core = None
    if hasattr(os, "sched_setaffinity"):
        core = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {core})
    if args.baseline_checkout is not None:
        checkout = _Checkout(args.baseline_checkout.resolve(), core)
        baseline = f"checkout {args.baseline_checkout} (Eq 14)"
    else:
        checkout = None
        baseline = None if args.baseline == "none" else f"loc-source {args.baseline}"
    run_trial(TrialSpec(10**6, 0, 3.0))  # load the compiled code, learn the shapes
    specs = specs_for(args.seed, args.minutes, TRIAL_SECONDS, 0.25)
    results = []
    base_simulated = base_cpu = 0.0
    pairs: list[float] = []  # each trial's baseline CPU over ours (the same simulated length)
    wall = time.perf_counter()
    for spec in specs:
        results.append(run_trial(spec))
        if checkout is not None:
            simulated, cpu = checkout.run(spec)
        elif baseline is not None:
            other = run_trial(replace(spec, loc_source=LOC_SOURCE))
            simulated, cpu = other.simulated_s, other.cpu_s
        else:
            continue
        base_simulated += simulated
        base_cpu += cpu
        pairs.append(cpu / results[-1].cpu_s)
    wall = time.perf_counter() - wall
    if checkout is not None:
        checkout.close()
    simulated = sum(r.simulated_s for r in results)
    cpu = sum(r.cpu_s for r in results)
    times = []
    learned = None
    for _ in range(args.repeats):
        clock = time.perf_counter()
        learned = learn_seed(args.seed, results)
        times.append(time.perf_counter() - clock)
    assert learned is not None
    factor = simulated / cpu
    figures: dict[str, object] = {
        "simulated_minutes": round(simulated / 60.0, 2),
        "trials": len(results),
        "collect_realtime_factor": round(factor, 1),
        "collect_cpu_s": round(cpu, 2),
    }
    if baseline is not None:
        base_factor = base_simulated / base_cpu
        figures |= {
            "baseline": baseline,
            "baseline_collect_realtime_factor": round(base_factor, 1),
            "speedup": round(factor / base_factor, 3),
            "speedup_trial_quartiles": [round(q, 3) for q in statistics.quantiles(pairs, n=4)]
            if len(pairs) > 1
            else None,
        }
    else:
        figures["collect_wall_realtime_factor"] = round(simulated / wall, 1)
    figures |= {
        "learn_s": round(statistics.median(times), 3),
        "samples": learned.learning.samples,
        "actions": len(learned.learning.actions),
        "found": sum(learned.found.values()),
        "command": "python " + " ".join(["bench/actions.py", *sys.argv[1:]]),
    }
    if args.json:
        print(json.dumps(figures))
    else:
        for key, value in figures.items():
            print(f"{key:34s} {value}")


if __name__ == "__main__":
    main()
