"""The scorer's stance on objects put on floor the robot had not seen clear (issue 12), by hand.

``detection_recall`` counts every placed object from its placement; ``detection_recall_on_seen_floor``
counts one put on floor the robot's map had not marked ever-clear only once it moves away or
``min_beams`` of its readings in one scan would have violated the map as it was before it was put
there. The map is a real ``OccupancyGrid`` fed the hand-made scans.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.map.occupancy import GridConfig, OccupancyGrid
from grounding.pipeline import Percepts
from kb.ontology import Percept, Snapshot, Tracker
from ontogeny.experiments.perception import ClearBefore, PerceptionScorer
from sim.sensors import ANGLE_INCREMENT, ANGLE_MIN, Pose
from sim.world import ObjectTruth, Truth

N = 181
BEARINGS = ANGLE_MIN + ANGLE_INCREMENT * np.arange(N)
ROBOT = Pose(0.0, 0.0, 0.0)
ITS_BEAMS = range(87, 94)  # straight ahead
MAP = GridConfig(dense_spacing=4.0 * ANGLE_INCREMENT)
"""These scans are seen from one still spot: the map marks floor out to 4 m clear along one line
(the default, 2.25 m, asks more of floor beyond: these tests are about the scorer)."""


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


def run(scorer: PerceptionScorer, ticks: list[tuple[Percepts, Truth]]) -> OccupancyGrid:
    """Each tick: the map integrates the scan, then the scorer records it (as in a run)."""
    grid = OccupancyGrid(MAP, center=(0.0, 0.0))
    for percepts, truth in ticks:
        grid.update(ROBOT, percepts.ranges, BEARINGS, 8.0)
        scorer.record(percepts, truth, BEARINGS, 8.0, grid)
    return grid


def test_clear_before_is_a_copy_of_the_mark():
    grid = OccupancyGrid(MAP, center=(0.0, 0.0))
    for _ in range(10):
        grid.update(ROBOT, ring(2.0), BEARINGS, 8.0)
    before = ClearBefore.of(grid)
    assert before.violations(np.array([[1.5, 0.0], [1.5, 0.1]])) == 2
    assert before.violations(np.array([[3.0, 0.0], [-1.0, 0.0]])) == 0  # beyond; behind
    assert before.violations(np.array([[1.97, 0.0]])) == 0  # by the ring's occupied cells
    for _ in range(10):
        grid.update(ROBOT, ring(6.0), BEARINGS, 8.0)
    assert grid.ever_clear_at(np.array([[3.0, 0.0]]))[0]
    assert before.violations(np.array([[3.0, 0.0]])) == 0  # the copy kept the map as it was


def test_an_object_put_on_floor_never_seen_clear_counts_on_the_new_figure_once_it_moves():
    near = ring(2.0)  # something 2 m away all round: the floor beyond was never seen clear
    scorer = PerceptionScorer()
    ticks = [tick(k / 10, near, None) for k in range(10)]
    ticks += [tick(k / 10, with_can(near, 3.0), (3.0, 0.0)) for k in range(10, 15)]  # missed
    ticks += [tick(k / 10, with_can(near, 3.2), (3.2, 0.0), 1) for k in range(15, 19)]  # pushed
    run(scorer, ticks)
    score = scorer.score()
    assert score.detection_pairs == 9
    assert score.detection_recall == pytest.approx(4 / 9)  # the old figure counts it all
    assert score.unseen_floor_pairs == 5  # until it moved away from where it was put
    assert score.detection_recall_on_seen_floor == 1.0
    assert score.placed_recall_on_seen_floor == 1.0


def test_an_object_put_where_the_floor_was_seen_clear_counts_at_once():
    far = ring(6.0)  # the floor out to 6 m was seen clear before the placement
    scorer = PerceptionScorer()
    ticks = [tick(k / 10, far, None) for k in range(10)]
    ticks += [tick(k / 10, with_can(far, 3.0), (3.0, 0.0)) for k in range(10, 15)]
    run(scorer, ticks)
    score = scorer.score()
    assert score.unseen_floor_pairs == 0
    assert score.detection_recall_on_seen_floor == score.detection_recall == 0.0


def test_floor_seen_clear_after_the_placement_does_not_count():
    near = ring(2.0)
    scorer = PerceptionScorer()
    ticks = [tick(0.0, near, None)]
    # placed at tick 1 at 3 m; the beams beside it clear the floor around it from then on
    ticks += [tick(k / 10, with_can(ring(6.0), 3.0), (3.0, 0.0)) for k in range(1, 6)]
    run(scorer, ticks)
    score = scorer.score()
    assert score.unseen_floor_pairs == 5
    assert math.isnan(score.detection_recall_on_seen_floor)


def test_without_the_map_nothing_is_left_out():
    scorer = PerceptionScorer()
    for k in range(3):
        percepts, truth = tick(k / 10, ring(2.0), None if k == 0 else (3.0, 0.0))
        scorer.record(percepts, truth, BEARINGS, 8.0)
    score = scorer.score()
    assert score.unseen_floor_pairs == 0
    assert score.detection_recall_on_seen_floor == score.detection_recall


def test_an_object_the_experimenter_moves_onto_floor_never_seen_clear_is_left_out_again():
    scorer = PerceptionScorer()
    far = ring(6.0)
    ticks = [tick(k / 10, far, None) for k in range(10)]  # clear out to 6 m all round
    ticks += [tick(k / 10, with_can(far, 3.0), (3.0, 0.0), 1) for k in range(10, 13)]  # counts
    # moved by the experimenter (a jump) to 7 m, beyond the floor seen clear: not until it moves
    ticks += [tick(k / 10, with_can(ring(8.0), 7.0), (7.0, 0.0)) for k in range(13, 16)]
    run(scorer, ticks)
    score = scorer.score()
    assert score.detection_pairs == 6
    assert score.unseen_floor_pairs == 3
    assert score.detection_recall == 0.5
    assert score.detection_recall_on_seen_floor == 1.0
