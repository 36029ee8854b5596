"""The classification experiment: the CV curve, novelty and ROC on hand-made distances; the
``eval classify`` and ``label`` commands end to end."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from sqlalchemy import text

from kb.store import KnowledgeBase
from ontogeny.cli import main
from ontogeny.experiments.classify import (
    TEST_OCCASION_BASE,
    ClassifyConfig,
    calibrate_eta,
    learning_curve,
    novelty,
    occasion_jobs,
    same_vs_different,
)

KINDS = ["a"] * 5 + ["b"] * 5 + ["c"] * 5


def _matrix(noise: float = 0.0, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    y = np.array(KINDS)
    d = np.where(y[:, None] == y[None, :], 1e-5, 1e-3) + noise * rng.random((15, 15))
    d = (d + d.T) / 2
    np.fill_diagonal(d, 0.0)
    return d


def test_separable_kinds_give_a_perfect_curve_and_novelty() -> None:
    d = _matrix()
    curve = learning_curve(d, KINDS, 1e-4, folds=5, seeds=(0, 1, 2))
    assert [c["examples_per_kind"] for c in curve] == [1, 2, 3, 4]
    assert all(c["accuracy_mean"] == 1.0 and c["n"] == 15 for c in curve)
    share, per_kind = novelty(d, KINDS, 1e-4)
    assert share == 1.0 and set(per_kind) == {"a", "b", "c"}
    roc = same_vs_different(d, KINDS)
    assert roc["auc"] == 1.0 and 1e-5 < roc["eta"] < 1e-3
    # An eta too loose to separate: everything joins the first concept; novelty fails.
    assert novelty(d, KINDS, 0.02)[0] == 0.0
    loose = learning_curve(d, KINDS, 0.02, folds=5, seeds=(0,))
    assert loose[0]["accuracy_mean"] < 0.5


def test_confusable_kinds_lower_the_curve() -> None:
    d = _matrix()
    d[:5, 5:10] = d[5:10, :5] = 5e-6  # a and b are indistinguishable
    curve = learning_curve(d, KINDS, 1e-4, folds=5, seeds=(0,))
    assert curve[0]["accuracy_mean"] < 0.9


@pytest.mark.slow
def test_eval_classify_quick_json_and_label(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    db = f"sqlite:///{tmp_path / 'kb.db'}"
    code = main(["eval", "classify", "--quick", "--json", "--out", str(tmp_path), "--db", db])
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    for key in (
        "kinds", "occasions_per_kind", "folds", "seeds", "curve", "novel_kind_new_concept_share",
        "same_vs_different_auc", "eta", "shape_distance_ms_median", "object_loc_err_median_m",
        "object_head_err_median_deg", "wall_s", "split", "occasion_seeds", "eta_by_fold",
    ):  # fmt: skip
        assert key in result
    assert set(result["curve"][0]) >= {"examples_per_kind", "accuracy_mean", "accuracy_sd", "n"}
    assert result["split"] == "test" and min(result["occasion_seeds"]) >= TEST_OCCASION_BASE
    assert result["shapes_missing"] == []
    # Three kinds the robot tells apart from one example each.
    assert result["curve"][0]["accuracy_mean"] >= 0.99
    assert result["same_vs_different_auc"] >= 0.99
    assert all(Path(p).stat().st_size > 10_000 for p in result["pictures"].values())
    with KnowledgeBase.open(db) as kb:
        labels = kb.labels()
        assert {label.source for label in labels} == {"truth"}
        assert {label.name for label in labels} >= {"box-small", "cylinder", "recycle-bin"}
        concept = labels[0].concept
        with kb.engine.connect() as conn:
            row = conn.execute(
                text("SELECT members, label_sources FROM v_concepts WHERE concept_id = :c"),
                {"c": concept},
            ).one()
        assert row.members >= 1 and "truth" in row.label_sources
        # The concepts are the ratio rule's: one per kind, each bounding the ratio by rho.
        concepts = kb.concepts()
        assert len(concepts) == 3 and result["kb"]["rho"] is not None
        assert {c.rho for c in concepts} == {result["kb"]["rho"]}
    # The experimenter renames it; an unknown concept is exit 2 naming it.
    assert main(["label", str(concept), "bin", "--db", db]) == 0
    with KnowledgeBase.open(db) as kb:
        assert kb.label("bin").source == "experimenter"
    capsys.readouterr()
    assert main(["label", "999", "bin", "--db", db]) == 2
    assert "no concept has id 999" in capsys.readouterr().err
    assert main(["label", "x", "bin", "--db", db]) == 2


def test_eval_classify_refuses_unknown_kinds(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["eval", "classify", "--kinds", "box-small,bn"]) == 2
    assert "unknown" not in capsys.readouterr().out


def test_eta_is_calibrated_on_the_training_folds_alone() -> None:
    """The curve's eta for a fold reads only the training occasions' distances: changing the
    test fold's distances cannot move it, while an eta over every pair would move."""
    from sklearn.model_selection import StratifiedKFold

    d = _matrix(noise=2e-4, seed=3)
    y = np.array(KINDS)
    train, test = next(StratifiedKFold(5, shuffle=True, random_state=0).split(np.zeros(15), y))
    etas: list[dict[str, float]] = []
    learning_curve(d, KINDS, None, folds=5, seeds=(0,), etas=etas)
    assert len(etas) == 5 and etas[0]["eta"] == calibrate_eta(d, KINDS, train)
    # the test fold's pairs made huge (same kind) and tiny (different kinds)
    e = d.copy()
    for i in test:
        for j in range(15):
            if i != j:
                e[i, j] = e[j, i] = 5e-3 if y[i] == y[j] else 1e-7
    again: list[dict[str, float]] = []
    learning_curve(e, KINDS, None, folds=5, seeds=(0,), etas=again)
    assert again[0]["eta"] == etas[0]["eta"]
    assert same_vs_different(e, KINDS)["eta"] != same_vs_different(d, KINDS)["eta"]
    # one example per kind: no same-kind pair, so the loosest eta that keeps them apart
    one = [0, 5, 10]
    assert calibrate_eta(d, KINDS, one) == pytest.approx(
        d[np.ix_(one, one)][np.triu_indices(3, 1)].min() / 2
    )


def test_the_test_splits_occasions_come_from_a_range_of_their_own() -> None:
    dev = {s for _, _, s, _ in occasion_jobs(ClassifyConfig(seed=7, split="dev"))}
    test = {s for _, _, s, _ in occasion_jobs(ClassifyConfig(seed=7, split="test"))}
    biggest_dev = max(s for _, _, s, _ in occasion_jobs(ClassifyConfig(seed=(1 << 20) - 1)))
    assert len(test) == len(dev) == 14 * 5 and not dev & test
    assert biggest_dev < TEST_OCCASION_BASE <= min(test)


def test_eval_classify_refuses_an_unknown_split(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["eval", "classify", "--split", "train"]) == 2
    assert "--split must be one of dev, test, actual value: 'train'" in capsys.readouterr().err
