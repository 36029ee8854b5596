"""Objects on floor the map never saw clear (issue 12): what the robot can still know.

A tracker whose place the edge of the field of view cuts is out of view, not missed: as the robot
turns away, the edge sweeps over the object, and its last snapshot (the part still seen) lies
just inside while the object lies just beyond. Counted as missed, the tracker ended at once, and
the object, seen again later on floor never seen clear (under where it stood before a push),
was absorbed into the map (``random(2)``, seed 2).
"""

from __future__ import annotations

import math

import numpy as np

from grounding.objects.trackers import Trackers, place_in_view
from kb.ontology import Snapshot
from sim.sensors import Pose

BEARINGS = np.radians(np.arange(-90.0, 90.5, 1.0))
CLEAR = np.full(BEARINGS.shape, 8.0)
POSE = (0.0, 0.0, 0.0)


def at(bearing_deg: float, d: float = 2.0, r: float = 0.12, t: float = 0.0) -> Snapshot:
    a = math.radians(bearing_deg)
    return Snapshot(t=t, support=(1, 2, 3, 4), center=(d * math.cos(a), d * math.sin(a)), radius=r)


def test_a_place_the_field_edge_cuts_is_out_of_view():
    assert place_in_view(at(80.0), POSE, CLEAR, BEARINGS, 8.0)
    assert place_in_view(at(-80.0), POSE, CLEAR, BEARINGS, 8.0)
    # 0.12 m at 2 m spans 3.4 degrees each side: past 90 at 87 and beyond
    assert not place_in_view(at(88.0), POSE, CLEAR, BEARINGS, 8.0)
    assert not place_in_view(at(-88.0), POSE, CLEAR, BEARINGS, 8.0)


def test_a_tracker_at_the_field_edge_survives_unseen_and_is_re_identified():
    trackers = Trackers()
    (tid,) = trackers.update(0.0, (at(85.0),)).seen
    turned = (0.0, 0.0, math.radians(-3.0))  # its place now at 88 degrees: across the edge

    def in_view(snapshot: Snapshot) -> bool:
        return place_in_view(snapshot, turned, CLEAR, BEARINGS, 8.0)

    for k in range(1, 30):  # unseen while the edge cuts its place: alive, not missed
        out = trackers.update(k / 10, (), in_view)
        assert tid in {t.id for t in out.alive}
    assert trackers.update(3.0, (at(85.0, t=3.0),)).seen == (tid,)


def _floor_clear_up_to_an_unknown_face():
    """A map whose floor x < 2 m is ever-clear and whose cells from x = 2 m (a cell edge, where
    a face stands that was never mapped) are unknown."""
    from grounding.map.occupancy import OccupancyGrid

    grid = OccupancyGrid(center=(0.0, 0.0))
    xs, ys = np.meshgrid(np.arange(1.0, 2.0, 0.025), np.arange(0.0, 1.5, 0.025))
    grid.mark_ever_clear(np.column_stack((xs.ravel(), ys.ravel())))
    return grid


def _readings(laser: tuple[float, float], points: list[tuple[float, float]]):
    pts = np.array(points, dtype=np.float64)
    return pts, np.hypot(pts[:, 0] - laser[0], pts[:, 1] - laser[1])


def test_a_face_seen_edge_on_just_inside_clear_floor_is_not_dynamic():
    from grounding.objects.snapshots import SnapshotConfig, dynamic_readings
    from tests.grounding.test_snapshots import ProtocolOnly

    grid = _floor_clear_up_to_an_unknown_face()
    along = [(1.993, 0.5 + 0.05 * k) for k in range(5)]  # 7 mm short of the face's cells
    pts, ranges = _readings((1.9, 0.0), along)  # the beams run nearly along the face
    for view in (grid, ProtocolOnly(grid)):
        assert not dynamic_readings(pts, ranges, 8.0, view).any()
    assert dynamic_readings(pts, ranges, 8.0, grid, SnapshotConfig(grazing_deg=0.0)).all()
    # a cell further, clear floor all round: something stands on it
    pts, ranges = _readings((1.9, 0.0), [(1.92, y) for _, y in along])
    assert dynamic_readings(pts, ranges, 8.0, grid).all()
    # seen head-on, the same spots are not grazing: dynamic
    pts, ranges = _readings((0.0, 0.6), [(1.993, 0.58 + 0.012 * k) for k in range(4)])
    assert dynamic_readings(pts, ranges, 8.0, grid).all()


def test_the_rest_of_a_dynamic_face_on_unknown_floor_is_kept_out_of_the_map():
    from grounding.objects.unseen_floor import beside_dynamic

    grid = _floor_clear_up_to_an_unknown_face()  # clear for x < 2 m, unknown beyond
    # a face across x = 2 m seen head-on from (0, 0.6): 2 cm apart, the first four on clear
    # floor (dynamic), the next five on unknown floor, then one 0.3 m on (another surface)
    face = [(1.95, 0.5 + 0.02 * k) for k in range(4)]
    face += [(2.02 + 0.01 * k, 0.58 + 0.02 * k) for k in range(5)]
    face += [(2.4, 0.7)]
    pts, ranges = _readings((0.0, 0.6), face)
    dynamic = np.array([True] * 4 + [False] * 6)
    beside = beside_dynamic(pts, ranges, 8.0, dynamic, grid)
    assert beside.tolist() == [False] * 4 + [True] * 5 + [False]
    # by an occupied cell (a wall the map holds), the rest is the map's: not kept out
    grid.update(Pose(0.0, 0.6, 0.0), np.full(181, 2.06), BEARINGS, 8.0)
    grid.update(Pose(0.0, 0.6, 0.0), np.full(181, 2.06), BEARINGS, 8.0)
    assert not beside_dynamic(pts, ranges, 8.0, dynamic, grid)[4:6].any()
    assert not beside_dynamic(pts, ranges, 8.0, np.zeros(10, bool), grid).any()


def test_a_lone_dynamic_reading_keeps_nothing_out():
    from grounding.objects.unseen_floor import beside_dynamic

    grid = _floor_clear_up_to_an_unknown_face()
    face = [(1.97, 0.56)] + [(2.02 + 0.01 * k, 0.58 + 0.02 * k) for k in range(5)]
    pts, ranges = _readings((0.0, 0.6), face)
    lone = np.array([True] + [False] * 5)  # a thin leg's one reading, not a face
    assert not beside_dynamic(pts, ranges, 8.0, lone, grid).any()


def test_unknown_floor_within_a_live_trackers_reach_is_kept_out_of_the_map():
    from grounding.objects.unseen_floor import near_trackers

    grid = _floor_clear_up_to_an_unknown_face()
    reach = np.array([[1.9, 0.6, 0.5]])  # a tracker last seen at (1.9, 0.6), size 0.12
    pts, ranges = _readings((0.0, 0.6), [(2.3, 0.6), (1.5, 0.6), (2.6, 0.6)])
    # unknown floor within reach; clear floor (the map's own test decides there); out of reach
    assert near_trackers(pts, ranges, 8.0, reach, grid).tolist() == [True, False, False]
    assert not near_trackers(pts, ranges, 8.0, np.zeros((0, 3)), grid).any()


def test_a_tracked_objects_other_side_on_unknown_floor_is_dynamic():
    from grounding.objects.unseen_floor import other_side

    grid = _floor_clear_up_to_an_unknown_face()  # clear for x < 2 m, unknown beyond
    reach = np.array([[1.9, 0.6, 0.5]])  # a tracker out of view, last seen at (1.9, 0.6)
    # a face of three readings on unknown floor within reach, a lone one, one on clear floor
    face = [(2.3, 0.55), (2.3, 0.6), (2.3, 0.65), (1.5, 0.6), (2.35, 0.8), (1.5, 0.3)]
    pts, ranges = _readings((0.0, 0.6), face)
    assert other_side(pts, ranges, 8.0, reach, grid).tolist() == [True] * 3 + [False] * 3
    assert other_side(pts, ranges, 8.0, reach, grid, least=4).sum() == 0
    assert other_side(pts, ranges, 8.0, reach, grid, least=0).sum() == 0
    assert not other_side(pts, ranges, 8.0, np.zeros((0, 3)), grid).any()


def test_a_tracker_out_of_view_claims_its_objects_other_side():
    # pillars, seed 1: a can tracked from below, its last snapshot at its lower-left edge, then
    # out of view; seen again from above, its face 0.58 m from that snapshot's centre stands in
    # a pillar's shadow, on floor the map knows nothing of
    trackers = Trackers()
    (tid,) = trackers.update(0.0, (at(0.0, d=2.0, r=0.18),)).seen
    last = Snapshot(t=0.1, support=(4, 5, 6), center=(2.0, 0.0), radius=0.15)
    assert trackers.update(0.1, (last,)).seen == (tid,)
    trackers.update(0.2, (), lambda s: False)  # out of view: alive, away
    assert trackers.out_of_view(tid)
    far_side = Snapshot(t=0.3, support=(20, 21, 22, 23), center=(2.1, 0.571), radius=0.07)

    def seen_from_another_side(snapshot: Snapshot) -> bool:
        return snapshot.support == far_side.support

    # without the rule the tracker does not reach it, not even by its object's span (0.58 m >
    # max(0.18, 2 * 0.18 - 0.15) + 2 * 0.15: grounding.objects.extent) and a new one starts
    plain = Trackers()
    plain.update(0.0, (at(0.0, d=2.0, r=0.18),))
    plain.update(0.1, (last,))
    plain.update(0.2, (), lambda s: False)
    assert plain.update(0.3, (far_side,)).started
    out = trackers.update(0.3, (far_side,), other_side=seen_from_another_side)
    assert out.seen == (tid,) and not out.started
    # an object's other side no tracker claims starts none: it may be furniture never seen
    alone = Trackers()
    out = alone.update(0.0, (far_side,), other_side=seen_from_another_side)
    assert not out.started and out.snapshots[0].tracker is None
