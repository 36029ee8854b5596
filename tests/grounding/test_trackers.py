"""Tracker association, birth and the three ways a tracker ends, on hand-made snapshots."""

from __future__ import annotations

import math

import pytest

from grounding.objects.trackers import TrackerConfig, Trackers
from kb.errors import ConfigurationError
from kb.ontology import EndReason, Snapshot


def snap(
    t: float, x: float, y: float = 0.0, r: float = 0.2, n: int = 5, first: int = 80
) -> Snapshot:
    return Snapshot(t=t, support=tuple(range(first, first + n)), center=(x, y), radius=r)


def test_a_moving_object_keeps_its_id_and_a_new_one_gets_the_next() -> None:
    trackers = Trackers()
    out = trackers.update(0.0, (snap(0.0, 1.0),))
    assert [s.tracker for s in out.snapshots] == [1]
    assert [t.id for t in out.started] == [1]
    for k in range(1, 20):  # 0.5 m/s, 5 cm per tick
        out = trackers.update(k * 0.1, (snap(k * 0.1, 1.0 + 0.05 * k),))
        assert [s.tracker for s in out.snapshots] == [1]
        assert not out.started and not out.ended
    out = trackers.update(2.0, (snap(2.0, 1.95), snap(2.0, -2.0, first=10)))
    assert [s.tracker for s in out.snapshots] == [1, 2]
    assert [t.id for t in out.alive] == [1, 2] and out.seen == (1, 2)
    assert trackers.last_snapshot(2).center == (-2.0, 0.0)


def test_no_successor_after_the_grace() -> None:
    trackers = Trackers(TrackerConfig(grace_ticks=1))
    trackers.update(0.0, (snap(0.0, 1.0),))
    trackers.update(0.1, (snap(0.1, 1.0),))
    out = trackers.update(0.2, ())  # unseen once: still alive
    assert [t.id for t in out.alive] == [1] and out.seen == () and not out.ended
    out = trackers.update(0.3, ())
    assert [(t.id, t.ended, t.end_reason) for t in out.ended] == [(1, 0.1, EndReason.NO_SUCCESSOR)]
    assert out.alive == ()
    assert trackers.history == list(out.ended)


def test_grace_bridges_one_lost_scan() -> None:
    trackers = Trackers()
    trackers.update(0.0, (snap(0.0, 1.0),))
    trackers.update(0.1, ())
    out = trackers.update(0.2, (snap(0.2, 1.1),))  # moved 10 cm over two ticks
    assert [s.tracker for s in out.snapshots] == [1]


def test_without_grace_a_lost_scan_ends_the_tracker() -> None:
    trackers = Trackers(TrackerConfig(grace_ticks=0))
    trackers.update(0.0, (snap(0.0, 1.0),))
    out = trackers.update(0.1, ())
    assert [t.end_reason for t in out.ended] == [EndReason.NO_SUCCESSOR]


def test_a_jump_beyond_the_margin_is_a_new_tracker() -> None:
    trackers = Trackers(TrackerConfig(margin=0.1, grace_ticks=0))
    trackers.update(0.0, (snap(0.0, 1.0, r=0.1),))
    out = trackers.update(0.1, (snap(0.1, 1.25, r=0.1),))  # 0.25 > 0.1 + 0.1
    assert [t.end_reason for t in out.ended] == [EndReason.NO_SUCCESSOR]
    assert [s.tracker for s in out.snapshots] == [2]


def test_the_visible_part_may_jump_along_the_object_within_its_size() -> None:
    # Seed 5 of the 600 s recycle-bin run, t = 532.9 s: the robot turns beside the bin (0.4 x
    # 0.3 m) at the edge of its view; the part in view shrinks to the near end, then to the far
    # end of a face seen end-on: the centre jumps 0.26 m, beyond the last radius + margin.
    trackers = Trackers(TrackerConfig(min_birth_points=1))  # hand-drawn, small snapshots
    trackers.update(0.0, (snap(0.0, 2.6, 2.0, r=0.2, n=30, first=0),))  # the bin in full view
    trackers.update(0.1, (snap(0.1, 2.521, 2.202, r=0.043, n=6, first=0),))
    out = trackers.update(0.2, (snap(0.2, 2.758, 2.097, r=0.085, n=2, first=0),))
    assert out.ended == () and out.started == ()
    assert [s.tracker for s in out.snapshots] == [1]
    out = trackers.update(0.3, (snap(0.3, 2.486, 2.218, r=0.021, n=4, first=0),))
    assert [s.tracker for s in out.snapshots] == [1]
    # The size is what it has been seen to be, no more: a tracker only ever seen small does not
    # reach as far.
    small = Trackers(TrackerConfig(min_birth_points=1))
    small.update(0.0, (snap(0.0, 2.521, 2.202, r=0.043, n=6, first=0),))
    out = small.update(0.1, (snap(0.1, 2.758, 2.097, r=0.085, n=2, first=0),))
    assert [s.tracker for s in out.snapshots] == [2]


def test_split_ends_the_tracker_and_both_parts_are_new() -> None:
    trackers = Trackers()
    trackers.update(0.0, (snap(0.0, 1.0, r=0.2),))
    # Both parts are within reach of the old circle, but together too big for it.
    out = trackers.update(0.1, (snap(0.1, 0.7, r=0.1, first=60), snap(0.1, 1.3, r=0.1, first=100)))
    assert [(t.id, t.end_reason) for t in out.ended] == [(1, EndReason.SPLIT)]
    assert [s.tracker for s in out.snapshots] == [2, 3]


def test_fragments_of_one_object_are_joined() -> None:
    trackers = Trackers(TrackerConfig(min_birth_points=1))  # hand-drawn, small snapshots
    whole = Snapshot(0.0, (40, 41, 42), (2.0, 0.0), 0.15, ((2.0, -0.15), (2.0, 0.0), (2.0, 0.15)))
    trackers.update(0.0, (whole,))
    face = Snapshot(0.1, (40, 41, 42), (2.0, 0.0), 0.15, ((2.0, -0.15), (2.0, 0.0), (2.0, 0.15)))
    graze = Snapshot(0.1, (44,), (2.2, 0.15), 0.0, ((2.2, 0.15),))
    out = trackers.update(0.1, (face, graze))
    assert not out.ended and not out.started
    assert len(out.snapshots) == 1
    joined = out.snapshots[0]
    assert joined.tracker == 1 and joined.support == (40, 41, 42, 44)
    assert joined.points[-1] == (2.2, 0.15)
    assert joined.radius == pytest.approx(0.5 * math.dist((2.0, -0.15), (2.2, 0.15)))


def test_cross_claims_of_neighbours_are_explained_away() -> None:
    # Two objects side by side: the small one's circle reaches the big one's snapshot too.
    trackers = Trackers()
    trackers.update(
        0.0, (snap(0.0, 3.13, 1.83, r=0.07, first=0), snap(0.0, 3.34, 2.16, r=0.2, first=5))
    )
    out = trackers.update(
        0.1, (snap(0.1, 3.07, 1.81, r=0.1, first=0), snap(0.1, 3.34, 2.11, r=0.24, first=6))
    )
    assert out.ended == () and out.started == ()
    assert [s.tracker for s in out.snapshots] == [1, 2]


def test_merge_ends_both_and_the_union_is_new() -> None:
    trackers = Trackers()
    trackers.update(0.0, (snap(0.0, 0.8, r=0.1, first=60), snap(0.0, 1.2, r=0.1, first=100)))
    out = trackers.update(0.1, (snap(0.1, 1.0, r=0.35, n=40, first=60),))
    assert sorted((t.id, t.end_reason) for t in out.ended) == [
        (1, EndReason.MERGE),
        (2, EndReason.MERGE),
    ]
    assert [s.tracker for s in out.snapshots] == [3]


def test_tiny_snapshots_start_nothing_but_continue_a_tracker() -> None:
    trackers = Trackers(TrackerConfig(min_birth_points=2))
    out = trackers.update(0.0, (snap(0.0, 1.0, r=0.0, n=1),))
    assert out.snapshots[0].tracker is None and out.alive == ()
    trackers.update(0.1, (snap(0.1, 1.0),))
    out = trackers.update(0.2, (snap(0.2, 1.0, r=0.0, n=1),))
    assert out.snapshots[0].tracker == 1  # the first tracker ever born


def test_finish_ends_the_live_ones() -> None:
    trackers = Trackers()
    trackers.update(0.0, (snap(0.0, 1.0), snap(0.0, 3.0, first=10)))
    done = trackers.finish(7.5)
    assert [(t.id, t.ended, t.end_reason) for t in done] == [
        (1, 7.5, EndReason.END_OF_RUN),
        (2, 7.5, EndReason.END_OF_RUN),
    ]
    assert trackers.alive == ()


def test_config_rules() -> None:
    with pytest.raises(ValueError, match="grace_ticks must be >= 0, actual value: -1"):
        TrackerConfig(grace_ticks=-1)


def test_a_tracker_out_of_view_keeps_its_id_until_its_object_returns() -> None:
    trackers = Trackers(TrackerConfig(grace_ticks=1, out_of_view_ticks=50))
    trackers.update(0.0, (snap(0.0, 1.0),))
    for k in range(1, 30):  # its place has left the field of view: no evidence it has gone
        out = trackers.update(0.1 * k, (), in_view=lambda s: False)
        assert [t.id for t in out.alive] == [1] and not out.ended
    out = trackers.update(3.0, (snap(3.0, 1.05, n=2),), in_view=lambda s: False)
    assert [s.tracker for s in out.snapshots] == [1], "back in view: the same tracker"
    assert not out.started


def test_a_tracker_unseen_where_its_place_is_in_view_ends_after_the_grace() -> None:
    trackers = Trackers(TrackerConfig(grace_ticks=1))
    trackers.update(0.0, (snap(0.0, 1.0),))
    trackers.update(0.1, (), in_view=lambda s: True)
    out = trackers.update(0.2, (), in_view=lambda s: True)
    assert [t.end_reason for t in out.ended] == [EndReason.NO_SUCCESSOR]


def test_a_tracker_out_of_view_ends_after_out_of_view_ticks() -> None:
    trackers = Trackers(TrackerConfig(out_of_view_ticks=3))
    trackers.update(0.0, (snap(0.0, 1.0),))
    ended = [trackers.update(0.1 * k, (), in_view=lambda s: False).ended for k in range(1, 6)]
    assert [len(e) for e in ended] == [0, 0, 0, 1, 0]


def test_a_tracker_out_of_view_gives_way_to_one_seen_last_tick() -> None:
    trackers = Trackers(TrackerConfig(out_of_view_ticks=50))
    trackers.update(0.0, (snap(0.0, 1.0), snap(0.0, 3.0, first=10)))
    # tracker 1 is hidden; tracker 2 walks to where 1 was last seen
    for k, x in enumerate((2.8, 2.6, 2.4, 2.2, 2.0, 1.8, 1.6, 1.4, 1.2), start=1):
        out = trackers.update(0.1 * k, (snap(0.1 * k, x, first=10),), in_view=lambda s: False)
        assert [s.tracker for s in out.snapshots] == [2] and not out.ended


def test_place_in_view() -> None:
    import numpy as np

    from grounding.objects.trackers import place_in_view

    bearings = np.radians(np.arange(-90.0, 90.5, 1.0))
    clear = np.full(bearings.shape, 8.0)
    ahead = Snapshot(t=0.0, support=(1,), center=(2.0, 0.0), radius=0.2)
    behind = Snapshot(t=0.0, support=(1,), center=(-2.0, 0.0), radius=0.2)
    far = Snapshot(t=0.0, support=(1,), center=(9.0, 0.0), radius=0.2)
    pose = (0.0, 0.0, 0.0)
    assert place_in_view(ahead, pose, clear, bearings, 8.0)
    assert not place_in_view(behind, pose, clear, bearings, 8.0)
    assert not place_in_view(far, pose, clear, bearings, 8.0)
    hidden = clear.copy()
    hidden[80:101] = 1.0  # something at 1 m hides the place at 2 m
    assert not place_in_view(ahead, pose, hidden, bearings, 8.0)
    corner = Snapshot(t=0.0, support=(1,), center=(2.0, 0.0), radius=0.0)
    dropout = hidden.copy()
    dropout[90] = 8.0  # one no-return amid the readings at 1 m: a dropout, not a view through
    assert not place_in_view(corner, pose, dropout, bearings, 8.0)
    assert not place_in_view(ahead, pose, dropout, bearings, 8.0)
    gap = dropout.copy()
    gap[91] = 8.0  # two side by side: a gap the beams see through
    assert place_in_view(corner, pose, gap, bearings, 8.0)
    with pytest.raises(Exception, match="out_of_view_ticks"):
        TrackerConfig(out_of_view_ticks=-1)


LEGS = ((0.0, 0.0), (0.38, 0.0), (0.0, 0.38), (0.38, 0.38))


def legs(t: float, dx: float, seen=LEGS) -> tuple[Snapshot, ...]:
    """A chair's legs at time t, moved dx along x: four small snapshots 0.38 m apart."""
    return tuple(
        Snapshot(
            t=t,
            support=tuple(range(20 * k, 20 * k + 4)),
            center=(2.0 + x + dx, 1.0 + y),
            radius=0.015,
            points=((2.0 + x + dx - 0.015, 1.0 + y), (2.0 + x + dx + 0.015, 1.0 + y)),
        )
        for k, (x, y) in enumerate(LEGS)
        if (x, y) in seen
    )


def test_trackers_that_move_together_rigidly_are_joined_into_one() -> None:
    # a chair pushed 2 cm a tick: four legs, four trackers at first, one once they have moved
    # together over the join window; the oldest keeps its id, the others end as merged
    trackers = Trackers()
    ended = []
    for k in range(15):
        out = trackers.update(0.1 * k, legs(0.1 * k, 0.02 * k))
        ended += out.ended
    assert [t.id for t in trackers.alive] == [1]
    assert sorted(t.id for t in ended) == [2, 3, 4]
    assert {t.end_reason for t in ended} == {EndReason.MERGE}
    assert len(out.snapshots) == 1 and len(out.snapshots[0].support) == 16
    # one leg in view (one reading, too few to start a tracker) continues the chair's tracker
    one = legs(1.5, 0.3, seen=LEGS[1:2])
    one = (Snapshot(1.5, (20,), one[0].center, 0.0, (one[0].center,)),)
    out = trackers.update(1.5, one)
    assert [s.tracker for s in out.snapshots] == [1]
    # beams pass between the legs: a few ticks in view with nothing on it are its grace
    for k in range(5):
        assert trackers.update(1.6 + 0.1 * k, ()).ended == ()
    assert [t.id for t in trackers.update(2.1, ()).ended] == [1]


def test_trackers_at_rest_or_moving_apart_are_not_joined() -> None:
    still = Trackers()
    for k in range(15):
        still.update(0.1 * k, legs(0.1 * k, 0.0))
    assert len(still.alive) == 4  # at rest: nothing says the four are one
    apart = Trackers()
    for k in range(15):  # two objects 0.38 m apart, each moving 2 cm a tick, one along x, one y
        a, b = legs(0.1 * k, 0.0, seen=LEGS[:2])
        a = Snapshot(a.t, a.support, (a.center[0] + 0.02 * k, a.center[1]), a.radius)
        b = Snapshot(b.t, b.support, (b.center[0], b.center[1] + 0.02 * k), b.radius)
        apart.update(0.1 * k, (a, b))
    assert len(apart.alive) == 2
    off = Trackers(TrackerConfig(join_radius=0.0))
    for k in range(15):
        off.update(0.1 * k, legs(0.1 * k, 0.02 * k))
    assert len(off.alive) == 4


def test_join_rules() -> None:
    with pytest.raises(ConfigurationError, match="join_window"):
        TrackerConfig(join_window=1)
    with pytest.raises(ConfigurationError, match="join_radius"):
        TrackerConfig(join_radius=-0.1)


def test_birth_by_evidence_over_time() -> None:
    # two readings a tick at one place, 4 cm apart: too few to start a tracker in one scan;
    # with the evidence over three ticks (at least 6 readings in all) they start one on the
    # third tick; 2 cm apart (a chair leg), never
    def ticks(trackers: Trackers, places: list[float], r: float = 0.02) -> list[int]:
        return [
            len(trackers.update(0.1 * k, (snap(0.1 * k, x, 0.0, r, n=2, first=50),)).started)
            for k, x in enumerate(places)
        ]

    still = [2.0] * 4
    assert ticks(Trackers(), still) == [0, 0, 0, 0]
    evidence = TrackerConfig(evidence_ticks=3, evidence_points=6)
    assert ticks(Trackers(evidence), still) == [1 if k == 2 else 0 for k in range(4)][:3] + [0]
    assert ticks(Trackers(evidence), still, r=0.01) == [0, 0, 0, 0]
    # readings that jump about (a metre a tick) are no one place's evidence
    assert ticks(Trackers(evidence), [2.0, 3.0, 4.0, 5.0]) == [0, 0, 0, 0]
    # a tick without them starts the count again
    gone = Trackers(evidence)
    gone.update(0.0, (snap(0.0, 2.0, 0.0, 0.02, n=2, first=50),))
    gone.update(0.1, (snap(0.1, 2.0, 0.0, 0.02, n=2, first=50),))
    gone.update(0.2, ())
    assert ticks(gone, [2.0, 2.0]) == [0, 0]


def test_the_claims_found_over_all_pairs_at_once_are_those_of_every_pair() -> None:
    # many trackers, some out of view (their span and other side reach farther), many
    # snapshots: the pairs kept for ``_claims`` hold every claim ``_claims`` makes
    import numpy as np

    rng = np.random.default_rng(4)
    trackers = Trackers()
    places = rng.uniform((0, 0, 0.05), (20, 20, 0.5), (40, 3))
    trackers.update(0.0, tuple(snap(0.0, x, y, r) for x, y, r in places))
    for track in list(trackers._live.values())[::3]:
        track.away, track.missed, track.size = 5, 2, track.size * 1.7
    ids = list(trackers._live)
    near_them = places[rng.integers(0, 40, 60), :2] + rng.normal(0, 0.5, (60, 2))
    shots = tuple(
        snap(0.1, x, y, r) for (x, y), r in zip(near_them, rng.uniform(0.05, 0.3, 60), strict=True)
    )
    sides = [bool(b) for b in rng.random(len(shots)) < 0.3]
    near = trackers._near_pairs(ids, shots, sides)
    every = [
        [k for k, s in enumerate(shots) if trackers._claims(trackers._live[i], s, True, sides[k])]
        for i in ids
    ]
    assert sum(map(len, every)) > 30  # the claims are many ...
    assert all(set(e) <= set(n) for e, n in zip(every, near, strict=True))  # ... all kept
    assert sum(map(len, near)) < 0.2 * len(ids) * len(shots)  # ... and most pairs are not


def test_a_tracker_reaches_as_far_as_the_pose_correction_moved_its_object() -> None:
    # the robot at the origin; the pose estimate turned 6 degrees this tick, so an object 3 m
    # off seems to move 31 cm, beyond the margin: with the correction its tracker claims it
    shifted = (3.0 * math.cos(0.1), 3.0 * math.sin(0.1))
    for jump, same in ((None, False), ((0.0, 0.0, 0.0, 0.1), True)):
        trackers = Trackers()
        trackers.update(0.0, (snap(0.0, 3.0, 0.0, r=0.1),))
        out = trackers.update(0.1, (snap(0.1, *shifted, r=0.1),), jump=jump)
        assert (out.snapshots[0].tracker == 1) is same
