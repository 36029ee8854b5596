"""Near neighbours: kinds that differ little from the catalogue's, and concepts that tell them apart.

The kinds (``near_kinds``): a cylinder and a recycle bin 5, 10, 15 and 25 % larger than the
catalogue's, and an octagon and a dodecagon of the trash can's radius (their outlines differ from
its circle by 7.6 and 3.4 % of the radius at their edges' middles). ``scenes/near-neighbours.toml``
holds them as a scenario's ``[[kinds]]``, for ``ontogeny eval classify --scenario``.

The membership test. Eq 10 admits a shape to a concept when d(shape, prototype) <= eta, one eta
for all; on well-spaced kinds a calibrated eta works, but d of two near neighbours is no larger
than d of two noisy shapes of one kind. d = mu(A u T(B)) is the mean of three parts: A's own
inconsistency, B's, and the cross part (A's readings against T(B)'s views and back). The
*inconsistency ratio* (``inconsistency_ratio``) is the cross part's mean over the two shapes' own
means: about 1 when A and B are one object seen twice (the cross readings err as much as each
shape's own), and above it when they are not, whatever the noise. A shape joins the nearest
concept (by d) when the ratio to its prototype is at most ``rho`` (``RatioRule``), with eta kept
as a loose outer bound. ``pair_rocs`` gives the ROC of d and of the ratio for each kind against
its nearest other kind (same-kind pairs of either against pairs across), the evidence.
"""

from __future__ import annotations

import math
import pickle
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from grounding.shapes.concepts import cross_part, inconsistency_ratio, own_terms
from grounding.shapes.shape import ShapeConfig, ShapeModel, consistent_shape, pack
from kb.errors import ConfigurationError
from ontogeny.experiments.folds import curve_of, cv_folds
from ontogeny.experiments.kinds_file import kind_table
from ontogeny.experiments.synthetic_views import circle_views
from sim.objects import CATALOGUE, ObjectKind
from sim.sensors import Pose

SCALES = (1.05, 1.10, 1.15, 1.25)
"""The sizes of the scaled near neighbours, relative to their catalogue kind."""
SCALED_BASES = ("cylinder", "recycle-bin")


@dataclass(frozen=True)
class Near:
    """A near neighbour: its kind, the catalogue kind it is near, and how much it differs (a share:
    the scale less one, or the largest gap between the outlines over the base's radius)."""

    kind: ObjectKind
    base: str
    difference: float


def scaled(kind: ObjectKind, factor: float, name: str) -> ObjectKind:
    """``kind`` with every length times ``factor`` (mass by its area)."""
    return ObjectKind(
        name,
        f"{kind.name} {100 * (factor - 1):.0f} % larger",
        kind.mass * factor**2,
        kind.floor_mu,
        tuple(tuple((x * factor, y * factor) for x, y in p) for p in kind.polygons),
        tuple((cx * factor, cy * factor, r * factor) for cx, cy, r in kind.circles),
    )


def regular(n: int, radius: float, name: str) -> ObjectKind:
    """A regular n-gon of circumradius ``radius``."""
    corners = tuple(
        (radius * math.cos(2 * math.pi * k / n), radius * math.sin(2 * math.pi * k / n))
        for k in range(n)
    )
    return ObjectKind(
        name, f"a regular {n}-gon planter, {radius} m to its corners", 5.0, 0.4, (corners,)
    )


def near_list() -> tuple[Near, ...]:
    """Every near neighbour (module doc), in a fixed order."""
    out = []
    for base in SCALED_BASES:
        for factor in SCALES:
            name = f"{base}-{round(100 * factor)}"
            out.append(Near(scaled(CATALOGUE[base], factor, name), base, round(factor - 1, 4)))
    radius = CATALOGUE["trash-can"].circles[0][2]
    for n, name in ((8, "octagon"), (12, "dodecagon")):
        out.append(Near(regular(n, radius, name), "trash-can", 1 - math.cos(math.pi / n)))
    return tuple(out)


def near_kinds() -> dict[str, ObjectKind]:
    """The near neighbours' kinds by name."""
    return {n.kind.name: n.kind for n in near_list()}


SCENE = Path(__file__).with_name("scenes") / "near-neighbours.toml"
"""The scenario file of the near neighbours (``scenario_text``), for ``eval classify --scenario``."""


def scenario_text() -> str:
    """``SCENE``'s text: a 12 x 12 m room with one of each near neighbour, in a row."""
    lines = [
        'description = "near neighbours of catalogue kinds: a cylinder and a recycle bin 5, 10, '
        "15 and 25 % larger, an octagon and a dodecagon of the trash can's radius\"",
        "",
        "[room]",
        "width = 12.0",
        "height = 6.0",
        "",
        "[robot]",
        "x = 6.0",
        "y = 1.0",
        "theta = 1.5708",
    ]
    for near in near_list():
        table = kind_table(near.kind)
        lines += ["", "[[kinds]]"]
        for key, value in table.items():
            lines.append(f"{key} = {_toml(value)}")
    for k, near in enumerate(near_list()):
        lines += [
            "",
            "[[objects]]",
            f'kind = "{near.kind.name}"',
            f"x = {1.0 + 1.0 * k:.1f}",
            "y = 4.0",
            "theta = 0.0",
        ]
    return "\n".join(lines) + "\n"


def _toml(value: object) -> str:
    if isinstance(value, str):
        return '"' + value.replace('"', '\\"') + '"'
    if isinstance(value, float):
        return repr(round(value, 9))
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return str(value)


# --- synthetic occasions: views cast from the geometry, for benchmarks --------------------------


def synthetic_shape(
    kind: ObjectKind,
    seed: int,
    *,
    views: int = 20,
    noise: float = 0.01,
    pose_noise: tuple[float, float] = (0.01, 0.01),
    config: ShapeConfig | None = None,
) -> ShapeModel:
    """One occasion's shape from views cast from the kind's geometry (``circle_views``): the object
    at a random pose, the views from 1.0 to 1.6 m over a turn from a random start, range noise
    ``noise`` m, each view's pose off by ``pose_noise`` (m, rad) as a localizer's would be."""
    rng = np.random.default_rng(seed)
    pose = Pose(*rng.uniform(-2.0, 2.0, 2), float(rng.uniform(-math.pi, math.pi)))
    cast = circle_views(
        kind, pose, n_views=views, radius=float(rng.uniform(1.0, 1.6)), noise=noise,
        pose_noise=pose_noise, rng=rng, start=float(rng.uniform(0, 2 * math.pi)),
    )  # fmt: skip
    return consistent_shape(pack(cast), config)


SPLIT_SEEDS = {"dev": 0, "test": 500_000}
"""The first occasion seed of each split (the occasion seed is that plus 1000 x the kind's index
plus the occasion): the two ranges never meet."""


def _one(args: tuple) -> ShapeModel:
    kind, seed, views, noise, pose_noise = args
    return synthetic_shape(kind, seed, views=views, noise=noise, pose_noise=pose_noise)


def synthetic_shapes(
    kinds: Sequence[ObjectKind],
    per_kind: int,
    split: str,
    *,
    views: int = 20,
    noise: float = 0.01,
    pose_noise: tuple[float, float] = (0.01, 0.01),
    workers: int = 2,
    cache: Path | None = None,
) -> tuple[list[ShapeModel], list[str]]:
    """``per_kind`` synthetic occasions of every kind, over processes; with ``cache`` kept there
    (a pickle named for the arguments) and read back on the next call."""
    from concurrent.futures import ProcessPoolExecutor

    base = SPLIT_SEEDS[split]
    jobs = [
        (kind, base + 1000 * i + k, views, noise, pose_noise)
        for i, kind in enumerate(kinds)
        for k in range(per_kind)
    ]
    labels = [kind.name for kind in kinds for _ in range(per_kind)]
    path = None
    if cache is not None:
        tag = f"{split}-{len(kinds)}x{per_kind}-v{views}-n{noise}-p{pose_noise[0]}-{pose_noise[1]}"
        path = cache / f"near-shapes-{tag}-{zlib.crc32(','.join(labels).encode()):08x}.pkl"
        if path.is_file():
            return pickle.loads(path.read_bytes()), labels
    with ProcessPoolExecutor(max_workers=workers) as pool:
        shapes = list(pool.map(_one, jobs))
    for shape in shapes:
        shape._thin.clear()
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(pickle.dumps(shapes))
    return shapes, labels


# --- the membership test ----------------------------------------------------------------------


def ratio_matrix(
    matrix: np.ndarray, shapes: Sequence[ShapeModel | None], of=inconsistency_ratio
) -> np.ndarray:
    """``inconsistency_ratio`` (or ``of``: ``cross_part``) for every pair of ``matrix`` (inf where
    a shape is missing)."""
    terms = [own_terms(s) if s is not None else None for s in shapes]
    n = len(shapes)
    out = np.full((n, n), np.inf)
    for i in range(n):
        for j in range(n):
            if terms[i] is not None and terms[j] is not None:
                out[i, j] = 0.0 if i == j else of(matrix[i, j], terms[i], terms[j])
    return out


def cross_matrix(matrix: np.ndarray, shapes: Sequence[ShapeModel | None]) -> np.ndarray:
    """``cross_part`` for every pair of ``matrix`` (inf where a shape is missing)."""
    return ratio_matrix(matrix, shapes, cross_part)


@dataclass(frozen=True)
class RatioRule:
    """Membership: d to the nearest prototype at most ``eta`` (Eq 10's bound, kept loose) and the
    inconsistency ratio to it at most ``rho``. ``rho`` inf: Eq 10 alone."""

    eta: float
    rho: float = math.inf
    by_cross: bool = False
    """Label a shape by the prototype of least cross part (``cross_part``) rather than least d:
    d adds both shapes' own inconsistency, so a prototype seen noisily (a chair's legs) is far
    from everything, its own kind's shapes too; the cross part is what the two disagree by."""


RuleFor = Callable[[Sequence[int]], RatioRule]
"""A membership rule calibrated on the given occasions alone (``calibrated_rule``)."""


def calibrated_rule(
    matrix: np.ndarray,
    ratios: np.ndarray,
    labels: Sequence[str],
    among: Sequence[int],
    eta_of: Callable[[Sequence[int]], float],
    by_cross: bool = False,
) -> RatioRule:
    """The ratio rule calibrated on the occasions ``among`` alone: eta by ``eta_of`` (the
    classification experiment's ``calibrate_eta``), loosened ``ETA_LOOSE_TIMES``, and rho by
    ``calibrate_rho`` on their pairs; no other occasion's distance is read."""
    idx = np.asarray(among, dtype=np.int64)
    cut = np.ix_(idx, idx)
    rho = calibrate_rho(matrix[cut], ratios[cut], [labels[i] for i in idx.tolist()])
    return RatioRule(ETA_LOOSE_TIMES * eta_of(among), rho, by_cross)


def _rule_for(rule: RatioRule | RuleFor, among: Sequence[int]) -> RatioRule:
    return rule if isinstance(rule, RatioRule) else rule(among)


ETA_LOOSE_TIMES = 4.0
"""With the ratio test, d's own bound is the calibrated eta times this (a loose outer bound: the
ratio decides near the boundary)."""


def _learn(
    matrix: np.ndarray, ratios: np.ndarray, order: Sequence[int], rule: RatioRule
) -> list[int]:
    """Eq 10 with ``rule``: the prototypes formed from ``order``."""
    prototypes: list[int] = []
    for index in order:
        if prototypes:
            best = min(prototypes, key=lambda p: matrix[index, p])
            if matrix[index, best] <= rule.eta and ratios[index, best] <= rule.rho:
                continue
        prototypes.append(index)
    return prototypes


def _said(
    matrix: np.ndarray,
    labels: Sequence[str],
    prototypes: Sequence[int],
    index: int,
    by: np.ndarray | None = None,
) -> str:
    """The label of the nearest prototype by d (or by ``by``, another matrix of the pairs)."""
    score = matrix if by is None else by
    best = min(prototypes, key=lambda p: score[index, p])
    return labels[best] if math.isfinite(matrix[index, best]) else "none"


def learning_curve(
    matrix: np.ndarray,
    ratios: np.ndarray,
    labels: Sequence[str],
    rule: RatioRule | RuleFor,
    folds: int = 5,
    seeds: Sequence[int] = (0, 1, 2),
    only: Sequence[str] | None = None,
    cross: np.ndarray | None = None,
    rules: list[dict[str, float]] | None = None,
) -> tuple[list[dict[str, float]], dict[str, float]]:
    """The classification experiment's curve (``ontogeny.experiments.classify.learning_curve``:
    the same folds, order and nearest-prototype labelling) under ``rule``; with the accuracy of
    each kind at one example per kind. ``rule``: one rule for every fold, or a function that
    calibrates one on each fold's training occasions alone (``calibrated_rule``; each fold's
    eta and rho appended to ``rules`` when given). ``only``: score only the test shapes of
    these kinds. ``cross``: ``cross_matrix``, which ``rule.by_cross`` labels by."""
    scores: dict[int, list[float]] = {}
    per_kind: dict[str, list[bool]] = {}
    for fold in cv_folds(labels, folds, seeds):
        fold_rule = _rule_for(rule, fold.train)
        if fold_rule.by_cross and cross is None:
            raise ConfigurationError("a rule labelling by the cross part needs the cross matrix")
        by = cross if fold_rule.by_cross else None
        if rules is not None:
            rules.append(
                {"seed": fold.seed, "fold": fold.fold, "eta": fold_rule.eta, "rho": fold_rule.rho}
            )
        scored = [i for i in fold.test if only is None or labels[i] in only]
        for k in range(1, fold.most + 1):
            prototypes = _learn(matrix, ratios, fold.examples(k), fold_rule)
            hits = [_said(matrix, labels, prototypes, i, by) == labels[i] for i in scored]
            scores.setdefault(k, []).append(float(np.mean(hits)))
            if k == 1:
                for i, hit in zip(scored, hits, strict=True):
                    per_kind.setdefault(labels[i], []).append(hit)
    curve = curve_of(scores)
    return curve, {kind: float(np.mean(v)) for kind, v in sorted(per_kind.items())}


def novelty(
    matrix: np.ndarray, ratios: np.ndarray, labels: Sequence[str], rule: RatioRule | RuleFor
) -> tuple[float, dict[str, float]]:
    """The share of a held-out kind's shapes that ``rule`` admits to no concept of the others'
    (``ontogeny.experiments.classify.novelty``'s figure under ``rule``; a function: the rule
    calibrated on the other kinds' occasions alone, for each kind held out)."""
    per_kind: dict[str, float] = {}
    new = total = 0
    for kind in sorted(set(labels)):
        known = [i for i, label in enumerate(labels) if label != kind]
        kind_rule = _rule_for(rule, known)
        prototypes = _learn(matrix, ratios, known, kind_rule)
        mine = [i for i, label in enumerate(labels) if label == kind]
        fresh = 0
        for i in mine:
            best = min(prototypes, key=lambda p: matrix[i, p])
            fresh += not (matrix[i, best] <= kind_rule.eta and ratios[i, best] <= kind_rule.rho)
        per_kind[kind] = fresh / len(mine)
        new += fresh
        total += len(mine)
    return new / total, per_kind


def pair_rocs(
    matrix: np.ndarray, ratios: np.ndarray, labels: Sequence[str]
) -> list[dict[str, object]]:
    """For each kind and its nearest other kind (the least median d across): the AUC of d and of
    the inconsistency ratio for same-kind pairs (of either kind) against pairs across them."""
    from sklearn.metrics import roc_auc_score

    kinds = sorted(set(labels))
    y = np.array(labels)
    out = []
    seen = set()
    for kind in kinds:
        mine = np.flatnonzero(y == kind)
        others = [k for k in kinds if k != kind]
        nearest = min(others, key=lambda k: np.median(matrix[np.ix_(mine, np.flatnonzero(y == k))]))
        key = tuple(sorted((kind, nearest)))
        if key in seen:
            continue
        seen.add(key)
        idx = np.flatnonzero(np.isin(y, key))
        same, d, r = [], [], []
        for a in range(len(idx)):
            for b in range(a + 1, len(idx)):
                i, j = idx[a], idx[b]
                same.append(y[i] == y[j])
                d.append(matrix[i, j])
                r.append(ratios[i, j])
        same_arr = np.array(same)
        clean = lambda v: np.where(np.isfinite(v), v, 1e9)  # noqa: E731
        out.append(
            {
                "pair": list(key),
                "auc_d": float(roc_auc_score(same_arr, -clean(np.array(d)))),
                "auc_ratio": float(roc_auc_score(same_arr, -clean(np.array(r)))),
                "same_d_max": float(np.max(np.array(d)[same_arr])),
                "across_d_min": float(np.min(np.array(d)[~same_arr])),
                "same_ratio_max": float(np.max(np.array(r)[same_arr])),
                "across_ratio_min": float(np.min(np.array(r)[~same_arr])),
            }
        )
    return out


def calibrate_rho(matrix: np.ndarray, ratios: np.ndarray, labels: Sequence[str]) -> float:
    """rho from the same-kind and cross-kind pairs' ratios (pairs within eta's reach matter, but
    all are used): the threshold of largest TPR - FPR (Youden's J), as eta is calibrated."""
    from sklearn.metrics import roc_curve

    n = len(labels)
    same, r = [], []
    for i in range(n):
        for j in range(i + 1, n):
            if math.isfinite(ratios[i, j]):
                same.append(labels[i] == labels[j])
                r.append(ratios[i, j])
    if len(set(same)) < 2:  # no same-kind or no cross-kind pair: no ratio to calibrate
        return math.inf
    fpr, tpr, thresholds = roc_curve(np.array(same), -np.array(r))
    best = int(np.argmax(tpr - fpr))
    return float(-thresholds[best])
