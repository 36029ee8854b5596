"""The sensing sweep: its sensings, the views it keeps, its rules, and a cell scored on a
hand-made matrix."""

from __future__ import annotations

import numpy as np
import pytest

from kb.ontology import SituatedView
from ontogeny.experiments.sweep import (
    Sensing,
    SweepConfig,
    SweepError,
    _cell,
    sensings,
    spread_views,
)
from sim.odometry import OdometryNoise


def _views(n: int) -> tuple[SituatedView, ...]:
    return tuple(SituatedView(1, 0.1 * k, (0.0, 0.0), 0.0, (1, 2), (1.0,) * 3) for k in range(n))


def test_fewer_views_are_spread_over_the_turn_first_and_last_kept() -> None:
    views = _views(17)
    five = spread_views(views, 5)
    assert [v.t for v in five] == pytest.approx([0.0, 0.4, 0.8, 1.2, 1.6])
    assert spread_views(views, 20) == views  # no more to take: all of them


def test_the_sensings_vary_one_thing_at_a_time_or_all() -> None:
    one = sensings()
    assert [(s.laser_noise, s.odometry_times) for s in one] == [
        (0.01, 1.0), (0.02, 1.0), (0.03, 1.0), (0.01, 2.0)
    ]  # fmt: skip
    assert len(sensings(full=True)) == 6
    # x2 doubles the odometry's standard deviations: its alphas (variances) x4.
    doubled, base = Sensing(0.01, 2.0).odometry(), OdometryNoise()
    assert doubled.alpha3 == pytest.approx(4 * base.alpha3)
    assert Sensing(0.03, 1.0).lidar().noise_sigma == 0.03


def test_a_sweep_too_small_to_fold_is_one_clear_error() -> None:
    with pytest.raises(SweepError, match="actual values: occasions 2, folds 3"):
        SweepConfig(occasions=2, folds=3)
    with pytest.raises(SweepError, match="at least 2 views, actual value: 1"):
        SweepConfig(views=(1, 5))


def test_a_cell_scores_accuracy_and_novelty_from_its_matrix() -> None:
    # Three kinds of three occasions; kind c's shapes sit as near a's as a's own: a held out
    # joins c (and c a), so novelty is 1/3 and c and a are confused at one example.
    labels = [k for k in "abc" for _ in range(3)]
    y = np.array(labels)
    rng = np.random.default_rng(0)
    d = np.where(y[:, None] == y[None, :], rng.uniform(1e-6, 3e-6, (9, 9)), 1e-3)
    ac = np.isin(y, ["a", "c"])
    d[np.ix_(ac, ac)] = np.minimum(d[np.ix_(ac, ac)], rng.uniform(1e-6, 3e-6, (6, 6)))
    d = (d + d.T) / 2
    np.fill_diagonal(d, 0.0)
    config = SweepConfig(kinds=("a", "b", "c"), seeds=(0,))
    cell = _cell(config, Sensing(0.02, 1.0), 10, d, labels, [None] * 9, [17] * 9)
    assert cell["novel_kind_new_concept_share"] == pytest.approx(1 / 3)
    assert cell["accuracy_one_example"] < 0.9
    assert cell["views_used_median"] == 10 and cell["shapes_missing"] == 9
    clean = np.where(y[:, None] == y[None, :], d, 1e-3)
    np.fill_diagonal(clean, 0.0)
    apart = _cell(config, Sensing(0.02, 1.0), 10, clean, labels, [None] * 9, [17] * 9)
    assert apart["accuracy_one_example"] == 1.0 and apart["novel_kind_new_concept_share"] == 1.0
