"""A new tracker's extent from the outline the map released, and re-entry by the object's span."""

from __future__ import annotations

import math

import pytest

from grounding.map.occupancy import GridConfig, OccupancyGrid
from grounding.objects.extent import ExtentConfig, released_outline
from grounding.objects.trackers import Trackers
from kb.errors import ConfigurationError
from kb.ontology import Snapshot


def snap(t: float, x: float, y: float, r: float = 0.0, n: int = 5) -> Snapshot:
    return Snapshot(t=t, support=tuple(range(80, 80 + n)), center=(x, y), radius=r)


def grid_with_outline(stamp_age: int = 5) -> OccupancyGrid:
    """A map that has just let go of an L of cells: a 0.6 x 0.4 m box's two faces, corner at
    (2.0, 1.0), vacated ``stamp_age`` updates ago."""
    grid = OccupancyGrid(GridConfig(), center=(2.0, 2.0))
    grid.n_updates = 500
    face = [(2.025 + 0.05 * k, 1.025) for k in range(12)]  # cell centres, 0.6 m
    face += [(2.025, 1.025 + 0.05 * k) for k in range(1, 8)]  # and 0.4 m
    cells = grid.world_to_cell(face)
    grid.vacated[cells[:, 0], cells[:, 1]] = grid.n_updates - stamp_age
    return grid


def test_a_tracker_born_beside_a_released_outline_gets_its_radius() -> None:
    grid = grid_with_outline()
    corner = snap(0.0, 2.05, 0.8, r=0.02)  # a 2 cm corner seen 0.2 m from the L's corner
    radius = released_outline(corner, grid)
    # the L's cells span 2.0-2.6 m along x and 1.0-1.4 m along y: the box's circle
    assert radius == pytest.approx(0.5 * math.hypot(0.6, 0.4), abs=0.04)


def test_an_old_or_distant_outline_says_nothing() -> None:
    assert released_outline(snap(0.0, 2.05, 0.8), grid_with_outline(stamp_age=200)) == 0.0
    assert released_outline(snap(0.0, 4.0, 0.5), grid_with_outline()) == 0.0
    assert released_outline(snap(0.0, 2.05, 0.8), grid_with_outline(), ExtentConfig(ticks=0)) == 0.0


def test_the_extent_settings_are_checked() -> None:
    with pytest.raises(ConfigurationError, match="ticks"):
        ExtentConfig(ticks=-1)
    with pytest.raises(ConfigurationError, match="reach and span"):
        ExtentConfig(reach=-0.1)


def _return_from_the_far_side(grow: float) -> tuple[int, ...]:
    """A tracker that saw only a corner point of an object, out of view for 50 ticks, then
    the object's opposite side comes into view 0.55 m off: the ids of that snapshot's tracker."""
    trackers = Trackers()
    out = trackers.update(0.0, (snap(0.0, 1.0, 1.0),))
    tid = out.started[0].id
    if grow:
        trackers.grow(tid, grow)
    for k in range(1, 50):
        trackers.update(0.1 * k, (), in_view=lambda s: False)
    out = trackers.update(5.0, (snap(5.0, 1.45, 0.7, r=0.05),), in_view=lambda s: True)
    return tuple(s.tracker for s in out.snapshots)


def test_out_of_view_a_tracker_with_its_objects_extent_claims_its_far_side() -> None:
    # a 0.3 m object seen at one corner: its far side lies up to 2 x 0.3 m off that corner
    assert _return_from_the_far_side(grow=0.3) == (1,)
    # the corner's own size (0) does not reach it: a second tracker starts (the old fault)
    assert _return_from_the_far_side(grow=0.0) == (2,)


def test_in_view_the_claim_reach_stays_the_size() -> None:
    trackers = Trackers()
    trackers.update(0.0, (snap(0.0, 1.0, 1.0),))
    trackers.grow(1, 0.3)
    out = trackers.update(0.1, (snap(0.1, 1.0, 1.0),))  # seen: away is 0
    out = trackers.update(0.2, (snap(0.2, 1.0, 1.0), snap(0.2, 1.5, 1.3)))
    assert [s.tracker for s in out.snapshots] == [1, 2]  # 0.58 m off: another object


@pytest.mark.slow
def test_random2_seed2_the_wide_box_pushed_away_keeps_one_tracker() -> None:
    """The case of issue 12: a 0.6 x 0.4 m box pushed from beside another surface at 93 s;
    its tracker saw a 3 cm corner. With the released outline's radius its fragments at 103 s
    are one object (they were a split into two trackers, then a merge into a third)."""
    from ontogeny.experiments.perception import run_perception

    run = run_perception("random(2)", 130.0, seed=2)
    assert run.scorer is not None
    assert run.scorer.object_trackers["box-wide"] == [2]
    assert run.score is not None and run.score.duplicate_trackers == 0


def test_span_claims_of_two_trackers_out_of_view_do_not_merge_them() -> None:
    """Two trackers on parts of one object (an L's arms), both out of view: a reading between
    them, within both spans but neither size, continues the nearer; it is no merge."""
    trackers = Trackers()
    trackers.update(0.0, (snap(0.0, 1.0, 1.0, r=0.15), snap(0.0, 1.6, 1.0, r=0.15)))
    trackers.update(0.1, (snap(0.1, 1.0, 1.0, r=0.0), snap(0.1, 1.6, 1.0, r=0.0)))
    for k in range(2, 10):
        trackers.update(0.1 * k, (), in_view=lambda s: False)
    between = snap(1.0, 1.25, 1.2, r=0.0, n=1)  # 0.32 and 0.39 m off: beyond 0.15 + 0.15
    out = trackers.update(1.0, (between,), in_view=lambda s: False)
    assert not out.ended
    assert [s.tracker for s in out.snapshots] == [1]
    assert sorted(t.id for t in out.alive) == [1, 2]
