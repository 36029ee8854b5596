"""Trackers: snapshots associated over time by their circles; a tracker ends without a clear successor.

A live tracker *claims* a new snapshot (c', r') when ``|c - c'| <= max(R, r') + margin * (1 +
missed)``, with c its last snapshot's centre and R its *size*, the largest radius any of its
snapshots had: the new centre lies within the tracker's circle, or the old within the new, give or
take how far an object moves in a tick (the margin widens with each tick the tracker went unseen).
The size, not the last radius, because a snapshot's circle encloses only the part of the object in
view: when part of it leaves view (the edge of the field of view sweeping over it, a face seen
end-on as the robot turns beside it) the visible part shrinks and its centre jumps along the
object, by up to the object's size, while the object itself has not moved.

A cross claim is explained away: a tracker's claim on a snapshot is dropped when the tracker has
a nearer snapshot and the snapshot a nearer tracker (centre distances). Then, per tick:

- a tracker claiming exactly one snapshot that no other tracker claims continues with it;
- a tracker claiming several snapshots that nothing else claims, which together still fit its
  size (grown by the margin), sees one object in fragments (a face seen at a grazing angle, a
  lost beam): they are joined into one snapshot, which does not grow the size (else two people
  who met and walk apart would stay one tracker, its size growing a margin a tick);
- otherwise a tracker claiming several snapshots ends (``EndReason.SPLIT``): which one it is, is
  ambiguous;
- trackers that claim one snapshot together end (``EndReason.MERGE``);
- a tracker claiming nothing is *unseen*; after ``grace_ticks`` unseen ticks in a row it ends
  (``EndReason.NO_SUCCESSOR``). The grace keeps an id through one lost scan (an object at the
  edge of view, a reading near a wall taken as static) and costs nothing in detection latency.
  An ended tracker's ``ended`` is the time it was last seen;
- but only a tick on which its place was *in view* counts against it (``update``'s ``in_view``:
  the scan's beams reach its last circle). A tracker whose place has left the field of view, lies
  beyond range or behind something nearer is *out of view*: nothing says its object has gone, so
  it stays alive, unseen, for up to ``out_of_view_ticks`` such ticks (counted from the last time
  it was seen), and an object that comes back into view where it was keeps its tracker
  (re-identification by its last place and its size). Its claim reach does not widen while out of
  view, and it gives way to a tracker seen on the last tick that claims the same snapshot;
- a snapshot that no continuing tracker took starts a new tracker when it has at least
  ``min_birth_points`` readings (default 4: stray readings, and the 1 to 3 readings a thin chair
  leg gives when the map wrongly believes its cell clear, do not make objects; a tracker, once
  born, lives on with fewer), or ``wide_birth_points`` (3) whose circle's radius is at least
  ``wide_birth_radius`` (10 cm): beams lie far apart at range (13 cm at 7.5 m), so an object
  that far gives three readings spread over 25 cm, while a 2 cm leg's lie within a few
  centimetres (at 8 cm, three readings of a pillar's face seen edge-on from 0.7 m, worn clear
  by grazing beams, started a tracker in ``pillars``).

Ids are 1, 2, ... in order of birth, per ``Trackers`` instance (one per run).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from kb.errors import ConfigurationError
from kb.ontology import EndReason, Snapshot, Tracker


@dataclass(frozen=True)
class TrackerConfig:
    """How snapshots are associated.

    Args:
        margin: metres an object may move between two ticks beyond the circles' radii.
        grace_ticks: ticks a tracker may go unseen before it ends with no successor.
        min_birth_points: readings a snapshot needs to start a tracker.
        out_of_view_ticks: ticks a tracker whose place is out of view may stay alive unseen
            (0: a tick out of view counts like any unseen tick).
        wide_birth_points: ... or this many, when its circle's radius is at least
            ``wide_birth_radius`` (m): a far object (see the module's docstring).
    """

    margin: float = 0.15
    grace_ticks: int = 1
    min_birth_points: int = 4
    out_of_view_ticks: int = 600
    wide_birth_points: int = 3
    wide_birth_radius: float = 0.1

    def __post_init__(self) -> None:
        if not self.margin >= 0:
            raise ConfigurationError(f"margin must be >= 0, actual value: {self.margin}")
        if self.grace_ticks < 0:
            raise ConfigurationError(f"grace_ticks must be >= 0, actual value: {self.grace_ticks}")
        if self.out_of_view_ticks < 0:
            raise ConfigurationError(
                f"out_of_view_ticks must be >= 0, actual value: {self.out_of_view_ticks}"
            )
        if self.min_birth_points < 1:
            raise ConfigurationError(
                f"min_birth_points must be >= 1, actual value: {self.min_birth_points}"
            )
        if self.wide_birth_points < 1 or not self.wide_birth_radius >= 0:
            raise ConfigurationError(
                "wide_birth_points must be >= 1 and wide_birth_radius >= 0, actual values: "
                f"{self.wide_birth_points}, {self.wide_birth_radius}"
            )


@dataclass(frozen=True)
class TrackerUpdate:
    """What one tick did to the trackers.

    Args:
        snapshots: this tick's snapshots, each with ``tracker`` set (None when it started none).
        alive: the trackers alive after this tick, seen or within their grace, by id.
        seen: the ids of the live trackers that have a snapshot this tick.
        ended: the trackers that ended at this tick, with their reason.
        started: the trackers born at this tick.
    """

    snapshots: tuple[Snapshot, ...]
    alive: tuple[Tracker, ...]
    seen: tuple[int, ...]
    ended: tuple[Tracker, ...]
    started: tuple[Tracker, ...]


_NOTHING = TrackerUpdate((), (), (), (), ())


@dataclass
class _Track:
    tracker: Tracker
    last: Snapshot
    missed: int = 0  # unseen ticks in a row with its place in view
    size: float = 0.0  # the largest radius of its snapshots: a lower bound of the object's
    away: int = 0  # unseen ticks since it was last seen with its place out of view


class Trackers:
    """The set of trackers of one run; ``update`` once per tick with that tick's snapshots."""

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()
        self._live: dict[int, _Track] = {}
        self._next_id = 1
        self.history: list[Tracker] = []
        """Every tracker that ended, in the order they ended."""

    @property
    def alive(self) -> tuple[Tracker, ...]:
        return tuple(track.tracker for track in self._live.values())

    def last_snapshot(self, tracker_id: int) -> Snapshot:
        """The most recent snapshot of a live tracker."""
        return self._live[tracker_id].last

    def out_of_view(self, tracker_id: int) -> bool:
        """Whether a live tracker went unseen last tick with its place out of view."""
        return self._live[tracker_id].away > 0

    def size(self, tracker_id: int) -> float:
        """A live tracker's size: the largest radius of its snapshots (a lower bound of its
        object's), m."""
        return self._live[tracker_id].size

    def _claims(self, track: _Track, snapshot: Snapshot) -> bool:
        (ax, ay), (bx, by) = track.last.center, snapshot.center
        reach = max(track.size, snapshot.radius) + self.config.margin * (1 + track.missed)
        return math.hypot(ax - bx, ay - by) <= reach

    def _end(self, track: _Track, reason: EndReason) -> Tracker:
        done = replace(track.tracker, ended=track.last.t, end_reason=reason)
        self.history.append(done)
        return done

    def _claims_of(
        self, ids: list[int], snapshots: tuple[Snapshot, ...]
    ) -> tuple[dict[int, list[int]], dict[int, list[int]]]:
        claims = {
            i: [k for k, s in enumerate(snapshots) if self._claims(self._live[i], s)] for i in ids
        }
        claimants: dict[int, list[int]] = {k: [] for k in range(len(snapshots))}
        for i in ids:
            for k in claims[i]:
                claimants[k].append(i)

        # A cross claim is explained away: tracker i's claim on snapshot k is dropped when i
        # has a nearer snapshot and k a nearer tracker (two objects side by side, each circle
        # reaching the other's snapshot, are not a split and a merge).
        def d(i: int, k: int) -> float:
            (ax, ay), (bx, by) = self._live[i].last.center, snapshots[k].center
            return math.hypot(ax - bx, ay - by)

        dropped = [
            (i, k)
            for i in ids
            for k in claims[i]
            if any(d(i, k2) < d(i, k) for k2 in claims[i] if k2 != k)
            and any(d(i2, k) < d(i, k) for i2 in claimants[k] if i2 != i)
        ]
        # A tracker out of view gives way to one seen on the last tick (an object walking past
        # where another was last seen is the walker).
        dropped += [
            (i, k)
            for k, who in claimants.items()
            if len(who) > 1
            for i in who
            if self._live[i].away and any(not self._live[j].away for j in who)
        ]
        for i, k in set(dropped):
            claims[i].remove(k)
            claimants[k].remove(i)
        return claims, claimants

    def _fuse(self, ids: list[int], snapshots: tuple[Snapshot, ...]) -> tuple[Snapshot, ...] | None:
        """Join the fragments of one object: snapshots that only one tracker claims and that
        together still fit its size (grown by the margin). None when there is nothing to join."""
        claims, claimants = self._claims_of(ids, snapshots)
        groups = []
        for i in ids:
            mine = claims[i]
            if len(mine) < 2 or any(len(claimants[k]) > 1 for k in mine):
                continue
            track = self._live[i]
            fused = fuse_snapshots([snapshots[k] for k in mine])
            if fused.radius <= track.size + self.config.margin * (1 + track.missed):
                groups.append((set(mine), fused))
        if not groups:
            return None
        consumed = set().union(*(g for g, _ in groups))
        out = [s for k, s in enumerate(snapshots) if k not in consumed]
        out += [fused for _, fused in groups]
        return tuple(sorted(out, key=lambda s: s.support[0] if s.support else -1))

    def update(
        self,
        t: float,
        snapshots: tuple[Snapshot, ...],
        in_view: Callable[[Snapshot], bool] | None = None,
    ) -> TrackerUpdate:
        """Associate this tick's snapshots (taken at time ``t``) with the live trackers.

        The snapshots returned are this tick's, except that the fragments of one tracker's
        object are joined into one snapshot (see ``fuse_snapshots``).

        Args:
            t: the scan's time, s.
            snapshots: its snapshots.
            in_view: whether this scan's beams reach the place of a tracker's last snapshot
                (called with it for the trackers claiming nothing); None: every place is.
        """
        if not snapshots and not self._live:
            return _NOTHING
        ids = list(self._live)
        fused = self._fuse(ids, snapshots)
        joined: set[int] = set()  # the ids of the joined snapshots
        if fused is not None:
            joined = {id(s) for s in fused} - {id(s) for s in snapshots}
            snapshots = fused
        claims, claimants = self._claims_of(ids, snapshots)

        ended: list[Tracker] = []
        assigned: dict[int, int] = {}  # snapshot index -> tracker id
        for i in ids:
            track = self._live[i]
            mine = claims[i]
            if len(mine) > 1:
                ended.append(self._end(track, EndReason.SPLIT))
                del self._live[i]
            elif len(mine) == 1 and len(claimants[mine[0]]) > 1:
                ended.append(self._end(track, EndReason.MERGE))
                del self._live[i]
            elif len(mine) == 1:
                assigned[mine[0]] = i
                track.last = snapshots[mine[0]]
                track.missed = track.away = 0
                if id(track.last) not in joined:
                    # joined fragments fit the size give or take the margin: letting them grow
                    # it would let two objects that walk apart stay one, a margin a tick
                    track.size = max(track.size, track.last.radius)
            elif in_view is not None and not in_view(track.last):
                track.away += 1  # out of view: no evidence that its object has gone
                if track.away > self.config.out_of_view_ticks:
                    ended.append(self._end(track, EndReason.NO_SUCCESSOR))
                    del self._live[i]
            else:
                track.missed += 1
                if track.missed > self.config.grace_ticks:
                    ended.append(self._end(track, EndReason.NO_SUCCESSOR))
                    del self._live[i]

        started: list[Tracker] = []
        out: list[Snapshot] = []
        for k, snapshot in enumerate(snapshots):
            tid = assigned.get(k)
            if tid is None and self._may_start(snapshot):
                tid = self._next_id
                self._next_id += 1
                tracker = Tracker(id=tid, started=t)
                self._live[tid] = _Track(tracker, snapshot, size=snapshot.radius)
                started.append(tracker)
            tagged = _tagged(snapshot, tid)
            if tid is not None:
                self._live[tid].last = tagged
            out.append(tagged)
        seen = tuple(sorted(s.tracker for s in out if s.tracker is not None))
        return TrackerUpdate(tuple(out), self.alive, seen, tuple(ended), tuple(started))

    def _may_start(self, snapshot: Snapshot) -> bool:
        """Whether a snapshot no tracker took has the readings to start one."""
        n = len(snapshot.support)
        c = self.config
        return n >= c.min_birth_points or (
            n >= c.wide_birth_points and snapshot.radius >= c.wide_birth_radius
        )

    def finish(self, t: float) -> tuple[Tracker, ...]:
        """End every live tracker with ``EndReason.END_OF_RUN`` at time ``t``; return them."""
        done = []
        for track in self._live.values():
            tracker = replace(track.tracker, ended=t, end_reason=EndReason.END_OF_RUN)
            self.history.append(tracker)
            done.append(tracker)
        self._live.clear()
        return tuple(done)


def fuse_snapshots(parts: list[Snapshot]) -> Snapshot:
    """One snapshot from several of the same time: the union support, its enclosing circle.

    Points come from the parts' ``points``; a part without points contributes the four
    extreme points of its circle.
    """
    from grounding.snapshots import min_enclosing_circle

    order = sorted(parts, key=lambda s: s.support[0] if s.support else -1)
    support: list[int] = []
    points: list[tuple[float, float]] = []
    for part in order:
        support.extend(part.support)
        if part.points:
            points.extend(part.points)
        else:
            (x, y), r = part.center, part.radius
            points.extend(((x - r, y), (x + r, y), (x, y - r), (x, y + r)))
    cx, cy, r = min_enclosing_circle(np.array(points, dtype=np.float64))
    keyed = sorted(zip(support, points, strict=False)) if len(support) == len(points) else None
    return Snapshot(
        t=order[0].t,
        support=tuple(sorted(support)),
        center=(cx, cy),
        radius=r,
        points=tuple(p for _, p in keyed) if keyed else (),
    )


def _tagged(snapshot: Snapshot, tracker: int | None) -> Snapshot:
    # dataclasses.replace costs several microseconds a call; this is on the per-tick path.
    if snapshot.tracker == tracker:
        return snapshot
    return Snapshot(
        snapshot.t, snapshot.support, snapshot.center, snapshot.radius, snapshot.points, tracker
    )


def place_in_view(
    snapshot: Snapshot,
    pose: tuple[float, float, float],
    ranges: np.ndarray,
    bearings: np.ndarray,
    range_max: float,
    slack: float = 0.1,
) -> bool:
    """Whether a scan's beams reach the place of a snapshot (its circle): its absence is evidence.

    The place is out of view when its circle lies outside the field of view, even in part (the
    edge of the field cuts it: the object may lie just beyond the edge, as a robot turning away
    sweeps the edge over it), or beyond ``range_max``, or when every beam towards it reads more
    than ``slack`` short of the circle's near side (something nearer hides it). A laser inside
    the circle sees it.

    Args:
        snapshot: the snapshot (a tracker's last), in the map frame.
        pose: the laser's pose in the map frame.
        ranges: the scan's cleaned ranges, m (no-returns read ``range_max`` or more).
        bearings: the beams' bearings about the heading, rad, ascending.
        range_max: the laser's range, m.
        slack: m; a beam this far short of the near side still reaches it.
    """
    (cx, cy), r = snapshot.center, snapshot.radius
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    d = math.hypot(cx - x, cy - y)
    if d <= r:
        return True
    if d - r >= range_max:
        return False
    bearing = math.atan2(cy - y, cx - x) - th
    bearing = (bearing + math.pi) % (2.0 * math.pi) - math.pi
    half = math.asin(min(1.0, r / d))
    if bearing - half < bearings[0] or bearing + half > bearings[-1]:
        return False  # the field's edge cuts the place: its absence is no evidence
    lo = int(np.searchsorted(bearings, bearing - half, side="left"))
    hi = int(np.searchsorted(bearings, bearing + half, side="right"))
    if hi <= lo:  # no beam within the circle's extent: the nearest one, if any lies near
        k = int(np.clip(np.searchsorted(bearings, bearing), 0, len(bearings) - 1))
        step = float(bearings[1] - bearings[0]) if len(bearings) > 1 else math.pi
        if abs(float(bearings[k]) - bearing) > step:
            return False
        lo, hi = k, k + 1
    return bool(np.any(ranges[lo:hi] >= d - r - slack))
