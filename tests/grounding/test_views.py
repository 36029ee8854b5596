"""Situated views: the selection rule keeps a view when the robot has moved around the object."""

from __future__ import annotations

import math

import numpy as np

from grounding.shapes.views import ViewConfig, ViewSelector
from kb.ontology import Snapshot
from sim.sensors import Pose


def _offer(selector: ViewSelector, around: float, support=tuple(range(85, 96)), t=0.0) -> bool:
    pose = Pose(2.0 * math.cos(around), 2.0 * math.sin(around), around + math.pi)
    snapshot = Snapshot(t, support, (0.0, 0.0), 0.2, tracker=3)
    return selector.offer(t, pose, snapshot, np.full(181, 2.0))


def test_a_view_is_kept_per_turn_step_around_the_object() -> None:
    selector = ViewSelector(ViewConfig(min_turn=math.radians(14.9), max_views=50))
    kept = [_offer(selector, math.radians(a), t=a) for a in range(0, 360, 5)]
    # Every third offer (15 degrees apart) is kept.
    assert sum(kept) == 24
    assert kept[:4] == [True, False, False, True]
    assert all(v.tracker == 3 for v in selector.views)


def test_views_cut_by_the_field_of_view_or_beside_it_are_not_eligible() -> None:
    selector = ViewSelector()
    assert not _offer(selector, 0.0, support=(0, 1, 2, 3))  # at the scan's right edge
    assert not _offer(selector, 0.0, support=(170, 171, 172, 173))  # 82 degrees left: beside
    assert not _offer(selector, 0.0, support=(90, 91))  # too few readings
    assert _offer(selector, 0.0)


def test_at_most_max_views() -> None:
    selector = ViewSelector(ViewConfig(max_views=4))
    kept = [_offer(selector, math.radians(a)) for a in range(0, 360, 20)]
    assert sum(kept) == 4 and selector.full
    assert [v.tracker for v in selector.of_tracker(9)] == [9] * 4
