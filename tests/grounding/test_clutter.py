"""The static map in `clutter` (issue 3): objects that never move must not become trackers.

Chair legs (2 cm in 5 cm cells) and edge-on faces once wore their cells down to ever-clear; their
readings then turned dynamic for good (13 trackers in 300 s for seed 0, 64 for seed 1). The
scorer counts a tracker on an object at rest since the start as spurious, like one on a wall.
The goal is under 1 per 10,000 scans, as in ``empty-room``.
"""

from __future__ import annotations

import pytest

from grounding.map.occupancy import GridConfig
from grounding.objects.trackers import TrackerConfig
from grounding.pipeline import PerceptionConfig
from ontogeny.experiments.perception import run_perception

SECONDS = 180.0


# Seed 1 kept one until the map's dense_range came down from 4 m to 2.25 m: the robot stands still
# from t = 0 and one leg, 3.2 m away, falls between two beams whose rays clear its cells; within
# 4 m one line sufficed, so the map marked them and, seen from 0.7 m at t = 162 s, the leg's
# readings were dynamic and it became a tracker (32 such trackers under the old map rule, 13 with
# the new map but trackers born from 2 readings; a leg gives 1 to 3). Beyond 2.25 m beams lie
# farther apart than a leg is thick, and floor seen along one line is not enough (``push``'s bin,
# put 2.9 m away, is still found: the recent scans saw its floor clear).
#
# Seed 1's robot pushes the recycle bin 0.107 m at t = 68 s (its faces 4 and 10 cm): the beams that
# watch the push wear the old face's cells below occupied, but the new face a cell or two behind
# keeps them from the vacated mark, so until grounding.objects.motion's through readings it was never
# tracked (recall 0); it is now, and its readings are rightly dynamic: the share below counts the
# readings on what has not moved (walls, furniture, objects at their start pose).
@pytest.mark.parametrize(("seed", "most"), [(0, 0), (1, 0)])
def test_objects_at_rest_get_few_trackers(seed: int, most: int) -> None:
    at_rest = [0, 0]  # dynamic, returned readings on what has not moved
    start: dict[str, tuple[float, ...]] = {}

    def count(_k, percepts, truth) -> None:  # noqa: ANN001 - the tick's Percepts and truth
        if not start:
            start.update({n: tuple(o.pose) for n, o in truth.objects.items()})
        still = {
            n
            for n, o in truth.objects.items()
            if max(abs(a - b) for a, b in zip(o.pose, start[n], strict=True)) < 0.02
        }
        for b, name in enumerate(truth.beam_object):
            if percepts.ranges[b] < 8.0 and (name is None or name in still):
                at_rest[0] += bool(percepts.dynamic[b])
                at_rest[1] += 1

    run = run_perception("clutter", SECONDS, seed=seed, on_tick=count)
    score = run.score
    assert score.ticks >= round(SECONDS / 0.1)
    assert score.spurious_trackers <= most, run.scorer.static_detections
    assert at_rest[0] < 0.01 * at_rest[1]
    if seed == 1:
        assert score.moved_pairs > 300 and score.moved_recall > 0.95  # the bin pushed 0.1 m


def test_the_scorer_counts_trackers_on_objects_at_rest_as_spurious() -> None:
    # The map's old rule (ever-clear on log-odds alone) lets the
    # chair's legs become trackers: the scorer must see them. (Trackers out of view are ended
    # as they were then, out_of_view_ticks=0: kept alive, a leg's tracker comes back with its
    # id and the count of distinct trackers halves.)
    old = PerceptionConfig(
        grid=GridConfig(max_reflection=1.0, min_spread=0.0),
        trackers=TrackerConfig(min_birth_points=2, out_of_view_ticks=0),
    )
    run = run_perception("clutter", SECONDS, seed=1, config=old)
    score = run.score
    assert score.spurious_trackers >= 25
    assert "chair" in {n for c in run.scorer.static_detections.values() for n in c}
    assert score.spurious_trackers_per_10k_scans == 1e4 * score.spurious_trackers / score.ticks
