"""Benchmark of replay through the command line: ``ontogeny perceive --log/--bag`` on several lasers.

Each case is a recording replayed by the command line in a child process pinned to one core
(``python -m ontogeny.cli perceive ... --json``), as a user runs it:

- real recordings, when ../shared/data is there (each case skipped, and said so, where it is
  not): ``loop5``, the DP-SLAM log (181 beams over 180 degrees, 551 scans); ``aces`` and
  ``csail``, the CARMEN logs (``FLASER`` lines: 180 beams, no-returns at 50 m, 440 scans; 361
  beams, no-returns at 81.91 m, 406 scans); ``people_bag``, the leg_tracker ROS 1 bag (245
  beams, 7,170 scans, no odometry: scan matching alone);
- ``log181``, ``bag181``: ``--scans`` scans of babbling in ``recycle-bin`` (the bin placed at
  10 s) with the simulator's laser (181 beams over 180 degrees, 8 m), as a DP-SLAM text log and
  as a ROS 2 bag;
- ``log768``, ``bag768_ros1``, ``bag768_ros2``: the same run seen by a 768-beam laser over 270
  degrees, 11 m, as a DP-SLAM log (``--fov 270 --range-max 11``) and as ROS 1 and ROS 2 bags.

The recordings are written first (the bags with rosbags' writers, by ``tests/sim/bags.py``).
Figures per case, over ``--repeat`` runs (min / median / max):

- ``pipeline_scans_per_s``: the command's own figure, the perception pipeline's scans per second
  (its stage timings: numba's kernels are warmed up for the laser before the run, and the
  summary's ``includes_compilation`` says whether the run still compiled or loaded any);
- ``pipeline_cpu_scans_per_s``: the same stages per CPU second of the pipeline's thread (the
  command's figure, not lengthened while other processes hold the core);
- ``run_cpu_scans_per_s``: the command's figure of its whole run loop (the recording's body, the
  pipeline, the map-consistency meter) per CPU second of its process: on a machine shared with
  other work, the figure least slowed by it;
- ``command_scans_per_s``: scans per wall second of the whole command, process start, imports,
  reading the recording, warm-up and pictures included;
- ``stage_us_per_scan``: each stage's time per scan (``Perception.timings``: clean, localize,
  snapshots, trackers, percepts, map), the median run's;
- and, for the real recordings, ``dynamic_share``, ``map_consistency``, ``trackers`` and
  ``odometry_vs_estimate_final_m`` (None without odometry).

The headline keys ``replay_181_scans_per_s`` and ``replay_768_scans_per_s`` are the slowest case's
best pipeline figure for each beam count (goals: >= 1,000 and >= 500);
``replay_181_cpu_scans_per_s`` and ``replay_768_cpu_scans_per_s`` the same of the pipeline's
CPU figure.

    python bench/bench_replay.py            # figures as text
    python bench/bench_replay.py --json     # one JSON object
"""

from __future__ import annotations

import os
import sys

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sim.lidar import LidarConfig  # noqa: E402
from tests.sim.bags import WIDE, world_frames, write_bag  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
LOOP5 = DATA / "loop5.log"
REAL: dict[str, tuple[int, str, list[str]]] = {
    "loop5": (181, "loop5.log", ["--log"]),
    "aces": (180, "aces-corrected.log", ["--range-max", "50", "--log"]),
    "csail": (361, "csail-corrected.log", ["--range-max", "81.91", "--log"]),
    "people_bag": (245, "person_following_outdoor_1.bag", ["--bag"]),
}
"""The real recordings: beam count, file in ../shared/data, options before its path."""


def _pin() -> None:
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})


def write_dpslam(path: Path, frames) -> Path:  # noqa: ANN001 - SensorFrames
    """The frames as a DP-SLAM text log (``Odometry`` and ``Laser`` lines)."""
    lines = []
    for f in frames:
        o = f.odometry
        lines.append(f"Odometry {o.x:.6f} {o.y:.6f} {o.theta:.6f}")
        lines.append(f"Laser {f.scan.n} " + " ".join(f"{r:.4f}" for r in f.scan.ranges))
    path.write_text("\n".join(lines) + "\n")
    return path


def recordings(
    folder: Path, scans: int, wanted: list[str] | None = None
) -> dict[str, tuple[int, list[str]]]:
    """Each case (of ``wanted``, None: all): its beam count and the command-line arguments
    naming its recording."""
    seconds = (scans - 1) * 0.1
    narrow = world_frames(seconds, LidarConfig())
    wide = world_frames(seconds, WIDE)
    cases: dict[str, tuple[int, list[str]]] = {}
    for name, (beams, file, options) in REAL.items():
        if (DATA / file).is_file():
            cases[name] = (beams, [*options, str(DATA / file)])
        else:
            print(f"skipped {name}: {DATA / file} is not there", file=sys.stderr)
    simulated = ("log181", "bag181", "log768", "bag768_ros1", "bag768_ros2")
    if wanted is not None and not set(wanted) & set(simulated):
        return cases
    cases["log181"] = (181, ["--log", str(write_dpslam(folder / "narrow.log", narrow))])
    cases["bag181"] = (181, ["--bag", str(write_bag(folder / "narrow2", narrow, ros=2))])
    wide_log = write_dpslam(folder / "wide.log", wide)
    cases["log768"] = (768, ["--log", str(wide_log), "--fov", "270", "--range-max", "11"])
    cases["bag768_ros1"] = (768, ["--bag", str(write_bag(folder / "wide1", wide, ros=1))])
    cases["bag768_ros2"] = (768, ["--bag", str(write_bag(folder / "wide2", wide, ros=2))])
    return cases


def run_case(args: list[str], out: Path) -> dict[str, float | bool]:
    """One run of ``ontogeny perceive`` on a recording, in a child process (pinned like us)."""
    command = [sys.executable, "-m", "ontogeny.cli", "perceive", *args, "--out", str(out), "--json"]
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, cwd=ROOT, check=False)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed ({done.returncode}): {done.stderr.strip()}")
    summary = json.loads(done.stdout)
    return {
        "scans": summary["scans"],
        "pipeline_scans_per_s": summary["pipeline_scans_per_s"],
        "command_scans_per_s": summary["scans"] / wall,
        "run_cpu_scans_per_s": summary["run_cpu_scans_per_s"],
        "pipeline_cpu_scans_per_s": summary["pipeline_cpu_scans_per_s"],
        "includes_compilation": summary["includes_compilation"],
        "stage_us_per_scan": summary["stage_us_per_scan"],
        "dynamic_share": summary["dynamic_share"],
        "map_consistency": summary["map_consistency"],
        "trackers": summary["trackers"],
        "odometry_vs_estimate_final_m": summary["odometry_vs_estimate_final_m"],
    }


def _spread(values: list[float]) -> dict[str, float]:
    return {"min": min(values), "median": statistics.median(values), "max": max(values)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--scans", type=int, default=3000, help="scans per simulated recording")
    parser.add_argument("--repeat", type=int, default=3, help="runs per case")
    parser.add_argument("--cases", nargs="*", default=None, help="only these cases")
    args = parser.parse_args(argv)
    _pin()
    out: dict[str, object] = {"scans_per_recording": args.scans, "repeat": args.repeat}
    cases: dict[str, dict[str, object]] = {}
    with tempfile.TemporaryDirectory(prefix="bench-replay-") as tmp:
        folder = Path(tmp)
        for name, (beams, case_args) in recordings(folder, args.scans, args.cases).items():
            if args.cases is not None and name not in args.cases:
                continue
            runs = [run_case(case_args, folder / "out") for _ in range(args.repeat)]
            cases[name] = {
                "beams": beams,
                "scans": runs[0]["scans"],
                "pipeline_scans_per_s": _spread([r["pipeline_scans_per_s"] for r in runs]),
                "command_scans_per_s": _spread([r["command_scans_per_s"] for r in runs]),
                "run_cpu_scans_per_s": _spread([r["run_cpu_scans_per_s"] for r in runs]),
                "pipeline_cpu_scans_per_s": _spread([r["pipeline_cpu_scans_per_s"] for r in runs]),
                "includes_compilation": any(r["includes_compilation"] for r in runs),
                **{
                    k: sorted(runs, key=lambda r: r["pipeline_scans_per_s"])[len(runs) // 2][k]
                    for k in (
                        "stage_us_per_scan",
                        "dynamic_share",
                        "map_consistency",
                        "trackers",
                        "odometry_vs_estimate_final_m",
                    )
                },
            }
    for beams in (181, 768):
        best = [c["pipeline_scans_per_s"]["max"] for c in cases.values() if c["beams"] == beams]
        # (the real recordings of other beam counts are reported per case below)
        out[f"replay_{beams}_scans_per_s"] = min(best) if best else None
        cpu = [c["pipeline_cpu_scans_per_s"]["max"] for c in cases.values() if c["beams"] == beams]
        out[f"replay_{beams}_cpu_scans_per_s"] = min(cpu) if cpu else None
    out["load_average"] = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    out["includes_compilation"] = any(c["includes_compilation"] for c in cases.values())
    out["cases"] = cases
    if args.json:
        print(json.dumps(out))
    else:
        for key in (
            "replay_181_scans_per_s",
            "replay_768_scans_per_s",
            "replay_181_cpu_scans_per_s",
            "replay_768_cpu_scans_per_s",
            "includes_compilation",
            "load_average",
        ):
            value = out[key]
            print(f"{key:<28} {value:,.0f}" if isinstance(value, float) else f"{key:<28} {value}")
        print("scans/s per case, min / median / max:")
        for name, c in cases.items():
            p, q, u, w = (
                c["pipeline_scans_per_s"],
                c["pipeline_cpu_scans_per_s"],
                c["run_cpu_scans_per_s"],
                c["command_scans_per_s"],
            )
            print(
                f"  {name:<12} {c['beams']:>4} beams, {c['scans']:>5} scans: pipeline "
                f"{p['min']:,.0f} / {p['median']:,.0f} / {p['max']:,.0f}; per CPU s "
                f"{q['min']:,.0f} / {q['median']:,.0f} / {q['max']:,.0f}; run per CPU s "
                f"{u['min']:,.0f} / {u['median']:,.0f} / {u['max']:,.0f}; whole command "
                f"{w['min']:,.0f} / {w['median']:,.0f} / {w['max']:,.0f}"
            )
            stages = ", ".join(f"{k} {v:.0f}" for k, v in c["stage_us_per_scan"].items())
            print(f"  {'':<12} stages (us/scan, median run): {stages}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
