"""CLEAR MOT on hand-made frames (``ontogeny.experiments.mot``)."""

from __future__ import annotations

import pytest

from ontogeny.experiments.mot import clear_mot


def test_a_perfect_tracker_scores_one() -> None:
    frames = [([(1, (0.1 * k, 0.0))], [(7, (0.1 * k + 0.05, 0.0))]) for k in range(10)]
    s = clear_mot(frames)
    assert (s.recall, s.precision, s.mota, s.id_switches) == (1.0, 1.0, 1.0, 0)
    assert s.motp_m == pytest.approx(0.05)


def test_misses_false_positives_and_the_gate() -> None:
    frames = [
        ([(1, (0.0, 0.0))], [(7, (0.4, 0.0)), (8, (3.0, 0.0))]),  # a match, a false positive
        ([(1, (0.0, 0.0))], [(7, (0.6, 0.0))]),  # beyond 0.5 m: a miss and a false positive
        ([(1, (0.0, 0.0))], []),  # a miss
    ]
    s = clear_mot(frames, gate=0.5)
    assert (s.truth, s.hypotheses, s.matches) == (3, 3, 1)
    assert (s.misses, s.false_positives) == (2, 2)
    assert s.recall == pytest.approx(1 / 3) and s.precision == pytest.approx(1 / 3)
    assert s.mota == pytest.approx(1 - 4 / 3)


def test_an_id_switch_is_counted_and_a_kept_pair_beats_a_closer_newcomer() -> None:
    frames = [
        ([(1, (0.0, 0.0))], [(7, (0.1, 0.0))]),
        ([(1, (0.0, 0.0))], [(7, (0.3, 0.0)), (8, (0.05, 0.0))]),  # 7 still in the gate: kept
        ([(1, (0.0, 0.0))], [(8, (0.05, 0.0))]),  # 7 gone: 8 takes over, one switch
    ]
    s = clear_mot(frames)
    assert s.id_switches == 1 and s.matches == 3 and s.false_positives == 1


def test_the_assignment_is_optimal_not_greedy() -> None:
    # Greedy on the closest pair (a-y, 0.1) would leave b unmatched; the optimum matches both.
    truth = [(1, (0.0, 0.0)), (2, (0.45, 0.0))]
    hyps = [(7, (-0.3, 0.0)), (8, (0.1, 0.0))]
    s = clear_mot([(truth, hyps)])
    assert s.matches == 2


def test_a_bad_gate_is_an_error() -> None:
    with pytest.raises(ValueError, match="gate"):
        clear_mot([], gate=0.0)
