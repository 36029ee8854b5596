"""``ontogeny perceive``: babble the robot, run the perception pipeline, summarise and draw it.

On a scenario the robot is driven by motor babbling (``grounding.actions.babbling.Babbler``) and the
run is scored against the simulator's truth (``ontogeny.experiments.perception``); on a recorded
text log (``--log``, with ``--fov`` and ``--range-max`` for what the format does not say) or a ROS
bag (``--bag``, ``--scan-topic``, ``--odom-topic``, ``--laser-mount``) the same pipeline runs over
its frames, with any laser layout, and nothing is scored. Pictures: the
map with its ever-clear cells and the paths, and one tick drawn like the paper's Figure 1 (the
tick with the largest tracked snapshot).
"""

from __future__ import annotations

import json
import math
import re
import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import numpy as np
import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from ontogeny.options import (
    BagOption,
    FootprintOption,
    FovOption,
    LaserMountOption,
    LogOption,
    OdomTopicOption,
    OutOption,
    RangeMaxOption,
    ScanTopicOption,
    ScenarioOption,
    SeedOption,
    check_seconds,
    check_seed,
    out_dir,
)
from ontogeny.recording import Recording, recording_of

if TYPE_CHECKING:
    from grounding.scan import ScanSpec


def _stem(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", text).strip("-") or "run"


def _spread(values: list[float]) -> dict[str, float] | None:
    if not values:
        return None
    a = np.asarray(values)
    return {"min": float(a.min()), "median": float(np.median(a)), "max": float(a.max())}


def laser_summary(spec: ScanSpec) -> dict[str, float | int]:
    """A laser layout as the summaries give it (ROS's fields, and the field of view)."""
    return {
        "n_beams": spec.n_beams,
        "angle_min": spec.angle_min,
        "angle_increment": spec.angle_increment,
        "range_min": spec.range_min,
        "range_max": spec.range_max,
        "fov_deg": math.degrees(spec.angle_max - spec.angle_min),
    }


def perceive_run(
    scenario: str = "recycle-bin",
    seconds: float | None = None,
    seed: int = 0,
    log: Path | None = None,
    out: Path = Path("out"),
    progress: bool = True,
    recording: Recording | None = None,
) -> dict[str, Any]:
    """Run perception as the command does; write the pictures; return the summary (JSON-ready).

    ``recording`` (a log or a ROS bag, with its layout) replaces the simulator; ``log`` is
    short for ``Recording(log)``. The pipeline's numba kernels are warmed up first for the
    run's laser (``grounding.jit``), so the speed figures leave compilation out; the summary's
    ``includes_compilation`` says whether the run still loaded or compiled any.
    """
    from grounding.jit import loaded_kernels, warm_up
    from grounding.scan import ScanSpec
    from ontogeny.experience import Experience
    from ontogeny.experiments.perception import run_perception
    from ontogeny.pictures.perception import save_frame, save_map

    check_seconds(seconds)
    check_seed(seed)
    out_dir(out)
    if recording is None and log is not None:
        recording = Recording(Path(log))
    experience = Experience.of(scenario, seed=seed, recording=recording)
    total = experience.ticks(seconds) - 1
    spec = experience.perception.config.scan or ScanSpec.of(experience.first.scan)
    warm_up(spec)
    kernels = loaded_kernels()

    angles: list[float] = []
    dists: list[float] = []
    best: dict[str, Any] = {"size": -1, "percepts": None}
    console = Console(stderr=True)
    bar = Progress(
        TextColumn("perceiving"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} scans"),
        TimeRemainingColumn(),
        console=console,
        transient=True,
        disable=not progress,
    )

    def on_tick(k: int, percepts: Any, truth: Any) -> None:
        for p in percepts.percepts:
            if p.name == "angle":
                angles.append(float(p.value))
            elif p.name == "dist":
                dists.append(float(p.value))
        size = max((len(s.support) for s in percepts.snapshots if s.tracker is not None), default=0)
        if size >= best["size"] and size > 0 or best["percepts"] is None:
            best.update(size=size, percepts=percepts)
        if k % 50 == 0:
            bar.update(task, completed=k)

    with bar:
        task = bar.add_task("perceive", total=total)
        cpu = time.process_time()
        run = run_perception(
            seconds=seconds,
            on_tick=on_tick,
            measure_consistency=recording is not None,
            experience=experience,
        )
        cpu = time.process_time() - cpu
        bar.update(task, completed=total)
    includes_compilation = loaded_kernels() > kernels

    perception = run.perception
    stem = _stem(Path(run.source).stem if recording is not None else run.source)
    out.mkdir(parents=True, exist_ok=True)
    map_png = save_map(
        out / f"perceive-{stem}-map.png",
        perception.grid,
        run.estimated,
        run.true if run.score is not None else None,
        title=f"perceive {run.source}",
    )
    frame = best["percepts"] or run.last
    frame_png = save_frame(
        out / f"perceive-{stem}-frame.png",
        frame,
        perception.bearings,
        float(perception.last_range_max),
        perception.grid,
        title=f"perceive {run.source}: t = {frame.t:g} s (like the paper's Figure 1)",
    )

    trackers = run.trackers
    reasons: dict[str, int] = {}
    for t in trackers:
        reasons[str(t.end_reason)] = reasons.get(str(t.end_reason), 0) + 1
    stage_s = sum(perception.timings.values())
    summary: dict[str, Any] = {
        "source": run.source,
        "seed": seed if recording is None else None,
        "laser": laser_summary(perception.spec or spec),
        "scans": run.ticks,
        "simulated_s": round(float(run.last.t), 6),
        "wall_s": run.seconds_wall,
        # The kernels were warmed up before the run, and the timings leave out its first frame.
        "pipeline_scans_per_s": perception.timed / stage_s if stage_s > 0 else None,
        # The same stages per CPU second of the pipeline's thread (other processes on the
        # machine do not slow it).
        "pipeline_cpu_scans_per_s": (
            perception.timed / perception.cpu_seconds if perception.cpu_seconds > 0 else None
        ),
        "includes_compilation": includes_compilation,
        # The whole run's loop (body, pipeline, scoring or consistency, progress) per CPU
        # second of this process: unlike the wall-clock figures, other processes on the
        # machine do not slow it.
        "run_cpu_scans_per_s": run.ticks / cpu if cpu > 0 else None,
        "stage_us_per_scan": {
            k: 1e6 * v / perception.timed for k, v in perception.timings.items() if perception.timed
        },
        "trackers": len(trackers),
        "trackers_by_end_reason": reasons,
        "tracker_lifetime_s": _spread([float(t.ended - t.started) for t in trackers]),
        "angle_range": _spread(angles),
        "dist_range_m": _spread(dists),
        "dynamic_share": run.dynamic_share,
        "map_consistency": run.consistency,
        # What predicted each pose: the odometry, or (a recording without any) the last
        # matched motion, scan matching alone.
        "motion_prior": perception.config.motion_prior,
        # A log's map frame is its first odometry pose, so the two share a frame.
        "odometry_vs_estimate_final_m": (
            float(math.dist(run.odometry[-1, :2], run.estimated[-1, :2]))
            if recording is not None and perception.config.motion_prior == "odometry"
            else None
        ),
        # The map's size, and whether it rolled: past GridConfig.max_cells it keeps a square
        # window around the robot and drops what lies beyond.
        "map_cells": int(perception.grid.log_odds.size),
        "map_rolls": int(perception.grid.rolls),
        "map_dropped_cells": int(perception.grid.dropped_cells),
        "self_masked_beams": (
            int(perception.self_mask.masked.sum()) if perception.self_mask is not None else 0
        ),
        "pictures": [str(map_png), str(frame_png)],
    }
    contents = getattr(experience.body, "contents", None)  # a bag's: where each part came from
    if contents is not None:
        summary["bag"] = {
            "scan_topic": contents.scan_topic,
            "odometry": contents.odometry,
            "laser_mount": list(contents.mount),
            "laser_mount_source": contents.mount_source,
            "scans_dropped": contents.dropped,
        }
    if run.score is not None:
        summary.update(run.score.as_dict())
    return summary


def print_summary(summary: dict[str, Any], console: Console | None = None) -> None:
    """Print the summary of ``perceive_run`` as a table (on ``console``, default stdout)."""
    console = console or Console()
    table = Table(title=f"ontogeny perceive: {summary['source']}", show_header=False)

    def spread(d: dict[str, float] | None, unit: str, fmt: str = ".2f") -> str:
        if d is None:
            return "none"
        return f"{d['min']:{fmt}} .. {d['max']:{fmt}} {unit} (median {d['median']:{fmt}})"

    table.add_row("scans", f"{summary['scans']} ({summary['simulated_s']:g} s)")
    laser = summary["laser"]
    table.add_row(
        "laser",
        f"{laser['n_beams']} beams over {laser['fov_deg']:g} degrees, "
        f"{laser['range_min']:g} to {laser['range_max']:g} m",
    )
    if "bag" in summary:
        bag = summary["bag"]
        table.add_row(
            "bag",
            f"scans {bag['scan_topic']}, odometry {bag['odometry']}, laser mount "
            f"{tuple(round(v, 4) for v in bag['laser_mount'])} ({bag['laser_mount_source']})"
            + (
                f", {bag['scans_dropped']} scans outside the odometry"
                if bag["scans_dropped"]
                else ""
            ),
        )
    if summary.get("motion_prior") == "constant-velocity":
        table.add_row(
            "pose", "no odometry: scan matching alone, each pose predicted by the last motion"
        )
    if summary.get("map_rolls"):
        nx = math.isqrt(summary["map_cells"])
        table.add_row(
            "map",
            f"rolled {summary['map_rolls']} times: it keeps the window of about {nx} x {nx} "
            f"cells around the robot (max_cells); {summary['map_dropped_cells']:,} known cells "
            "beyond it were dropped",
        )
    if summary.get("self_masked_beams"):
        table.add_row("self-masked", f"{summary['self_masked_beams']} beams see the robot's body")
    rate = summary["pipeline_scans_per_s"]
    table.add_row(
        "pipeline",
        (f"{rate:,.0f} scans/s" if rate else "-")
        + (
            f" ({summary['pipeline_cpu_scans_per_s']:,.0f} per CPU second)"
            if summary["pipeline_cpu_scans_per_s"]
            else ""
        )
        + (" (includes numba compilation)" if summary["includes_compilation"] else ""),
    )
    stages = ", ".join(f"{k} {v:.0f}" for k, v in summary["stage_us_per_scan"].items())
    table.add_row("stages (us/scan)", stages)
    reasons = ", ".join(f"{k} {v}" for k, v in summary["trackers_by_end_reason"].items())
    table.add_row("trackers", f"{summary['trackers']}" + (f" ({reasons})" if reasons else ""))
    table.add_row("lifetimes", spread(summary["tracker_lifetime_s"], "s", ".1f"))
    table.add_row("angle percepts", spread(summary["angle_range"], "(90 = ahead)", ".1f"))
    table.add_row("dist percepts", spread(summary["dist_range_m"], "m"))
    table.add_row("dynamic readings", f"{100 * summary['dynamic_share']:.2f} %")
    if "loc_err_median_m" in summary:
        table.add_row(
            "localization error",
            f"median {100 * summary['loc_err_median_m']:.1f} cm, max "
            f"{100 * summary['loc_err_max_m']:.1f} cm; heading median "
            f"{summary['head_err_median_deg']:.2f} deg, max {summary['head_err_max_deg']:.2f} deg",
        )

        def share(key: str) -> str:
            v = summary.get(key)
            return "-" if v is None else f"{100 * v:.1f} %"

        table.add_row(
            "detection",
            f"recall {share('detection_recall')} over {summary['detection_pairs']} "
            f"(object, tick) pairs; {summary['placements']} placements, latency max "
            f"{summary['placement_latency_max_ticks']} ticks",
        )
        table.add_row(
            "identity",
            f"{summary['id_switches']} id switches, {summary['spurious_trackers']} spurious trackers",
        )
        table.add_row(
            "percepts",
            f"angle within 1 deg {share('angle_within_1deg_share')}, "
            f"dist within 2 cm {share('dist_within_2cm_share')}",
        )
    elif summary.get("odometry_vs_estimate_final_m") is not None:
        if summary.get("map_consistency") is not None:
            table.add_row(
                "map consistency",
                f"{100 * summary['map_consistency']:.2f} % of static readings within one cell of "
                "the map's occupied cells",
            )
        table.add_row(
            "estimate vs odometry",
            f"{summary['odometry_vs_estimate_final_m']:.2f} m apart at the end",
        )
    table.add_row("pictures", "\n".join(summary["pictures"]))
    console.print(table)


def register(app: typer.Typer) -> None:
    """Add ``perceive`` to ``app``."""

    @app.command()
    def perceive(
        scenario: ScenarioOption = "recycle-bin",
        seconds: Annotated[
            float | None,
            typer.Option(help="Simulated time, s (default 60; a log: the whole log)."),
        ] = None,
        seed: SeedOption = 0,
        log: LogOption = None,
        bag: BagOption = None,
        fov: FovOption = None,
        range_max: RangeMaxOption = None,
        scan_topic: ScanTopicOption = None,
        odom_topic: OdomTopicOption = None,
        laser_mount: LaserMountOption = None,
        footprint: FootprintOption = None,
        out: OutOption = Path("out"),
        as_json: Annotated[
            bool, typer.Option("--json", help="Print the summary as one JSON object.")
        ] = False,
    ) -> None:
        """Babble, map, localize and track; a summary and PNGs.

        The same pipeline replays a recorded log (--log) or a ROS bag (--bag).
        """
        recording = recording_of(
            log,
            bag,
            fov=fov,
            range_max=range_max,
            scan_topic=scan_topic,
            odom_topic=odom_topic,
            laser_mount=laser_mount,
            footprint=footprint,
        )
        summary = perceive_run(
            scenario, seconds, seed, None, out, progress=not as_json, recording=recording
        )
        if as_json:
            typer.echo(json.dumps(summary))
        else:
            print_summary(summary)
