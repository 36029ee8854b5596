"""The classification experiment (Figure 6): shape concepts against the experimenter's kinds.

Every kind of the catalogue on ``occasions`` occasions (``ontogeny.experiments.occasions``: a fresh
world and map each, the shape from the robot's own views). Then, on the matrix of shape
distances d (Eq 13):

- ``same_vs_different_auc``: the ROC of -d for pairs of one kind against pairs of two kinds;
  ``eta`` is calibrated on it over every occasion (the threshold of largest TPR - FPR, Youden's
  J: it is the threshold ``--db`` stores concepts with and the distances picture marks, never
  the one a score is measured with) and the paper's 0.02 is reported beside, with its rates;
- the curve: instance-based learning as the paper does, 5-fold stratified cross validation
  (``sklearn.model_selection.StratifiedKFold``) for each seed: eta is calibrated on the training
  folds alone (``calibrate_eta``: the same rule on the training occasions' pairs; the test fold's
  distances are never read for it, ``eta_by_fold``), then from the training folds take k
  occasions per kind (k = 1 .. the least per kind), present them in a seeded random order to the
  concept learner (Eq 10, ``grounding.shapes.concepts``), label each concept with its defining example's
  kind, and classify each test shape by its nearest concept's label;
- novelty: for each kind, concepts are formed from all the other kinds' shapes, with eta
  calibrated on those kinds' pairs alone; the share of its shapes farther than eta from every
  prototype (they would start new concepts) is ``novel_kind_new_concept_share``.

Splits (``SPLITS``): ``dev`` occasions have the world seeds ``occasion_seed`` gives (the ones the
shape rules were tuned on); ``test`` occasions the same plus ``TEST_OCCASION_BASE``, a range no dev
occasion reaches.

Trials (occasions, rows of the distance matrix) run over processes.
"""

from __future__ import annotations

import math
import os
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from grounding.shapes.concepts import ETA_PAPER, ConceptLearner
from grounding.shapes.shape import ShapeModel
from grounding.shapes.shape_search import prepare, shape_distance
from kb.store import KnowledgeBase
from ontogeny.executors import trial_pool
from ontogeny.experiments.folds import curve_of, cv_folds
from ontogeny.experiments.kinds_file import kind_spec
from ontogeny.experiments.occasions import Occasion, run_occasion
from sim.objects import CATALOGUE, ObjectKind

Progress = Callable[[str, int, int], None]
"""progress(stage, done, total)."""
SPLITS = ("dev", "test")
TEST_OCCASION_BASE = 1 << 40
"""Added to a test occasion's world seed: dev's seeds (``occasion_seed`` of seeds below 2**20)
stay below it."""


@dataclass(frozen=True)
class ClassifyConfig:
    """The experiment's size.

    Args:
        kinds: the catalogue kinds (default: all).
        occasions: occasions per kind.
        folds: cross-validation folds.
        seeds: cross-validation seeds (fold assignment and training order).
        seed: seeds the occasions' worlds.
        workers: processes.
        max_seconds: simulated seconds an occasion may take at most.
        own_kinds: kinds of the researcher's own (a scenario or kinds file's), by which the
            names in ``kinds`` that are not the catalogue's are found.
    """

    kinds: tuple[str, ...] = field(default_factory=lambda: tuple(sorted(CATALOGUE)))
    occasions: int = 5
    folds: int = 5
    seeds: tuple[int, ...] = (0, 1, 2)
    seed: int = 0
    workers: int = 2
    max_seconds: float = 150.0
    own_kinds: tuple[ObjectKind, ...] = ()

    def spec(self, kind: str) -> ObjectKind:
        """The kind itself: the researcher's own of that name, else the catalogue's."""
        return kind_spec(kind, {k.name: k for k in self.own_kinds})

    split: str = "dev"
    """``dev`` or ``test``: which range the occasions' world seeds come from (module doc)."""


def occasion_seed(seed: int, kind_index: int, occasion: int, split: str = "dev") -> int:
    """The world seed of one occasion (the test split's from a range of its own)."""
    base = TEST_OCCASION_BASE if split == "test" else 0
    return base + seed * 1_000_003 + kind_index * 1_000 + occasion


def occasion_jobs(config: ClassifyConfig) -> list[tuple[str, int, int, float]]:
    """(kind, occasion, world seed, max seconds) of every occasion, in a fixed order."""
    return [
        (kind, k, occasion_seed(config.seed, i, k, config.split), config.max_seconds)
        for i, kind in enumerate(config.kinds)
        for k in range(config.occasions)
    ]


def _occasion(args: tuple[str, int, int, float, ObjectKind | None]) -> Occasion:
    kind, occasion, seed, max_seconds, spec = args
    result = run_occasion(kind, occasion, seed, max_seconds=max_seconds, spec=spec)
    if result.shape is not None:  # prepared for d in the worker, in parallel
        prepare(result.shape)
    return result


FAR_FLOOR = 1e-4
"""m^2: d is computed exactly up to at least this (6 times the eta calibrated on the catalogue,
1.6e-5); a pair surely farther gets a bound above it (``shape_distance``'s ``beyond``)."""
FAR_TIMES_MU = 10.0
"""... and up to this many times the larger of the two shapes' own inconsistency mu (noisier
sensing, larger d of one kind: the exact range follows)."""


def far_cutoff(a: ShapeModel, b: ShapeModel) -> float:
    """The d above which the pair needs no exact value: far beyond any concept's threshold."""
    return max(FAR_FLOOR, FAR_TIMES_MU * max(a.mu, b.mu))


def _row(args: tuple[int, list[ShapeModel | None]]) -> tuple[int, list[float], list[float]]:
    i, shapes = args
    me = shapes[0]
    distances, times = [], []
    for other in shapes[1:]:
        if me is None or other is None:
            distances.append(math.inf)
            continue
        start = time.perf_counter()
        distances.append(
            shape_distance(me, other, beyond=far_cutoff(me, other), thorough=True).distance
        )
        times.append(time.perf_counter() - start)
    return i, distances, times


def run_occasions(config: ClassifyConfig, progress: Progress | None = None) -> list[Occasion]:
    """Every occasion of every kind, over ``config.workers`` processes, in a fixed order."""
    jobs = [(*job, config.spec(job[0])) for job in occasion_jobs(config)]
    out: list[Occasion] = []
    with trial_pool(config.workers) as pool:
        for done, result in enumerate(pool.map(_occasion, jobs), start=1):
            out.append(result)
            if progress:
                progress(f"occasion {result.kind} #{result.occasion}", done, len(jobs))
    return out


def distance_matrix(
    shapes: Sequence[ShapeModel | None], workers: int = 2, progress: Progress | None = None
) -> tuple[np.ndarray, list[float]]:
    """d between every pair (computed once per pair: mu of a union is unchanged by moving the
    whole union, so d(A, B) = d(B, A)); inf where a shape is missing. Also each d's seconds."""
    n = len(shapes)
    matrix = np.zeros((n, n))
    times: list[float] = []
    for shape in shapes:  # once per shape here, not once per pair in the workers
        if shape is not None:
            prepare(shape)
    jobs = [(i, list(shapes[i:])) for i in range(n - 1)]
    with trial_pool(workers) as pool:
        for done, (i, row, took) in enumerate(pool.map(_row, jobs), start=1):
            matrix[i, i + 1 :] = row
            matrix[i + 1 :, i] = row
            times += took
            if progress:
                progress("distances", done, len(jobs))
    for i, shape in enumerate(shapes):
        if shape is None:
            matrix[i, i] = math.inf
    return matrix, times


def same_vs_different(matrix: np.ndarray, labels: Sequence[str]) -> dict[str, object]:
    """The ROC of same-kind against different-kind pairs, its AUC, eta by Youden's J, and the
    rates the paper's eta gives. Pairs with an occasion that made no shape are left out (those
    occasions are counted as misclassified in the curve, and listed as ``shapes_missing``)."""
    from sklearn.metrics import roc_auc_score, roc_curve

    n = len(labels)
    same, dist = [], []
    made = [bool(np.isfinite(matrix[i, i])) for i in range(n)]  # occasions that made a shape
    for i in range(n):
        for j in range(i + 1, n):
            if not (made[i] and made[j]):
                continue
            same.append(labels[i] == labels[j])
            dist.append(matrix[i, j])
    same_arr = np.array(same)
    d = np.array(dist)
    finite = np.where(np.isfinite(d), d, 1e9)
    auc = float(roc_auc_score(same_arr, -finite))
    fpr, tpr, thresholds = roc_curve(same_arr, -finite)
    best = int(np.argmax(tpr - fpr))
    eta = float(-thresholds[best])
    # The largest d a same pair has at that rate, halfway to the next different pair above it.
    above = finite[~same_arr & (finite > eta)]
    if above.size:
        eta = float(math.sqrt(eta * above.min())) if eta > 0 else float(above.min() / 2)

    def rates(threshold: float) -> dict[str, float]:
        return {
            "same_within": float(np.mean(finite[same_arr] <= threshold)),
            "different_within": float(np.mean(finite[~same_arr] <= threshold)),
        }

    return {
        "auc": auc,
        "eta": eta,
        "at_eta": rates(eta),
        "at_paper_eta": rates(ETA_PAPER),
        "same_median": float(np.median(finite[same_arr])) if same_arr.any() else math.nan,
        "different_median": float(np.median(finite[~same_arr])),
        "same": finite[same_arr].tolist(),
        "different": finite[~same_arr].tolist(),
    }


def calibrate_eta(matrix: np.ndarray, labels: Sequence[str], among: Sequence[int]) -> float:
    """eta calibrated on the occasions ``among`` alone (``same_vs_different`` on their pairs);
    no other occasion's distance is read. With no two of one kind among them (one example per
    kind), half the least distance between two of them that made shapes: the loosest eta that
    still keeps them apart."""
    idx = np.asarray(among, dtype=np.int64)
    sub = matrix[np.ix_(idx, idx)]
    names = [labels[i] for i in idx.tolist()]
    made = [i for i in range(len(idx)) if np.isfinite(sub[i, i])]
    kinds = [names[i] for i in made]
    if len(set(kinds)) < len(kinds) and len(set(kinds)) > 1:
        return float(same_vs_different(sub, names)["eta"])
    apart = [sub[i, j] for i in made for j in made if i < j and np.isfinite(sub[i, j])]
    return float(min(apart) / 2) if apart else ETA_PAPER


def _classify(
    matrix: np.ndarray,
    labels: Sequence[str],
    train: Sequence[int],
    test: Sequence[int],
    eta: float,
    mistakes: list[tuple[str, str]] | None = None,
) -> float:
    learner = ConceptLearner(eta, lambda i, j: float(matrix[i, j]))
    for index in train:
        learner.add(index)
    hits = 0
    for index in test:
        k, d = learner.nearest(index)
        said = labels[learner.concepts[k].prototype] if k >= 0 and math.isfinite(d) else "none"
        hits += said == labels[index]
        if mistakes is not None and said != labels[index]:
            mistakes.append((labels[index], said))
    return hits / len(test)


def confusions(
    matrix: np.ndarray,
    labels: Sequence[str],
    eta: float | None,
    folds: int,
    seeds: Sequence[int],
) -> dict[str, int]:
    """The mistakes at one training example per kind, over seeds x folds: "true -> said": count
    (``eta`` None: calibrated on each training fold alone)."""
    from collections import Counter

    from sklearn.model_selection import StratifiedKFold

    y = np.array(labels)
    mistakes: list[tuple[str, str]] = []
    for seed in seeds:
        splitter = StratifiedKFold(n_splits=folds, shuffle=True, random_state=seed)
        for fold, (train, test) in enumerate(splitter.split(np.zeros(len(y)), y)):
            rng = np.random.default_rng([seed, fold])
            by_kind = {kind: rng.permutation(train[y[train] == kind]) for kind in sorted(set(y))}
            order = rng.permutation(np.concatenate([v[:1] for v in by_kind.values()]))
            fold_eta = calibrate_eta(matrix, labels, train) if eta is None else eta
            _classify(matrix, labels, order, test, fold_eta, mistakes)
    return {f"{a} -> {b}": n for (a, b), n in Counter(mistakes).most_common()}


def spread_by_kind(matrix: np.ndarray, labels: Sequence[str]) -> dict[str, dict[str, object]]:
    """For each kind, what puts its pairs on the wrong side of the ROC: its largest same-kind d,
    its least d to another kind (and which), and how many of its same-kind pairs are farther
    than some pair of two kinds (``over_any_across``: those the AUC counts against it)."""
    n = len(labels)
    finite = np.where(np.isfinite(matrix), matrix, np.inf)
    upper = np.triu(np.ones((n, n), dtype=bool), 1)
    y = np.asarray(labels)
    across_all = finite[upper & (y[:, None] != y[None, :])]
    least_across = float(across_all.min()) if across_all.size else math.inf
    out: dict[str, dict[str, object]] = {}
    for kind in sorted(set(labels)):
        mine = y == kind
        same = finite[upper & mine[:, None] & mine[None, :]]
        across = finite[np.ix_(mine, ~mine)]
        if not same.size or not across.size:
            continue
        at = np.unravel_index(int(np.argmin(across)), across.shape)
        out[kind] = {
            "same_d_max": float(same.max()),
            "across_d_min": float(across.min()),
            "nearest_kind": str(y[~mine][at[1]]),
            "over_any_across": int(np.sum(same > least_across)),
            "same_pairs": int(same.size),
        }
    return out


def learning_curve(
    matrix: np.ndarray,
    labels: Sequence[str],
    eta: float | None,
    folds: int,
    seeds: Sequence[int],
    etas: list[dict[str, float]] | None = None,
) -> list[dict[str, float]]:
    """Accuracy against training examples per kind (module doc), mean and sd over seeds x folds.

    ``eta`` None: calibrated on each training fold alone (``calibrate_eta``), each fold's
    appended to ``etas`` as {seed, fold, eta} when given."""
    scores: dict[int, list[float]] = {}
    for fold in cv_folds(labels, folds, seeds):
        fold_eta = calibrate_eta(matrix, labels, fold.train) if eta is None else eta
        if etas is not None:
            etas.append({"seed": fold.seed, "fold": fold.fold, "eta": fold_eta})
        for k in range(1, fold.most + 1):
            order = fold.examples(k)
            scores.setdefault(k, []).append(_classify(matrix, labels, order, fold.test, fold_eta))
    return curve_of(scores)


def novelty(
    matrix: np.ndarray, labels: Sequence[str], eta: float | None
) -> tuple[float, dict[str, float]]:
    """The share of shapes of a held-out kind that start a new concept (overall and per kind);
    ``eta`` None: calibrated on the other kinds' occasions alone, for each kind held out."""
    per_kind: dict[str, float] = {}
    new = total = 0
    for kind in sorted(set(labels)):
        known = [i for i, label in enumerate(labels) if label != kind]
        kind_eta = calibrate_eta(matrix, labels, known) if eta is None else eta
        learner = ConceptLearner(kind_eta, lambda i, j: float(matrix[i, j]))
        for index in known:
            learner.add(index)
        mine = [i for i, label in enumerate(labels) if label == kind]
        fresh = sum(learner.nearest(i)[1] > kind_eta for i in mine)
        per_kind[kind] = fresh / len(mine)
        new += fresh
        total += len(mine)
    return new / total, per_kind


class _StageClock:
    """Wall and CPU seconds of each stage of a run (CPU: this process's and its finished
    workers', so a loaded machine's waiting is told from the run's own work)."""

    def __init__(self) -> None:
        self.stages: dict[str, dict[str, float]] = {}
        self._wall, self._cpu = time.perf_counter(), _cpu_seconds()

    def lap(self, name: str) -> None:
        wall, cpu = time.perf_counter(), _cpu_seconds()
        self.stages[name] = {"wall_s": wall - self._wall, "cpu_s": cpu - self._cpu}
        self._wall, self._cpu = wall, cpu


def _cpu_seconds() -> float:
    import resource

    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def _median(values: Sequence[float]) -> float | None:
    return float(statistics.median(values)) if values else None


def run_classify(
    config: ClassifyConfig, progress: Progress | None = None
) -> tuple[dict[str, object], list[Occasion], np.ndarray]:
    """The whole experiment: the result (the ``--json`` keys), the occasions and the matrix."""
    start = time.perf_counter()
    clock = _StageClock()
    occasions = run_occasions(config, progress)
    clock.lap("occasions")
    shapes = [o.shape for o in occasions]
    labels = [o.kind for o in occasions]
    matrix, times = distance_matrix(shapes, config.workers, progress)
    clock.lap("distances")
    roc = same_vs_different(matrix, labels)
    eta = float(roc["eta"])
    fold_etas: list[dict[str, float]] = []
    curve = learning_curve(matrix, labels, None, config.folds, config.seeds, fold_etas)
    share, per_kind = novelty(matrix, labels, None)
    paper_curve = learning_curve(matrix, labels, ETA_PAPER, config.folds, config.seeds)
    result: dict[str, object] = {
        "split": config.split,
        "occasion_seeds": [seed for _, _, seed, _ in occasion_jobs(config)],
        "kinds": list(config.kinds),
        "occasions_per_kind": config.occasions,
        "folds": config.folds,
        "seeds": list(config.seeds),
        "curve": curve,
        "novel_kind_new_concept_share": share,
        "novel_kind_new_concept_share_by_kind": per_kind,
        "same_vs_different_auc": roc["auc"],
        "same_vs_different_by_kind": spread_by_kind(matrix, labels),
        "eta": eta,
        "eta_note": "eta is calibrated on every occasion's pairs for --db and the distances "
        "picture only; the curve, the confusions and novelty use an eta calibrated on the "
        "training occasions alone (eta_by_fold; novelty: the other kinds' occasions)",
        "eta_by_fold": fold_etas,
        "eta_train_median": statistics.median(e["eta"] for e in fold_etas),
        "eta_paper": ETA_PAPER,
        "eta_rates": roc["at_eta"],
        "eta_paper_rates": roc["at_paper_eta"],
        "curve_at_paper_eta": paper_curve,
        "novel_kind_new_concept_share_at_paper_eta": novelty(matrix, labels, ETA_PAPER)[0],
        "distance_same_median": roc["same_median"],
        "distance_different_median": roc["different_median"],
        "shape_distance_ms_median": 1e3 * statistics.median(times) if times else None,
        "shapes_missing": [
            f"{o.kind}#{o.occasion}: {o.error}" for o in occasions if o.shape is None
        ],
        "views_median": statistics.median(o.views for o in occasions),
        "occasion_sim_s_median": statistics.median(o.seconds for o in occasions),
        "confusions_at_one_example": confusions(matrix, labels, None, config.folds, config.seeds),
        "object_loc_err_median_m": _median([e for o in occasions for e in o.loc_errors]),
        "object_head_err_median_deg": _median(
            [math.degrees(e) for o in occasions for e in o.head_errors]
        ),
        "object_pose_ticks": sum(len(o.loc_errors) for o in occasions),
        "object_loc_err_median_m_by_kind": {
            kind: _median([e for o in occasions if o.kind == kind for e in o.loc_errors])
            for kind in config.kinds
        },
        "object_head_err_median_deg_by_kind": {
            kind: _median(
                [math.degrees(e) for o in occasions if o.kind == kind for e in o.head_errors]
            )
            for kind in config.kinds
        },
        "workers": config.workers,
        "cpus": os.cpu_count(),
        "paper": {
            "figure": "Figure 6",
            "statement": "ten objects, five occasions each, 5-fold stratified cross validation; "
            "a perfect learner is at 100% from one example per class, chance at 10%; the "
            "curve's values are not recoverable from the text",
            "chance": 1.0 / len(config.kinds),
        },
    }
    result.update(ratio_rule_result(matrix, shapes, labels, config))
    clock.lap("scoring")
    result["stages"] = clock.stages
    result["_roc"] = {"same": roc["same"], "different": roc["different"]}
    result["wall_s"] = time.perf_counter() - start
    return result, occasions, matrix


def ratio_rule_result(
    matrix: np.ndarray,
    shapes: Sequence[ShapeModel | None],
    labels: Sequence[str],
    config: ClassifyConfig,
) -> dict[str, object]:
    """The membership test that adapts to the shapes' own inconsistency
    (``ontogeny.experiments.near_neighbours``): the curve and novelty under it, eta and rho
    calibrated as the main curve's eta is (on each fold's training occasions alone; for
    novelty on the other kinds' occasions alone), the AUC of d and of the ratio over every
    pair, and per pair of nearest kinds. ``ratio_rule_rho`` is rho over every occasion, as
    ``eta`` is (the figures never use it)."""
    from functools import partial

    from ontogeny.experiments.near_neighbours import (
        calibrate_rho,
        calibrated_rule,
        cross_matrix,
        pair_rocs,
        ratio_matrix,
    )
    from ontogeny.experiments.near_neighbours import learning_curve as ratio_curve
    from ontogeny.experiments.near_neighbours import novelty as ratio_novelty

    ratios = ratio_matrix(matrix, shapes)
    rho = calibrate_rho(matrix, ratios, labels)
    eta_of = partial(calibrate_eta, matrix, labels)
    rule = partial(calibrated_rule, matrix, ratios, labels, eta_of=eta_of)
    by_cross = partial(calibrated_rule, matrix, ratios, labels, eta_of=eta_of, by_cross=True)
    rules: list[dict[str, float]] = []
    curve, _ = ratio_curve(matrix, ratios, labels, rule, config.folds, config.seeds, rules=rules)
    cross = cross_matrix(matrix, shapes)
    curve_cross, _ = ratio_curve(
        matrix, ratios, labels, by_cross, config.folds, config.seeds, cross=cross
    )
    return {
        "ratio_rule_rho": rho,
        "ratio_rule_by_fold": rules,
        "curve_ratio_rule": curve,
        "curve_ratio_rule_by_cross": curve_cross,
        "novel_kind_new_concept_share_ratio_rule": ratio_novelty(matrix, ratios, labels, rule)[0],
        "same_vs_different_auc_ratio": same_vs_different(ratios, labels)["auc"],
        "nearest_pair_rocs": pair_rocs(matrix, ratios, labels),
    }


def store_concepts(
    kb: KnowledgeBase,
    occasions: Sequence[Occasion],
    eta: float,
    matrix: np.ndarray | None = None,
    rho: float = math.inf,
) -> dict[str, object]:
    """Put the experiment's shapes and concepts into ``kb``, labelled from truth.

    One run (source ``eval classify``) with one tracker per occasion that made a shape (its
    number: the occasion's position, from 1), the shapes with their views, concepts formed by
    Eq 10 over the shapes in occasion order (the inconsistency ratio within ``rho`` too when it
    is finite: the ratio rule), the memberships with their distances, and labels
    from the simulator's truth (source ``truth``): each concept is named for its prototype's kind
    (``kind-2``, ... for a kind's later concepts). Returns the run's id and the counts.
    """
    from grounding.shapes.concepts import memberships, ratio_of, to_records
    from grounding.shapes.shape_search import distance
    from kb.ontology import Label, Run, Tracker

    made = [o for o in occasions if o.shape is not None]
    params: dict[str, object] = {"occasions": len(occasions), "eta": eta}
    if math.isfinite(rho):
        params["rho"] = rho
    run_id = kb.begin_run(Run("eval classify", None, params))
    kb.assert_trackers(run_id, [Tracker(k + 1, 0.0, o.seconds) for k, o in enumerate(made)])
    shapes = [
        replace_tracker(o.shape, k + 1)
        for k, o in enumerate(made)  # type: ignore[arg-type]
    ]
    ids = kb.assert_shapes(run_id, [s.to_shape() for s in shapes])
    if matrix is not None:  # the experiment's distances, by the made shapes' occasion index
        where = [k for k, o in enumerate(occasions) if o.shape is not None]
        made_matrix = matrix[np.ix_(where, where)]
        d = lambda i, j: float(made_matrix[i, j])  # noqa: E731
    else:
        d = lambda i, j: distance(shapes[i], shapes[j])  # noqa: E731
    learner = ConceptLearner(eta, d, rho=rho, ratio=ratio_of(shapes))
    for index in range(len(shapes)):
        learner.add(index)
    records, members = to_records(learner.concepts, ids)
    concept_ids = kb.assert_concepts(records)
    kb.assert_memberships(memberships(concept_ids, members))
    labels, used = [], {}
    for cid, concept in zip(concept_ids, learner.concepts, strict=True):
        kind = made[concept.prototype].kind
        used[kind] = used.get(kind, 0) + 1
        labels.append(Label(kind if used[kind] == 1 else f"{kind}-{used[kind]}", cid, "truth"))
    kb.assert_labels(labels)
    kb.end_run(run_id)
    return {"run": run_id, "shapes": len(ids), "concepts": len(concept_ids)}


def replace_tracker(shape: ShapeModel, tracker: int) -> ShapeModel:
    """The shape as the views of tracker ``tracker`` (the KB numbers the run's trackers)."""
    from dataclasses import replace

    return replace(shape, tracker=tracker)
