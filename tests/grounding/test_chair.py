"""A chair pushed by the robot is one tracker (issue 12): its four legs move together rigidly.

In ``random(3)``, seed 0, the babbling robot pushes the chair (four 2 cm legs 0.38 m apart) at
t = 31 s. Each leg is a snapshot of its own (too far from the next to be one cluster); before
trackers that move together were joined, the legs got a tracker each (734 ticks of a second
tracker on the chair in the first 60 s) and over 300 s the chair's tracker switched between them
116 times.
"""

from __future__ import annotations

import pytest

from grounding.objects.trackers import TrackerConfig
from grounding.pipeline import PerceptionConfig
from ontogeny.experiments.perception import run_perception

SECONDS = 60.0


@pytest.mark.slow
def test_a_pushed_chair_is_one_tracker_and_its_legs_are_not_four() -> None:
    run = run_perception("random(3)", SECONDS, seed=0)
    score = run.score
    assert run.scorer.object_trackers["chair"] == [1]  # the oldest leg's tracker, all along
    # the other legs' trackers hold snapshots on it only until the legs have moved together
    # over the join window (about a second)
    assert score.id_switches == 0 and score.duplicate_tracker_ticks <= 20
    assert score.moved_pairs > 200 and score.moved_recall > 0.99
    assert score.spurious_trackers == 0
    # joining off: the legs keep trackers of their own
    legs = run_perception(
        "random(3)", SECONDS, seed=0, config=PerceptionConfig(trackers=TrackerConfig(join_radius=0))
    )
    assert legs.score.duplicate_trackers >= 3 and legs.score.duplicate_tracker_ticks >= 300
