"""The scene suite: perception scored over many scenes and seeds, fanned out over processes.

Each (scene, seed) is one ``run_perception`` babbling run of ``seconds`` scored against the
simulator's truth (``ontogeny.experiments.perception``); per scene, each figure is summarised as
min / median / max over its seeds. ``SUITE_SCENES`` is the default set: every built-in scenario
(the default room's four, custom-kind, the hall, the corridor, the walking people, the
L-shaped room, the pillars) and four ``random(k)`` rooms.

Splits (``SPLITS``, ``split_trials``): ``dev`` is ``SUITE_SCENES`` on seeds 0, 1, 2 (where the
perception rules were tuned); ``test`` is every built-in scene on seeds 100-109 (``TEST_SEEDS``)
plus the rooms ``random(100)`` to ``random(129)`` (``TEST_RANDOM``), each on seed 100, never looked
at while tuning.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from concurrent.futures import as_completed
from dataclasses import dataclass
from typing import Any

from kb.errors import OntogenyError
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

SPLITS = ("dev", "test")
DEV_SEEDS: tuple[int, ...] = (0, 1, 2)
TEST_SEEDS: tuple[int, ...] = tuple(range(100, 110))
"""The test split's seeds of every built-in scene."""
TEST_RANDOM: tuple[str, ...] = tuple(f"random({k})" for k in range(100, 130))
"""The test split's random rooms, each on seed ``TEST_SEEDS[0]``."""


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
    """One run of the suite: a scene, a seed, how long, and settings changed from the defaults
    (``overrides``: ``("snapshots.beam.on", True)`` pairs, ``configured``)."""

    scene: str
    seed: int
    seconds: float
    overrides: tuple[tuple[str, Any], ...] = ()


def configured(overrides: Sequence[tuple[str, Any]]) -> Any:
    """The default ``PerceptionConfig`` with each dotted field (``"motion.scans"``,
    ``"snapshots.beam.on"``) set to its value: the suite's ablations.

    Raises:
        SuiteError: a field the configuration does not have.
    """
    from dataclasses import fields, replace

    from grounding.pipeline import PerceptionConfig

    def put(obj: Any, path: list[str], value: Any, whole: str) -> Any:
        names = {f.name for f in fields(obj)}
        if path[0] not in names:
            raise SuiteError(
                f"a setting is a field of PerceptionConfig, actual value: {whole!r} "
                f"({type(obj).__name__} has no {path[0]!r})"
            )
        if len(path) == 1:
            return replace(obj, **{path[0]: value})
        return replace(obj, **{path[0]: put(getattr(obj, path[0]), path[1:], value, whole)})

    config = PerceptionConfig()
    for name, value in overrides:
        config = put(config, name.split("."), value, name)
    return config


class SuiteError(OntogenyError, ValueError):
    """Raised when a suite is asked for a split, seed or scene it does not have."""


def split_trials(
    split: str, seeds: Sequence[int] | None = None, scenes: Sequence[str] | None = None
) -> list[Trial]:
    """The (scene, seed) runs of a split, ``seconds`` left 0 for the caller to set.

    ``seeds`` and ``scenes`` narrow the split (a documented subset): dev's seeds default to
    ``DEV_SEEDS``; test's built-in scenes to ``TEST_SEEDS``, its random rooms to one seed each.

    Raises:
        SuiteError: an unknown split, or a seed or scene outside the split.
    """
    if split not in SPLITS:
        raise SuiteError(f"a split is one of {', '.join(SPLITS)}, actual value: {split!r}")
    if split == "dev":
        chosen = tuple(scenes) if scenes else SUITE_SCENES
        return [Trial(scene, seed, 0.0) for scene in chosen for seed in (seeds or DEV_SEEDS)]
    bad = [s for s in (seeds or ()) if s not in TEST_SEEDS]
    if bad:
        raise SuiteError(
            f"the test split's seeds are {TEST_SEEDS[0]}-{TEST_SEEDS[-1]}, actual value: {bad[0]}"
        )
    allowed = (*SCENARIO_NAMES, *TEST_RANDOM)
    wrong = [s for s in (scenes or ()) if s not in allowed]
    if wrong:
        raise SuiteError(
            f"the test split's scenes are the built-in ones and random(100)-random(129), "
            f"actual value: {wrong[0]!r}"
        )
    chosen = tuple(scenes) if scenes else allowed
    trials = []
    for scene in chosen:
        own = (seeds or TEST_SEEDS) if scene in SCENARIO_NAMES else (seeds or TEST_SEEDS)[:1]
        trials += [Trial(scene, seed, 0.0) for seed in own]
    return trials


def run_trial(trial: Trial) -> dict[str, Any]:
    """One trial's figures (a process of the pool runs this)."""
    from ontogeny.experiments.perception import run_perception

    config = configured(trial.overrides) if trial.overrides else None
    run = run_perception(trial.scene, trial.seconds, seed=trial.seed, config=config)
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
    seeds: Sequence[int] = DEV_SEEDS,
    seconds: float = 300.0,
    workers: int | None = None,
    on_done: Callable[[int, int, dict[str, Any]], None] | None = None,
    *,
    runs: Sequence[Trial] | None = None,
    split: str = "dev",
    overrides: Sequence[tuple[str, Any]] = (),
) -> dict[str, Any]:
    """Run every (scene, seed) over a pool of processes and summarise each scene.

    Args:
        scenes: scenario names.
        seeds: the seeds each scene runs with (the world's and the babbler's).
        seconds: simulated seconds per run.
        workers: processes (default: the CPUs this process may use).
        on_done: called as each trial finishes with (done, total, its figures): progress.
        runs: the (scene, seed) runs instead of ``scenes`` x ``seeds`` (``split_trials``).
        split: the split the runs belong to, as the result names it.
        overrides: settings changed in every run (``configured``), as the result names them.

    Returns:
        ``{"split", "seconds", "seeds", "scenes": {scene: {"seeds", "runs": [...], "figures":
        {figure: {"min", "median", "max"}}, "targets": {figure: met or None}}}, "targets_met":
        {...}}``; ``seeds`` every seed run, each scene's its own.
    """
    extra = tuple((str(k), v) for k, v in overrides)
    if extra:
        configured(extra)  # a wrong name fails here, before any process starts
    trials = (
        [Trial(t.scene, t.seed, seconds, extra) for t in runs]
        if runs is not None
        else [Trial(scene, seed, seconds, extra) for scene in scenes for seed in seeds]
    )
    scenes = list(dict.fromkeys(t.scene for t in trials))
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
    out: dict[str, Any] = {
        "split": split,
        "seconds": seconds,
        "seeds": sorted({t.seed for t in trials}),
        "overrides": {k: v for k, v in extra},
        "scenes": {},
    }
    met: dict[str, bool | None] = {}
    for scene in scenes:
        runs = sorted((r for r in results if r["scene"] == scene), key=lambda r: r["seed"])
        figures = {f: summarise([r.get(f) for r in runs]) for f in FIGURES}
        targets = {f: _meets(figures[f], rule) for f, rule in TARGETS.items()}
        out["scenes"][scene] = {
            "seeds": [r["seed"] for r in runs],
            "runs": [{k: r[k] for k in ("seed", "ticks", *FIGURES)} for r in runs],
            "figures": figures,
            "targets": targets,
        }
        for f, ok in targets.items():
            if ok is not None:
                met[f] = ok if met.get(f) is None else bool(met[f] and ok)
    out["targets_met"] = met
    return out
