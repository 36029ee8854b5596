"""Benchmark of grounded perception: pipeline speed per stage, the closed loop, accuracy, loop5.

On one core:

- pipeline speed: ``--ticks`` frames of babbling in ``recycle-bin`` are recorded first, then fed to a
  fresh ``grounding.pipeline.Perception`` (the simulator's cost excluded); scans per second of the
  whole pipeline and of each stage (clean, localize, snapshots, trackers, percepts, map); then
  ``grounding.map.scan_prediction.predict_scan`` on the final map (time per scan, agreement);
- the closed loop: ``sim.world.World`` plus ``Perception``, laser at 10 Hz: simulated seconds per
  wall second (the real-time factor);
- accuracy against the simulator's truth (``ontogeny.experiments.perception``, the TRACKING
  engineer's scorer): a ``--seconds`` babbling run in ``recycle-bin`` (localization, detection,
  identity, percepts) and one in ``empty-room`` (spurious trackers per 10,000 scans);
- real data: the pipeline on ``../shared/data/loop5.log`` through ``sim.replay.Replay``, with
  ``grounding.map.consistency.ConsistencyMeter``: the map's consistency (static endpoints within one cell
  of a cell the map held occupied before that scan, scans 2..N) and the share of dynamic readings;
  ``loop5_scans_per_s`` is the pipeline's alone, the meter's time per scan is ``loop5_meter_us``.

- the scene suite (``ontogeny.experiments.suite``, key ``suite``): ``--suite-seconds`` babbling
  runs of every built-in scenario (the default room's four, the 10 x 8 m hall, the corridor, the
  walking people, the L-shaped room, the pillars) and ``random(1..4)``, each over
  ``--suite-seeds`` seeds, fanned out over ``--workers`` processes; per scene, each figure as
  min / median / max over the seeds, and whether issue 12's targets hold on the worst seed.
  ``--split test`` (the default) runs the held-out split instead: seeds 100-109 of every
  built-in scene and the rooms random(100) to random(129) (``ontogeny.experiments.suite``);
  ``--split dev`` the scenes and seeds the rules were tuned on.

Every timed part runs after a warm-up (``grounding.jit.warm_up`` for the part's laser, and a few
simulator ticks), so no figure includes numba's compilation or the loading of its cache; the
summary's ``includes_compilation`` says whether any timed part still compiled or loaded a kernel
(``grounding.jit.loaded_kernels`` over ``grounding`` and ``sim``).

    python bench/perception.py            # figures as text
    python bench/perception.py --json     # one JSON object
    python bench/perception.py --figures out/   # also the loop5 map as a PNG
    python bench/perception.py --only-suite --suite-seconds 120   # the suite alone, shorter
    python bench/perception.py --only-suite --split dev --json    # the dev split's suite
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from grounding.actions.babbling import Babbler  # noqa: E402
from grounding.jit import loaded_kernels, warm_up  # noqa: E402
from grounding.map.consistency import ConsistencyMeter  # noqa: E402
from grounding.pipeline import STAGES, Perception  # noqa: E402
from grounding.scan import ScanSpec  # noqa: E402
from sim.replay import Replay  # noqa: E402
from sim.world import World  # noqa: E402

LOOP5 = ROOT.parent / "shared" / "data" / "loop5.log"
COMPILED: list[bool] = []
"""Per timed part, whether it compiled or loaded a numba kernel (``includes_compilation``)."""


def _kernels() -> int:
    return loaded_kernels(("grounding", "sim"))


def _pin() -> None:
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {0})


def _record(ticks: int, seed: int):
    world = World("recycle-bin", seed=seed)
    frame = world.reset(seed=seed)
    start = world.truth().robot
    babbler = Babbler(seed)
    frames = [frame]
    for _ in range(ticks - 1):
        frame = world.step(babbler.at(frame.t))
        frames.append(frame)
    return start, frames


def pipeline_speed(ticks: int, seed: int) -> dict[str, float]:
    start, frames = _record(ticks, seed)
    warm_up(ScanSpec.of(frames[0].scan))  # compile / load the numba caches outside the timing
    perception = Perception(start)
    poses = []
    kernels = _kernels()
    t0 = time.perf_counter()
    for frame in frames:
        poses.append(perception.update(frame).pose)
    wall = time.perf_counter() - t0
    COMPILED.append(_kernels() > kernels)
    out = {"pipeline_scans_per_s": len(frames) / wall}
    out.update(scan_prediction(perception, frames, poses))
    for stage in STAGES:
        spent = perception.timings[stage]
        out[f"stage_{stage}_scans_per_s"] = len(frames) / spent if spent > 0 else float("inf")
        out[f"stage_{stage}_us"] = 1e6 * spent / len(frames)
    return out


def scan_prediction(perception: Perception, frames, poses) -> dict[str, float]:
    """``predict_scan`` on the run's final map at every 10th tick's estimated pose: its time per
    scan and the share of returned beams predicted within 10 cm (2 cells) of the real reading
    (objects are not in the static map, so their beams count as misses)."""
    import numpy as np

    from grounding.map.scan_prediction import predict_scan

    picks = list(range(0, len(frames), 10))
    bearings = frames[0].scan.bearings()
    predict_scan(perception.grid, poses[0], bearings, frames[0].scan.range_max)  # compile
    t0 = time.perf_counter()
    preds = [
        predict_scan(perception.grid, poses[k], bearings, frames[k].scan.range_max) for k in picks
    ]
    wall = time.perf_counter() - t0
    good = total = 0
    for k, pred in zip(picks, preds, strict=True):
        real = np.asarray(frames[k].scan.ranges, dtype=np.float64)
        seen = real < frames[k].scan.range_max
        good += int((np.abs(pred[seen] - real[seen]) < 0.1).sum())
        total += int(seen.sum())
    return {
        "predict_scan_us": 1e6 * wall / len(picks),
        "predict_scan_within_10cm_share": good / total,
    }


def closed_loop(ticks: int, seed: int) -> dict[str, float]:
    world = World("recycle-bin", seed=seed)
    for _ in range(3):  # the simulator's kernels, outside the timing
        world.step(Babbler(seed).at(0.0))
    frame = world.reset(seed=seed)
    warm_up(ScanSpec.of(frame.scan))
    perception = Perception(world.truth().robot)
    babbler = Babbler(seed)
    kernels = _kernels()
    t0 = time.perf_counter()
    for _ in range(ticks):
        perception.update(frame)
        frame = world.step(babbler.at(frame.t))
    wall = time.perf_counter() - t0
    COMPILED.append(_kernels() > kernels)
    return {"closed_loop_realtime_factor": ticks * 0.1 / wall, "closed_loop_ticks": ticks}


def accuracy(seconds: float, seed: int) -> dict[str, float | int | None]:
    from ontogeny.experiments.perception import run_perception

    run = run_perception("recycle-bin", seconds, seed=seed)
    score = run.score.as_dict()
    keys = (
        "loc_err_median_m",
        "loc_err_max_m",
        "head_err_median_deg",
        "head_err_max_deg",
        "detection_recall",
        "placement_latency_max_ticks",
        "id_switches",
        "angle_within_1deg_share",
        "dist_within_2cm_share",
    )
    out = {k: score[k] for k in keys}
    empty = run_perception("empty-room", seconds, seed=seed).score.as_dict()
    out["spurious_trackers_per_10k_scans"] = empty["spurious_trackers_per_10k_scans"]
    out["empty_room_ticks"] = empty["ticks"]
    return out


def loop5(figures: Path | None) -> dict[str, float | int | None]:
    if not LOOP5.is_file():
        return {"loop5_consistency": None, "loop5_dynamic_share": None}
    replay = Replay(LOOP5)
    frame = replay.reset()
    warm_up(ScanSpec.of(frame.scan))
    perception = Perception(frame.odometry.pose)
    meter = ConsistencyMeter(perception.grid)
    path = []
    kernels = _kernels()
    t0 = time.perf_counter()
    while True:
        path.append(perception.update(frame).pose)
        try:
            frame = replay.step()
        except EOFError:
            break
    wall = time.perf_counter() - t0
    COMPILED.append(_kernels() > kernels)
    if figures is not None:
        _loop5_figure(perception, path, figures / "loop5_map.png")
    # the meter's own time is not the pipeline's
    return {
        "loop5_consistency": meter.consistency,
        "loop5_dynamic_share": meter.dynamic_share,
        "loop5_scans": meter.scans,
        "loop5_scans_per_s": meter.scans / (wall - meter.seconds),
        "loop5_meter_us": 1e6 * meter.seconds / meter.scans,
        "loop5_grid_cells": int(perception.grid.log_odds.size),
    }


def _loop5_figure(perception: Perception, path, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    grid = perception.grid
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(9, 9))
    p = 1.0 / (1.0 + np.exp(-grid.log_odds.T))
    ax.imshow(p, origin="lower", extent=grid.extent, cmap="gray_r", vmin=0, vmax=1)
    clear = np.ma.masked_where(~grid.ever_clear.T, grid.ever_clear.T)
    ax.imshow(clear, origin="lower", extent=grid.extent, cmap="Blues", alpha=0.15, vmin=0, vmax=1)
    xy = np.array(path)
    ax.plot(xy[:, 0], xy[:, 1], "r-", lw=1, label="estimated path")
    ax.set_title("loop5: occupancy (grey), ever-clear (blue), scan-matched path (red)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="upper right")
    fig.savefig(out, dpi=100, bbox_inches="tight")
    plt.close(fig)


def suite(
    seconds: float,
    seeds: int | None,
    workers: int | None,
    scenes: list[str] | None,
    split: str,
    overrides: tuple[tuple[str, object], ...] = (),
):
    """The scene suite of ``split``, with progress on stderr (stdout stays one JSON object).

    ``seeds``: dev, seeds 0 .. N-1 (default 3); test, the first N of 100-109 (default all 10)."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from ontogeny.experiments.suite import DEV_SEEDS, TEST_SEEDS, run_suite, split_trials

    if split == "dev":
        chosen = list(range(seeds)) if seeds is not None else list(DEV_SEEDS)
    else:
        chosen = list(TEST_SEEDS[: seeds if seeds is not None else len(TEST_SEEDS)])
    trials = split_trials(split, chosen, scenes)
    with Progress(
        TextColumn("suite"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.description}"),
        TimeElapsedColumn(),
        console=Console(stderr=True),
    ) as progress:
        task = progress.add_task("", total=len(trials))

        def done(k: int, total: int, result: dict) -> None:
            progress.update(
                task, completed=k, description=f"{result['scene']} seed {result['seed']}"
            )

        return run_suite(
            seconds=seconds,
            workers=workers,
            on_done=done,
            runs=trials,
            split=split,
            overrides=overrides,
        )


def _print_suite(result: dict) -> None:
    shown = (
        ("detection_recall", "recall", "{:.4f}"),
        ("detection_recall_on_seen_floor", "recall-seen", "{:.4f}"),
        ("placed_recall", "placed", "{:.4f}"),
        ("moved_recall", "moved", "{:.3f}"),
        ("spurious_trackers_per_10k_scans", "spur/10k", "{:.2f}"),
        ("duplicate_trackers", "dup", "{:.0f}"),
        ("id_switches", "idsw", "{:.0f}"),
        ("reid_after_occlusion_share", "reid-occl", "{:.2f}"),
        ("people_recall", "ppl-rec", "{:.3f}"),
        ("people_precision", "ppl-prec", "{:.3f}"),
        ("bearing_err_median_deg", "bear-med", "{:.2f}"),
        ("loc_err_max_m", "loc-max", "{:.3f}"),
    )
    print(
        f"\nsuite, {result['split']} split: {result['seconds']:g} s per run, seeds "
        f"{result['seeds']}; min / median / max"
    )
    print(f"{'scene':<12}" + "".join(f"  {label:>22}" for _, label, _ in shown))
    for scene, entry in result["scenes"].items():
        cells = []
        for key, _, fmt in shown:
            f = entry["figures"][key]
            cells.append(
                "-"
                if f["median"] is None
                else "/".join(fmt.format(f[q]) for q in ("min", "median", "max"))
            )
        print(f"{scene:<12}" + "".join(f"  {c:>22}" for c in cells))
    print("targets met on every scene's worst seed:", result["targets_met"])


def _setting(text: str) -> tuple[str, object]:
    """``FIELD=VALUE`` of ``--set``: the dotted field and its JSON value (a bare word: a string)."""
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise SystemExit(f"--set takes FIELD=VALUE, actual value: {text!r}")
    try:
        return name, json.loads(value)
    except json.JSONDecodeError:
        return name, value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--ticks", type=int, default=3000, help="frames for the speed figures")
    parser.add_argument("--seconds", type=float, default=600.0, help="accuracy runs, s")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--figures", type=Path, default=None, help="write PNGs here")
    parser.add_argument("--suite-seconds", type=float, default=300.0, help="suite runs, s")
    parser.add_argument(
        "--suite-seeds",
        type=int,
        default=None,
        help="seeds per built-in suite scene (dev: 0..N-1, default 3; test: the first N of "
        "100-109, default 10; test's random(100..129) run seed 100)",
    )
    parser.add_argument(
        "--split",
        choices=("dev", "test"),
        default="test",
        help="test: seeds 100-109 of every built-in scene and random(100..129), never tuned on; "
        "dev: the suite's scenes on seeds 0..N-1, tuned on",
    )
    parser.add_argument("--workers", type=int, default=None, help="suite processes")
    parser.add_argument("--scenes", nargs="*", default=None, help="suite scenes (default all)")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="the suite's runs with one PerceptionConfig field changed (dotted, a JSON value): "
        "--set snapshots.beam.on=true --set motion.scans=0; repeatable (the ablations)",
    )
    parser.add_argument("--executor", default="process", help="suite trials on: process or ray")
    parser.add_argument("--address", default=None, help="a Ray cluster for --executor ray")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--no-suite", action="store_true", help="skip the scene suite")
    group.add_argument("--only-suite", action="store_true", help="only the scene suite")
    args = parser.parse_args(argv)
    overrides = tuple(_setting(text) for text in args.set)
    out: dict[str, object] = {}
    suite_result = None
    if not args.no_suite:
        # before pinning: the suite's processes use every core this process may
        from ontogeny.executors import using

        with using(args.executor, args.address):
            suite_result = suite(
                args.suite_seconds,
                args.suite_seeds,
                args.workers,
                args.scenes,
                args.split,
                overrides,
            )
    _pin()
    if not args.only_suite:
        out.update(pipeline_speed(args.ticks, args.seed))
        out.update(closed_loop(args.ticks, args.seed))
        out.update(accuracy(args.seconds, args.seed))
        out.update(loop5(args.figures))
        out["includes_compilation"] = any(COMPILED)
    if suite_result is not None:
        out["suite"] = suite_result
    if args.json:
        print(json.dumps(out))
    else:
        width = max(map(len, out))
        for key, value in out.items():
            if key == "suite":
                continue
            text = f"{value:.4g}" if isinstance(value, float) else str(value)
            print(f"{key:<{width}}  {text}")
        if suite_result is not None:
            _print_suite(suite_result)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
