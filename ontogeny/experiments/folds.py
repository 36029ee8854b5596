"""Stratified cross validation as the classification experiments run it: folds, example order, curves."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Fold", "curve_of", "cv_folds"]


@dataclass(frozen=True, eq=False)
class Fold:
    """One fold of the stratified cross validation: its training and test occasions, and the
    training occasions of each kind in the order the fold draws its examples from them."""

    seed: int
    fold: int
    train: np.ndarray
    test: np.ndarray
    rng: np.random.Generator
    by_kind: dict[str, np.ndarray]

    @property
    def most(self) -> int:
        """The most examples per kind the fold's training occasions give."""
        return min(len(v) for v in self.by_kind.values())

    def examples(self, k: int) -> np.ndarray:
        """``k`` training occasions per kind, in the (seeded) order they are learned."""
        return self.rng.permutation(np.concatenate([v[:k] for v in self.by_kind.values()]))


def cv_folds(labels: Sequence[str], folds: int, seeds: Sequence[int]) -> Iterator[Fold]:
    """Stratified ``folds``-fold cross validation once per seed (scikit-learn's), each fold
    with a generator of its own seeded by (seed, fold)."""
    from sklearn.model_selection import StratifiedKFold

    y = np.array(labels)
    for seed in seeds:
        splitter = StratifiedKFold(n_splits=folds, shuffle=True, random_state=seed)
        for fold, (train, test) in enumerate(splitter.split(np.zeros(len(y)), y)):
            rng = np.random.default_rng([seed, fold])
            by_kind = {kind: rng.permutation(train[y[train] == kind]) for kind in sorted(set(y))}
            yield Fold(seed, fold, train, test, rng, by_kind)


def curve_of(scores: dict[int, list[float]]) -> list[dict[str, float]]:
    """Accuracy per number of examples per kind: mean, sd and count over the folds."""
    return [
        {
            "examples_per_kind": k,
            "accuracy_mean": float(np.mean(v)),
            "accuracy_sd": float(np.std(v, ddof=1)) if len(v) > 1 else 0.0,
            "n": len(v),
        }
        for k, v in sorted(scores.items())
    ]
