"""Near neighbours: the kinds and their scenario file, the inconsistency ratio, and a membership
test that tells apart two kinds whose d is no larger than one kind's own spread."""

from __future__ import annotations

import math

import numpy as np

from ontogeny.experiments.kinds_file import load_kinds
from ontogeny.experiments.near_neighbours import (
    SCENE,
    RatioRule,
    calibrate_rho,
    calibrated_rule,
    cross_part,
    inconsistency_ratio,
    learning_curve,
    near_list,
    novelty,
    pair_rocs,
    scenario_text,
)
from sim.objects import CATALOGUE


def test_the_scenario_file_holds_the_near_neighbours() -> None:
    assert SCENE.read_text(encoding="utf-8") == scenario_text()
    kinds = {k.name: k for k in load_kinds(SCENE)}
    near = {n.kind.name: n for n in near_list()}
    assert set(kinds) == set(near)
    assert kinds["cylinder-110"].circles[0][2] == CATALOGUE["cylinder"].circles[0][2] * 1.1
    assert near["octagon"].difference == 1 - math.cos(math.pi / 8)
    assert sorted({n.difference for n in near.values() if n.base == "cylinder"}) == [
        0.05, 0.1, 0.15, 0.25
    ]  # fmt: skip


def test_the_ratio_is_one_when_the_cross_part_errs_as_each_shape_does() -> None:
    # Two shapes of 10 views x 6 readings, own mean 1e-6 each; a cross part of mean 1e-6 -> 1.
    own = (1e-6 * 540, 540, 60, 10)
    pairs = 540 + 540 + 600 + 600
    assert math.isclose(inconsistency_ratio((1e-6 * 1080 + 1e-6 * 1200) / pairs, own, own), 1.0)
    assert math.isclose(inconsistency_ratio((1e-6 * 1080 + 3e-6 * 1200) / pairs, own, own), 3.0)


def _near_pair() -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Kinds a, b (near neighbours) and c: d of a to b is within a's own spread, the ratio not."""
    labels = ["a"] * 5 + ["b"] * 5 + ["c"] * 5
    rng = np.random.default_rng(1)
    y = np.array(labels)
    same = y[:, None] == y[None, :]
    d = np.where(same, rng.uniform(2e-6, 6e-6, (15, 15)), 1e-3)
    ab = (y[:, None] != y[None, :]) & np.isin(y, ["a", "b"])[:, None] & np.isin(y, ["a", "b"])
    d[ab] = rng.uniform(5e-6, 7e-6, ab.sum())
    r = np.where(same, rng.uniform(1.0, 1.3, (15, 15)), 50.0)
    r[ab] = rng.uniform(1.6, 2.5, ab.sum())
    d, r = (d + d.T) / 2, (r + r.T) / 2
    np.fill_diagonal(d, 0.0)
    np.fill_diagonal(r, 0.0)
    return d, r, labels


def test_the_ratio_rule_tells_near_neighbours_apart_where_eta_merges_them() -> None:
    d, r, labels = _near_pair()
    eta = 1.6e-5
    merged, _ = learning_curve(d, r, labels, RatioRule(eta), folds=5, seeds=(0,))
    assert merged[0]["accuracy_mean"] < 0.9  # a and b share a concept
    rho = calibrate_rho(d, r, labels)
    assert 1.2 <= rho <= 1.6
    apart, per_kind = learning_curve(d, r, labels, RatioRule(eta, rho), folds=5, seeds=(0,))
    assert apart[0]["accuracy_mean"] == 1.0 and set(per_kind) == {"a", "b", "c"}
    assert novelty(d, r, labels, RatioRule(eta, rho))[0] == 1.0
    assert novelty(d, r, labels, RatioRule(eta))[0] < 0.7  # a held out joins b, and b a
    (ab,) = [p for p in pair_rocs(d, r, labels) if p["pair"] == ["a", "b"]]
    assert ab["auc_ratio"] == 1.0 and ab["auc_ratio"] >= ab["auc_d"]


def test_labelling_by_the_cross_part_ignores_a_noisy_prototypes_own_spread() -> None:
    # Kind a is seen noisily: d of two a's (their own spread in it) exceeds d of an a to a b,
    # though the cross part, what the two disagree by, is smaller within a than across.
    labels = ["a"] * 5 + ["b"] * 5
    y = np.array(labels)
    same_a = (y[:, None] == "a") & (y[None, :] == "a")
    same_b = (y[:, None] == "b") & (y[None, :] == "b")
    d = np.where(same_a, 8e-6, np.where(same_b, 3e-6, 6e-6))
    cross = np.where(same_a | same_b, 2e-6, 5e-6)
    r = np.where(same_a | same_b, 1.1, 3.0)
    for m in (d, cross, r):
        np.fill_diagonal(m, 0.0)
    by_d, _ = learning_curve(d, r, labels, RatioRule(1e-3, 1.5), folds=5, seeds=(0,))
    by_cross, _ = learning_curve(
        d, r, labels, RatioRule(1e-3, 1.5, by_cross=True), folds=5, seeds=(0,), cross=cross
    )
    assert by_d[0]["accuracy_mean"] == 0.5  # every a said to be a b
    assert by_cross[0]["accuracy_mean"] == 1.0
    own = (1e-6 * 540, 540, 60, 10)
    assert math.isclose(cross_part((1e-6 * 1080 + 3e-6 * 1200) / 2280, own, own), 3e-6)


def test_a_calibrated_rule_reads_only_the_training_occasions() -> None:
    # The rule is calibrated on each fold's training occasions (for novelty: the other kinds'),
    # never on the shapes it then scores; with the calibration it reaches the fixed rule's
    # accuracy on pairs it was not calibrated on.
    d, r, labels = _near_pair()
    seen: list[set[int]] = []

    def eta_of(among) -> float:
        seen.append(set(int(i) for i in among))
        return 1.6e-5 / 4

    def rule(among) -> RatioRule:
        return calibrated_rule(d, r, labels, among, eta_of)

    rules: list[dict] = []
    curve, _ = learning_curve(d, r, labels, rule, folds=5, seeds=(0,), rules=rules)
    assert curve[0]["accuracy_mean"] == 1.0
    assert len(rules) == 5 and all(1.2 <= f["rho"] <= 1.7 for f in rules)
    from ontogeny.experiments.folds import cv_folds

    for fold, among in zip(cv_folds(labels, 5, (0,)), seen, strict=True):
        assert among == set(fold.train.tolist()) and not among & set(fold.test.tolist())
    seen.clear()
    assert novelty(d, r, labels, rule)[0] == 1.0
    for kind, among in zip(("a", "b", "c"), seen, strict=True):
        assert not any(labels[i] == kind for i in among)


def test_rho_with_no_pair_of_one_kind_is_no_bound() -> None:
    d, r, labels = _near_pair()
    one_each = [0, 5, 10]
    cut = np.ix_(one_each, one_each)
    assert calibrate_rho(d[cut], r[cut], [labels[i] for i in one_each]) == math.inf


def test_each_kinds_spread_names_what_lowers_the_auc() -> None:
    from ontogeny.experiments.classify import same_vs_different, spread_by_kind

    d, r, labels = _near_pair()
    before = spread_by_kind(d, labels)
    auc = same_vs_different(d, labels)["auc"]
    d = d.copy()
    d[10, 11] = d[11, 10] = 2e-3  # two c's misaligned: farther than every pair of two kinds
    spread = spread_by_kind(d, labels)
    assert spread["c"]["same_d_max"] == 2e-3
    assert spread["c"]["over_any_across"] == before["c"]["over_any_across"] + 1
    assert spread["a"]["nearest_kind"] == "b" and spread["c"]["nearest_kind"] in ("a", "b")
    assert spread["c"]["same_pairs"] == 10
    assert same_vs_different(d, labels)["auc"] < auc
