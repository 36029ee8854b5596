"""The scene suite: perception scored over many scenes and seeds, fanned out over processes.

Each (scene, seed) is one ``run_perception`` babbling run of ``seconds`` scored against the
simulator's truth (``ontogeny.experiments.perception``); per scene, each figure is summarised as
min / median / max over its seeds. ``SUITE_SCENES`` is the default set: every built-in scenario
(the default room's four, custom-kind, the hall, the corridor, the walking people, the
L-shaped room, the pillars) and four ``random(k)`` rooms.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from concurrent.futures import as_completed
from dataclasses import dataclass
from typing import Any

from ontogeny.executors import trial_pool
from sim.scenario import SCENARIO_NAMES

SUITE_SCENES: tuple[str, ...] = (
    *SCENARIO_NAMES,
    "random(1)",
    "random(2)",
    "random(3)",
    "random(4)",
)
"""The suite's scenes, by ``sim.scenario.load_scenario`` name: every built-in one and four random ones."""

FIGURES: tuple[str, ...] = (
    "detection_recall",
    "detection_pairs",
    "detection_recall_on_seen_floor",
    "unseen_floor_pairs",
    "placed_recall",
    "moved_recall",
    "moved_pairs",
    "spurious_trackers",
    "spurious_trackers_per_10k_scans",
    "duplicate_trackers",
    "id_switches",
    "placement_latency_max_ticks",
    "reid_after_occlusion_share",
    "reid_after_return_share",
    "match_recall",
    "match_precision",
    "people_recall",
    "people_precision",
    "angle_vs_beams_within_1deg_share",
    "bearing_err_median_deg",
    "bearing_err_p95_deg",
    "dist_within_2cm_share",
    "loc_err_median_m",
    "loc_err_max_m",
    "head_err_max_deg",
)
"""The figures each scene reports (``PerceptionScore`` fields)."""

TARGETS: dict[str, tuple[str, float]] = {
    "detection_recall": (">=", 0.99),
    "detection_recall_on_seen_floor": (">=", 0.99),
    "spurious_trackers_per_10k_scans": ("<", 1.0),
    "loc_err_max_m": ("<", 0.10),
    "people_recall": (">=", 0.90),
    "people_precision": (">=", 0.90),
}
"""Issue 12's targets: the figure, and the bound its worst seed must meet."""


@dataclass(frozen=True)
class Trial:
    """One run of the suite: a scene, a seed, how long."""

    scene: str
    seed: int
    seconds: float


def run_trial(trial: Trial) -> dict[str, Any]:
    """One trial's figures (a process of the pool runs this)."""
    from ontogeny.experiments.perception import run_perception

    run = run_perception(trial.scene, trial.seconds, seed=trial.seed)
    assert run.score is not None
    return {"scene": trial.scene, "seed": trial.seed, **run.score.as_dict()}


def summarise(values: Sequence[float | int | None]) -> dict[str, float | None]:
    """min / median / max of the values that were measured (None: nothing to measure)."""
    measured = sorted(float(v) for v in values if v is not None and math.isfinite(float(v)))
    if not measured:
        return {"min": None, "median": None, "max": None}
    mid = len(measured) // 2
    median = measured[mid] if len(measured) % 2 else 0.5 * (measured[mid - 1] + measured[mid])
    return {"min": measured[0], "median": median, "max": measured[-1]}


def _meets(summary: dict[str, float | None], rule: tuple[str, float]) -> bool | None:
    op, bound = rule
    worst = summary["min"] if op == ">=" else summary["max"]
    if worst is None:
        return None
    return worst >= bound if op == ">=" else worst < bound


def run_suite(
    scenes: Sequence[str] = SUITE_SCENES,
    seeds: Sequence[int] = (0, 1, 2),
    seconds: float = 300.0,
    workers: int | None = None,
    on_done: Callable[[int, int, dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Run every (scene, seed) over a pool of processes and summarise each scene.

    Args:
        scenes: scenario names.
        seeds: the seeds each scene runs with (the world's and the babbler's).
        seconds: simulated seconds per run.
        workers: processes (default: the CPUs this process may use).
        on_done: called as each trial finishes with (done, total, its figures): progress.

    Returns:
        ``{"seconds", "seeds", "scenes": {scene: {"runs": [...], "figures": {figure:
        {"min", "median", "max"}}, "targets": {figure: met or None}}}, "targets_met": {...}}``.
    """
    trials = [Trial(scene, seed, seconds) for scene in scenes for seed in seeds]
    if workers is None:
        workers = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
    results: list[dict[str, Any]] = []
    if workers <= 1:
        for trial in trials:
            results.append(run_trial(trial))
            if on_done is not None:
                on_done(len(results), len(trials), results[-1])
    else:
        with trial_pool(workers) as pool:
            futures = [pool.submit(run_trial, trial) for trial in trials]
            for future in as_completed(futures):
                results.append(future.result())
                if on_done is not None:
                    on_done(len(results), len(trials), results[-1])
    out: dict[str, Any] = {"seconds": seconds, "seeds": list(seeds), "scenes": {}}
    met: dict[str, bool | None] = {}
    for scene in scenes:
        runs = sorted((r for r in results if r["scene"] == scene), key=lambda r: r["seed"])
        figures = {f: summarise([r.get(f) for r in runs]) for f in FIGURES}
        targets = {f: _meets(figures[f], rule) for f, rule in TARGETS.items()}
        out["scenes"][scene] = {
            "runs": [{k: r[k] for k in ("seed", "ticks", *FIGURES)} for r in runs],
            "figures": figures,
            "targets": targets,
        }
        for f, ok in targets.items():
            if ok is not None:
                met[f] = ok if met.get(f) is None else bool(met[f] and ok)
    out["targets_met"] = met
    return out
