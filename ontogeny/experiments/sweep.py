"""The classification experiment under harder sensing: laser noise, odometry noise, fewer views.

Each *sensing* is the world's laser range noise (``LidarConfig.noise_sigma``, m) and its odometry
noise (``OdometryNoise``'s standard deviations times ``odometry_times``: its four alphas, which
are variances, times its square). Every kind is run on ``occasions`` occasions under each sensing
(``ontogeny.experiments.occasions``: a fresh world and map, the robot's own views and poses, no
pose scoring); the occasions' world seeds are the classification experiment's (``occasion_seed``
of the split), the same under every sensing, so the cells differ by their sensing alone. From each
occasion's kept views (at most 20) shapes are made from ``views`` of them, evenly spread over the
turn (``spread_views``; the most is all of them). Each cell (sensing x views) then gets the
classification experiment's figures on its matrix of d (``ontogeny.experiments.classify``):
accuracy at one and two examples per kind (stratified ``folds``-fold cross validation x
``seeds``, eta calibrated on each training fold alone), novelty (each kind held out in turn,
eta calibrated on the others) and the same- vs different-kind AUC.

By default the sensings vary one thing at a time from the simulator's (1 cm, x1): laser noise 2
and 3 cm, odometry x2; ``full`` takes every laser noise with every odometry factor.
"""

from __future__ import annotations

import math
import pickle
import time
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from grounding.shapes.shape import ShapeModel, consistent_shape
from grounding.shapes.shape_search import prepare
from kb.errors import OntogenyError, ShapeError
from kb.ontology import SituatedView
from ontogeny.executors import trial_pool
from ontogeny.experiments.classify import (
    _row,
    learning_curve,
    novelty,
    occasion_seed,
    same_vs_different,
)
from ontogeny.experiments.occasions import run_occasion
from sim.lidar import LidarConfig
from sim.objects import CATALOGUE
from sim.odometry import OdometryNoise

Progress = Callable[[str, int, int], None]
"""progress(stage, done, total)."""

LASER_NOISES = (0.01, 0.02, 0.03)
"""m: the laser range noises swept (the simulator's is 0.01)."""
ODOMETRY_TIMES = (1.0, 2.0)
"""The odometry noise's standard deviations, times the simulator's."""
VIEW_COUNTS = (5, 10, 20)
"""Views per shape swept (20: every view the inspection kept, at most 20)."""


class SweepError(OntogenyError, ValueError):
    """Raised when a sweep's settings break a rule (a noise below 0, too few views, ...)."""


@dataclass(frozen=True)
class Sensing:
    """How the world senses: laser range noise (m) and the odometry noise's factor."""

    laser_noise: float
    odometry_times: float

    def lidar(self) -> LidarConfig:
        return LidarConfig(noise_sigma=self.laser_noise)

    def odometry(self) -> OdometryNoise:
        """The simulator's odometry noise with its standard deviations times ``odometry_times``."""
        base, k2 = OdometryNoise(), self.odometry_times**2
        return OdometryNoise(base.alpha1 * k2, base.alpha2 * k2, base.alpha3 * k2, base.alpha4 * k2)


def sensings(full: bool = False) -> tuple[Sensing, ...]:
    """The sweep's sensings (module doc): one thing at a time, or every pair with ``full``."""
    if full:
        return tuple(Sensing(n, k) for k in ODOMETRY_TIMES for n in LASER_NOISES)
    base = Sensing(LASER_NOISES[0], ODOMETRY_TIMES[0])
    return (base, *(Sensing(n, 1.0) for n in LASER_NOISES[1:]), Sensing(LASER_NOISES[0], 2.0))


@dataclass(frozen=True)
class SweepConfig:
    """The sweep's size (module doc).

    Args:
        kinds: catalogue kinds (default: all).
        occasions: occasions per kind and sensing (at least ``folds``).
        folds: cross-validation folds.
        seeds: cross-validation seeds.
        seed: seeds the occasions' worlds (``occasion_seed``).
        split: ``dev`` or ``test``: which range of world seeds.
        workers: processes.
        sensings: the worlds' sensings.
        views: views per shape.
        max_seconds: simulated seconds an occasion may take at most.
    """

    kinds: tuple[str, ...] = field(default_factory=lambda: tuple(sorted(CATALOGUE)))
    occasions: int = 3
    folds: int = 3
    seeds: tuple[int, ...] = (0, 1, 2)
    seed: int = 0
    split: str = "dev"
    workers: int = 2
    sensings: tuple[Sensing, ...] = field(default_factory=sensings)
    views: tuple[int, ...] = VIEW_COUNTS
    max_seconds: float = 150.0

    def __post_init__(self) -> None:
        if self.occasions < self.folds or self.folds < 2:
            raise SweepError(
                f"occasions per kind must be at least the folds (>= 2) for stratified folds, "
                f"actual values: occasions {self.occasions}, folds {self.folds}"
            )
        if any(v < 2 for v in self.views):
            raise SweepError(f"a shape needs at least 2 views, actual value: {min(self.views)}")
        for s in self.sensings:
            if not (s.laser_noise >= 0 and s.odometry_times >= 0):
                raise SweepError(
                    f"noise must be >= 0, actual values: laser {s.laser_noise}, "
                    f"odometry x{s.odometry_times}"
                )
        if len(self.kinds) < 2:
            raise SweepError(f"a sweep needs at least 2 kinds, actual count: {len(self.kinds)}")


def spread_views(views: Sequence[SituatedView], n: int) -> tuple[SituatedView, ...]:
    """``n`` of the views, evenly spread over them in order (all when there are no more)."""
    views = tuple(views)
    if len(views) <= n:
        return views
    return tuple(views[int(i)] for i in np.round(np.linspace(0, len(views) - 1, n)))


def _occasion(
    args: tuple[str, int, int, float, Sensing, tuple[int, ...]],
) -> tuple[int, dict[int, ShapeModel | None], int]:
    """One occasion under one sensing: (sensing's index is the caller's), shapes by view count."""
    kind, index, seed, max_seconds, sensing, counts = args
    occasion = run_occasion(
        kind, index, seed, max_seconds=max_seconds, pose_seconds=0.0,
        lidar=sensing.lidar(), odometry=sensing.odometry(), keep_views=True,
    )  # fmt: skip
    shapes: dict[int, ShapeModel | None] = {}
    for n in counts:
        try:
            shape = consistent_shape(spread_views(occasion.kept, n)) if occasion.kept else None
        except ShapeError:
            shape = None
        shapes[n] = prepare(shape) if shape is not None else None  # for d, once
    return index, shapes, len(occasion.kept)


def _simulate(
    config: SweepConfig,
    jobs: list,
    cells: list[tuple[int, int]],
    per_sensing: int,
    progress: Progress | None,
) -> tuple[list[list[ShapeModel | None]], list[np.ndarray], list[int]]:
    """The occasions of every sensing and the matrix of d of every cell, over one pool."""
    shapes: list[dict[int, ShapeModel | None]] = [{} for _ in jobs]
    kept = [0] * len(jobs)
    with trial_pool(config.workers) as pool:
        for done, (job, (_, made, n)) in enumerate(
            zip(range(len(jobs)), pool.map(_occasion, jobs), strict=True), start=1
        ):
            shapes[job], kept[job] = made, n
            if progress:
                progress("occasions", done, len(jobs))
        cell_shapes = [
            [shapes[s * per_sensing + j][v] for j in range(per_sensing)] for s, v in cells
        ]
        rows = [(c, i) for c in range(len(cells)) for i in range(per_sensing - 1)]
        matrices = [np.zeros((per_sensing, per_sensing)) for _ in cells]
        rows_args = [(i, list(cell_shapes[c][i:])) for c, i in rows]
        for done, ((c, i), (_, row, _took)) in enumerate(
            zip(rows, pool.map(_row, rows_args, chunksize=4), strict=True), start=1
        ):
            matrices[c][i, i + 1 :] = row
            matrices[c][i + 1 :, i] = row
            if progress and (done % per_sensing == 0 or done == len(rows)):
                progress("distances", done, len(rows))
    for matrix, made in zip(matrices, cell_shapes, strict=True):
        for i, shape in enumerate(made):
            if shape is None:
                matrix[i, i] = math.inf
    return cell_shapes, matrices, kept


def run_sweep(
    config: SweepConfig,
    progress: Progress | None = None,
    cache: Path | None = None,
    calibration: Sequence[dict[str, float]] | None = None,
) -> dict[str, object]:
    """The whole sweep (module doc): its result, the ``--json`` keys. With ``cache``, the cells'
    shapes and distances are kept there (a pickle named for the settings) and read back on the
    next call with the same settings, so a rescoring need not simulate again.

    ``calibration``: per cell, in order, the eta and rho of the ratio rule (the dev sweep's
    cells' ``ratio_rule``); None: calibrated on this sweep's own cells (for dev)."""
    start = time.perf_counter()
    jobs = [
        (
            kind,
            k,
            occasion_seed(config.seed, i, k, config.split),
            config.max_seconds,
            s,
            config.views,
        )
        for s in config.sensings
        for i, kind in enumerate(config.kinds)
        for k in range(config.occasions)
    ]
    per_sensing = len(config.kinds) * config.occasions
    labels = [kind for kind in config.kinds for _ in range(config.occasions)]
    cells = [(s, v) for s in range(len(config.sensings)) for v in config.views]
    path = None
    if cache is not None:
        key = repr((config.kinds, config.occasions, config.seed, config.split, config.sensings,
                    config.views, config.max_seconds))  # fmt: skip
        path = cache / f"sweep-{config.split}-{zlib.crc32(key.encode()):08x}.pkl"
    if path is not None and path.is_file():
        cell_shapes, matrices, kept = pickle.loads(path.read_bytes())
    else:
        cell_shapes, matrices, kept = _simulate(config, jobs, cells, per_sensing, progress)
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(pickle.dumps((cell_shapes, matrices, kept)))
    out_cells = []
    for c, ((s, v), matrix, made) in enumerate(zip(cells, matrices, cell_shapes, strict=True)):
        out_cells.append(
            _cell(
                config,
                config.sensings[s],
                v,
                matrix,
                labels,
                made,
                kept[s * per_sensing :][:per_sensing],
                None if calibration is None else calibration[c],
            )
        )
    return {
        "split": config.split,
        "kinds": list(config.kinds),
        "occasions_per_kind": config.occasions,
        "occasions_note": "occasions per kind and cell (the classification experiment runs 5); "
        "the same world seeds under every sensing",
        "occasion_seeds": [j[2] for j in jobs[:per_sensing]],
        "folds": config.folds,
        "seeds": list(config.seeds),
        "views": list(config.views),
        "sensings": [
            {"laser_noise_m": s.laser_noise, "odometry_times": s.odometry_times}
            for s in config.sensings
        ],
        "cells": out_cells,
        "workers": config.workers,
        "wall_s": time.perf_counter() - start,
    }


def _cell(
    config: SweepConfig,
    sensing: Sensing,
    views: int,
    matrix: np.ndarray,
    labels: list[str],
    shapes: list[ShapeModel | None],
    kept: list[int],
    calibration: dict[str, float] | None = None,
) -> dict[str, object]:
    curve = learning_curve(matrix, labels, None, config.folds, config.seeds)
    share, _ = novelty(matrix, labels, None)
    made = [s for s in shapes if s is not None]
    auc = same_vs_different(matrix, labels)["auc"] if len(made) > 1 else math.nan
    ratio = _ratio_rule(config, matrix, labels, shapes, calibration) if len(made) > 1 else None
    return {
        "laser_noise_m": sensing.laser_noise,
        "odometry_times": sensing.odometry_times,
        "views": views,
        "views_used_median": float(np.median([min(views, k) for k in kept])),
        "accuracy_one_example": curve[0]["accuracy_mean"],
        "accuracy_one_example_sd": curve[0]["accuracy_sd"],
        "accuracy_two_examples": curve[1]["accuracy_mean"] if len(curve) > 1 else None,
        "novel_kind_new_concept_share": share,
        "same_vs_different_auc": auc,
        "shapes_missing": len(shapes) - len(made),
        "mu_median": float(np.median([s.mu for s in made])) if made else None,
        "curve": curve,
        "ratio_rule": ratio,
    }


def _ratio_rule(
    config: SweepConfig,
    matrix: np.ndarray,
    labels: list[str],
    shapes: list[ShapeModel | None],
    calibration: dict[str, float] | None,
) -> dict[str, object]:
    """The cell under the inconsistency-ratio rule (``ontogeny.experiments.near_neighbours``),
    eta and rho from ``calibration`` (the dev cell's) or calibrated on this cell."""
    from ontogeny.experiments.near_neighbours import (
        ETA_LOOSE_TIMES,
        RatioRule,
        calibrate_rho,
        ratio_matrix,
    )
    from ontogeny.experiments.near_neighbours import learning_curve as ratio_curve
    from ontogeny.experiments.near_neighbours import novelty as ratio_novelty

    ratios = ratio_matrix(matrix, shapes)
    if calibration is None:
        eta = float(same_vs_different(matrix, labels)["eta"])
        rho, source = calibrate_rho(matrix, ratios, labels), "this cell"
    else:
        eta, rho, source = calibration["eta"], calibration["rho"], "the dev cell"
    rule = RatioRule(ETA_LOOSE_TIMES * eta, rho)
    curve, _ = ratio_curve(matrix, ratios, labels, rule, config.folds, config.seeds)
    return {
        "eta": eta,
        "rho": rho,
        "calibrated_on": source,
        "accuracy_one_example": curve[0]["accuracy_mean"],
        "accuracy_two_examples": curve[1]["accuracy_mean"] if len(curve) > 1 else None,
        "novel_kind_new_concept_share": ratio_novelty(matrix, ratios, labels, rule)[0],
    }
