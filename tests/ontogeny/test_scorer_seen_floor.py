"""The scorer's stance on objects put on floor the laser never crossed (issue 12), by hand.

``detection_recall`` counts every placed object from its placement; ``detection_recall_on_seen_floor``
counts one put on floor no beam had crossed only once it moves away or a beam ends on it where
the floor had been crossed before it was put there.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.pipeline import Percepts
from kb.ontology import Percept, Snapshot, Tracker
from ontogeny.experiments.perception import PerceptionScorer, SweptFloor
from sim.sensors import ANGLE_INCREMENT, ANGLE_MIN, Pose
from sim.world import ObjectTruth, Truth

N = 181
BEARINGS = ANGLE_MIN + ANGLE_INCREMENT * np.arange(N)
ROBOT = Pose(0.0, 0.0, 0.0)
ITS_BEAMS = range(87, 94)  # straight ahead


def tick(
    t: float,
    ranges: np.ndarray,
    can: tuple[float, float] | None,
    tracker: int | None = None,
) -> tuple[Percepts, Truth]:
    """One tick: the robot at the origin facing +x; a cylinder ``can`` (or none) takes
    ``ITS_BEAMS``; with ``tracker``, perception tracks it."""
    beam_object: list[str | None] = [None] * N
    objects = {}
    if can is not None:
        for i in ITS_BEAMS:
            beam_object[i] = "can"
        objects["can"] = ObjectTruth("can", "cylinder", Pose(*can, 0.0), True, 0.15)
    snapshots, values = [], []
    if tracker is not None and can is not None:
        support = tuple(ITS_BEAMS)
        snapshots.append(Snapshot(t, support, can, 0.15, (), tracker))
        values.append(Percept(tracker, t, "angle", float(np.mean(support))))
        values.append(Percept(tracker, t, "dist", float(ranges[90])))
    trackers = (Tracker(tracker, 0.0),) if tracker is not None else ()
    percepts = Percepts(
        t, ROBOT, tuple(snapshots), trackers, (), tuple(values), np.zeros(N, bool), ranges
    )
    return percepts, Truth(t, ROBOT, objects, tuple(beam_object))


def ring(r: float) -> np.ndarray:
    return np.full(N, r)


def with_can(ranges: np.ndarray, at: float) -> np.ndarray:
    out = ranges.copy()
    out[list(ITS_BEAMS)] = at - 0.15
    return out


def run(scorer: PerceptionScorer, ticks: list[tuple[Percepts, Truth]]) -> None:
    for percepts, truth in ticks:
        scorer.record(percepts, truth, BEARINGS, 8.0)


def test_swept_floor_marks_what_beams_crossed_before_a_tick():
    floor = SweptFloor((0.0, 0.0))
    floor.sweep(3, (0.0, 0.0, 0.0), ring(2.0), BEARINGS, 8.0)
    assert floor.crossed_before(np.array([[1.5, 0.0]]), 4)
    assert not floor.crossed_before(np.array([[1.5, 0.0]]), 3)  # crossed at 3, not before
    assert not floor.crossed_before(np.array([[3.0, 0.0]]), 4)  # beyond the readings
    assert not floor.crossed_before(np.array([[-1.0, 0.0]]), 4)  # behind the laser
    floor.sweep(5, (0.0, 0.0, 0.0), ring(8.0), BEARINGS, 8.0)  # no-returns: clear to range
    assert floor.crossed_before(np.array([[3.0, 0.0]]), 6)


def test_an_object_put_on_floor_never_crossed_counts_only_on_the_new_figure_once_it_moves():
    near = ring(2.0)  # something 2 m away all round: the floor beyond was never crossed
    scorer = PerceptionScorer()
    ticks = [tick(k / 10, near, None) for k in range(5)]
    ticks += [tick(k / 10, with_can(near, 3.0), (3.0, 0.0)) for k in range(5, 10)]  # missed
    ticks += [tick(k / 10, with_can(near, 3.2), (3.2, 0.0), 1) for k in range(10, 14)]  # pushed
    run(scorer, ticks)
    score = scorer.score()
    assert score.detection_pairs == 9
    assert score.detection_recall == pytest.approx(4 / 9)  # the old figure counts it all
    assert score.unseen_floor_pairs == 5  # until it moved away from where it was put
    assert score.detection_recall_on_seen_floor == 1.0
    assert score.placed_recall_on_seen_floor == 1.0


def test_an_object_put_where_the_floor_was_crossed_counts_at_once():
    far = ring(6.0)  # the floor out to 6 m was crossed before the placement
    scorer = PerceptionScorer()
    ticks = [tick(k / 10, far, None) for k in range(5)]
    ticks += [tick(k / 10, with_can(far, 3.0), (3.0, 0.0)) for k in range(5, 10)]
    run(scorer, ticks)
    score = scorer.score()
    assert score.unseen_floor_pairs == 0
    assert score.detection_recall_on_seen_floor == score.detection_recall == 0.0


def test_crossings_after_the_placement_do_not_reveal_it():
    near = ring(2.0)
    scorer = PerceptionScorer()
    ticks = [tick(0.0, near, None)]
    # placed at tick 1 at 3 m; the beams beside it cross the floor around it from then on
    ticks += [tick(k / 10, with_can(ring(6.0), 3.0), (3.0, 0.0)) for k in range(1, 6)]
    run(scorer, ticks)
    score = scorer.score()
    assert score.unseen_floor_pairs == 5
    assert math.isnan(score.detection_recall_on_seen_floor)
