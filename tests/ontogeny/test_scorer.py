"""The perception scorer's stricter figures (issue 12, item 6), on hand-made ticks.

Each tick is built by hand: the truth (where the robot and the objects are, which object each
beam hit) and what perception made of it (snapshots, their trackers, the angle and dist percepts).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.pipeline import Percepts
from kb.ontology import Percept, Snapshot, Tracker
from ontogeny.experiments.perception import PerceptionScorer
from sim.sensors import Pose
from sim.world import ObjectTruth, Truth

N = 181
ROBOT = Pose(0.0, 0.0, 0.0)


def truth(
    t: float,
    objects: dict[str, tuple[float, float]],
    beams: dict[str, range],
    robot: Pose = ROBOT,
) -> Truth:
    """Cylinders (r 0.15 m) at the given centres; ``beams`` names the beams each one takes."""
    beam_object: list[str | None] = [None] * N
    for name, rng in beams.items():
        for i in rng:
            beam_object[i] = name
    return Truth(
        t,
        robot,
        {
            name: ObjectTruth(name, "cylinder", Pose(x, y, 0.0), True, 0.15)
            for name, (x, y) in objects.items()
        },
        tuple(beam_object),
    )


def percepts(t: float, snaps: list[tuple[int, range, tuple[float, float]]]) -> Percepts:
    """Snapshots (tracker, support, centre), each with angle = its mean index and dist = 3 m."""
    snapshots, values = [], []
    for tracker, support, center in snaps:
        snapshots.append(Snapshot(t, tuple(support), center, 0.15, (), tracker))
        values.append(Percept(tracker, t, "angle", float(np.mean(list(support)))))
        values.append(Percept(tracker, t, "dist", 2.85))
    trackers = tuple(Tracker(k, 0.0) for k in sorted({s[0] for s in snaps}))
    return Percepts(
        t, ROBOT, tuple(snapshots), trackers, (), tuple(values), np.zeros(N, bool), np.zeros(N)
    )


AHEAD = {"can": (3.0, 0.0)}
ITS_BEAMS = range(87, 94)  # 3 m ahead, 0.15 m radius: about 6 degrees


def test_a_second_tracker_on_one_object_is_penalised():
    scorer = PerceptionScorer()
    scorer.record(percepts(0.0, []), truth(0.0, {}, {}))  # placed after the start
    for k in range(1, 6):
        scorer.record(
            percepts(k / 10, [(1, range(87, 91), (2.9, -0.05)), (2, range(91, 94), (2.9, 0.05))]),
            truth(k / 10, AHEAD, {"can": ITS_BEAMS}),
        )
    score = scorer.score()
    assert score.detection_recall == 1.0
    assert score.duplicate_trackers == 1 and score.duplicate_tracker_ticks == 5
    assert score.match_precision == pytest.approx(0.5)  # one of the two is the object's


def test_an_object_there_from_the_start_counts_once_it_moves_away():
    scorer = PerceptionScorer()
    for k in range(5):  # at rest: the static world, not scored
        scorer.record(percepts(k / 10, []), truth(k / 10, AHEAD, {"can": ITS_BEAMS}))
    assert scorer.score().detection_pairs == 0
    for k in range(5, 10):  # pushed 0.2 m: now an object to detect, and missed
        scorer.record(percepts(k / 10, []), truth(k / 10, {"can": (3.2, 0.0)}, {"can": ITS_BEAMS}))
    score = scorer.score()
    assert score.detection_pairs == 5 and score.detection_recall == 0.0
    assert score.moved_pairs == 5 and score.moved_recall == 0.0
    assert score.placed_pairs == 0  # the old figure: objects the experimenter placed


def test_reidentification_after_an_occlusion_and_after_leaving_view():
    scorer = PerceptionScorer()
    scorer.record(percepts(0.0, []), truth(0.0, {}, {}))
    timeline = (
        [("seen", 1)] * 3
        + [("hidden", None)] * 2  # in the field of view, but no beam reaches it
        + [("seen", 1)] * 3  # the same tracker again: re-identified
        + [("behind", None)] * 3  # out of the field of view: the robot turned away
        + [("seen", 2)] * 3  # a new tracker: not re-identified
    )
    for k, (state, tracker) in enumerate(timeline, start=1):
        robot = Pose(0.0, 0.0, math.pi) if state == "behind" else ROBOT
        beams = {"can": ITS_BEAMS} if state == "seen" else {}
        snaps = [(tracker, ITS_BEAMS, (3.0, 0.0))] if tracker else []
        scorer.record(percepts(k / 10, snaps), truth(k / 10, AHEAD, beams, robot))
    score = scorer.score()
    assert score.reid_occlusions == 1 and score.reid_after_occlusion_share == 1.0
    assert score.reid_returns == 1 and score.reid_after_return_share == 0.0


def test_the_bearing_error_is_against_the_true_visible_centre():
    for angle_offset, expected in ((0.0, 0.0), (2.0, 2.0)):
        scorer = PerceptionScorer()
        scorer.record(percepts(0.0, []), truth(0.0, {}, {}))
        support = range(88, 93)  # the can's beams, centred on 90 (straight ahead)
        p = percepts(0.1, [(1, support, (3.0, 0.0))])
        p = Percepts(
            p.t,
            p.pose,
            p.snapshots,
            p.trackers,
            (),
            (Percept(1, 0.1, "angle", 90.0 + angle_offset), Percept(1, 0.1, "dist", 2.85)),
            p.dynamic,
            p.ranges,
        )
        scorer.record(p, truth(0.1, AHEAD, {"can": support}))
        score = scorer.score()
        assert score.bearing_err_median_deg == pytest.approx(expected, abs=0.05)
        # the old key keeps its meaning (beam indices), under both names
        assert score.angle_err_median_deg == score.angle_vs_beams_err_median_deg
        assert math.isclose(score.angle_vs_beams_err_median_deg, angle_offset)


def test_a_tracker_on_an_object_nudged_a_few_centimetres_is_no_false_match():
    # random(3), seed 0: a triangle there from the start pushed 6-7 cm is tracked; it need not be
    # detected yet (it moved less than MOVED_AWAY), but it moved (more than MOVED): a snapshot on
    # it is no false match, while one on an object at rest still is
    scorer = PerceptionScorer()
    start = {"can": (3.0, 0.0), "bin": (3.0, 1.5)}
    on_bin = range(112, 118)
    for k in range(3):  # both at rest, a tracker on neither
        scorer.record(percepts(k / 10, []), truth(k / 10, start, {"can": ITS_BEAMS, "bin": on_bin}))
    nudged = {"can": (3.06, 0.0), "bin": (3.0, 1.5)}
    for k in range(3, 8):  # the can pushed 6 cm and tracked; a tracker on the bin at rest too
        snaps = [(1, ITS_BEAMS, (3.0, 0.0)), (2, on_bin, (3.0, 1.5))]
        scorer.record(
            percepts(k / 10, snaps), truth(k / 10, nudged, {"can": ITS_BEAMS, "bin": on_bin})
        )
    score = scorer.score()
    assert score.detection_pairs == 0  # nothing to detect yet
    assert score.match_precision == pytest.approx(0.5)  # the can's snapshots match, the bin's not
    assert score.spurious_trackers == 1  # the bin's tracker: a false detection of the static world
