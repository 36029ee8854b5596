"""Trackers: snapshots associated over time by their circles; a tracker ends without a clear successor.

A live tracker *claims* a new snapshot (c', r') when ``|c - c'| <= max(R, r') + margin * (1 +
missed)``, with c its last snapshot's centre and R its *size*, the largest radius any of its
snapshots had: the new centre lies within the tracker's circle, or the old within the new, give or
take how far an object moves in a tick (the margin widens with each tick the tracker went unseen),
and, when the caller says the pose estimate was corrected this tick (``update``'s ``jump``), as far
as that moved the object's place in the map.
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
  (re-identification by its last place and its size). It comes back seen from any side: the part
  last seen and the part seen next both lie on the object, within its size R of the object's
  centre, so their centres lie up to ``2 R - r`` apart (r: the last snapshot's radius), and that
  replaces R in its claim reach (a claim by that span alone gives way to another tracker's
  claim within its size R, and of several such claims on one snapshot only the nearest
  stands). Its margin does not widen while out of view, and it gives way
  to a tracker seen on the last tick that claims the same snapshot;
- a snapshot that no continuing tracker took starts a new tracker when it has at least
  ``min_birth_points`` readings (default 4: stray readings, and the 1 to 3 readings a thin chair
  leg gives when the map wrongly believes its cell clear, do not make objects; a tracker, once
  born, lives on with fewer), or ``wide_birth_points`` (3) whose circle's radius is at least
  ``wide_birth_radius`` (10 cm): beams lie far apart at range (13 cm at 7.5 m), so an object
  that far gives three readings spread over 25 cm, while a 2 cm leg's lie within a few
  centimetres (at 8 cm, three readings of a pillar's face seen edge-on from 0.7 m, worn clear
  by grazing beams, started a tracker in ``pillars``). Farther still, where neighbouring beams lie
  at least ``far_birth_spacing`` apart at the snapshot (``update``'s ``spacing``), the extent asked
  follows the beams' spacing: ``wide_birth_points`` readings start a tracker when their circle's
  radius is at least ``far_birth_share`` of the spacing per gap between them (half the span of
  readings one beam apart). A 15 cm bucket 5.2 m off gives three readings one beam (9 cm) apart,
  a circle of 9 cm, short of the 10 cm; a 2 cm leg there gives one. The spacing from which this
  holds is a chair leg's thickness (``GridConfig.dense_spacing``, the map's dense range: 2.25 m
  for 1-degree beams), not 7 cm (4 m): a long box 3.5 m off, half hidden by a pillar, showed three
  readings a beam (6 cm) apart, a circle of 8 cm, and went untracked for 12 ticks (``pillars``,
  seed 1).

Trackers that move together rigidly are one object (``join_*``): a chair's four 2 cm legs, 0.38 m
apart, give four snapshots, each too far from the next to be one cluster or one tracker's
fragment, but they move together. Two trackers seen this tick whose displacements over the
ticks both were seen among the last ``join_window`` agree within ``join_tolerance``, each having
moved at least ``join_motion``, and whose snapshots together fit a circle of ``join_radius``, are
joined: the younger ends (``EndReason.MERGE``) and the older continues with the union snapshot
and the union's size, so from then on the fragments rule above keeps the legs one tracker (and a
leg seen with one reading, too few to start a tracker, continues it; its grace is
``joined_grace_ticks``: beams pass between the legs). A tracker's displacement
per tick is the median of its fragments' (each matched to the nearest fragment of its last
tick), so a joined tracker's moves are not confused by legs entering and leaving view. The
paper's tracker follows one object, whose support and shape are all its readings: a chair is one
tracker with four legs' support, not four trackers.

A tracker's size can also be raised from outside (``grow``): the pipeline gives a tracker born
where the map lately released an object's old outline that outline's radius
(``grounding.objects.extent``), so a tracker that has seen only a corner of a wide box claims the rest of
it when it comes back into view.

Ids are 1, 2, ... in order of birth, per ``Trackers`` instance (one per run).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace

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
        far_birth_spacing: m; ... or, where neighbouring beams lie at least this far apart at
            the snapshot (the laser's increment times its range), ...: 3.93 cm, under a chair
            leg's 4 cm, as ``GridConfig.dense_spacing`` (2.25 m for 1-degree beams, the map's
            dense range): beams farther apart than a leg is thick put at most one reading on
            a leg, so three readings a beam apart there are a face;
        far_birth_share: ... whose circle's radius is at least this share of that spacing per
            gap between its readings (0 turns the far rule off).
        join_radius: m; two trackers that move together are joined only when their snapshots
            fit a circle this big (a chair's legs: 0.29 m; 0 turns joining off).
        join_window: the last this many ticks over which their displacements are compared.
        join_motion: m; each must have moved at least this over the ticks compared (objects at
            rest say nothing of being one).
        join_tolerance: m; their displacements over those ticks agree within this.
        joined_grace_ticks: the grace of a joined tracker: an object of parts with gaps
            between them (a chair's legs, 4 cm, between beams 5 cm apart at 3 m) is seen
            through them, so a tick in view without a reading on it is weaker evidence.
        evidence_ticks: birth by evidence over time (0: off): a snapshot too small to start
            a tracker is a candidate; one seen again within ``margin`` of a candidate of the
            last tick adds its readings to the candidate's, and a candidate seen on this many
            consecutive ticks with at least ``evidence_points`` readings in all starts one.
            Only snapshots that span more than a chair leg is thick (their circle's diameter
            at least ``far_birth_spacing``) count: a thin leg the map wrongly believes clear
            gives one to three readings on the same place tick after tick.
        evidence_points: see ``evidence_ticks``.
    """

    margin: float = 0.15
    grace_ticks: int = 1
    min_birth_points: int = 4
    out_of_view_ticks: int = 600
    wide_birth_points: int = 3
    wide_birth_radius: float = 0.1
    far_birth_spacing: float = 2.25 * math.pi / 180.0
    far_birth_share: float = 0.75
    join_radius: float = 0.35
    join_window: int = 10
    join_motion: float = 0.05
    join_tolerance: float = 0.03
    joined_grace_ticks: int = 5
    evidence_ticks: int = 0
    evidence_points: int = 8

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
        if not (self.join_radius >= 0 and self.join_motion >= 0 and self.join_tolerance >= 0):
            raise ConfigurationError(
                "join_radius, join_motion and join_tolerance must be >= 0, actual values: "
                f"{self.join_radius}, {self.join_motion}, {self.join_tolerance}"
            )
        if self.joined_grace_ticks < 0:
            raise ConfigurationError(
                f"joined_grace_ticks must be >= 0, actual value: {self.joined_grace_ticks}"
            )
        if not (self.far_birth_spacing > 0 and self.far_birth_share >= 0):
            raise ConfigurationError(
                "far_birth_spacing must be positive and far_birth_share >= 0, actual values: "
                f"{self.far_birth_spacing}, {self.far_birth_share}"
            )
        if self.join_window < 2:
            raise ConfigurationError(f"join_window must be >= 2, actual value: {self.join_window}")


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
    parts: tuple[tuple[float, float], ...] = ()  # its last snapshot's fragments' centres
    steps: deque[tuple[float, float, float]] = field(default_factory=deque)  # (t, dx, dy)
    joined: bool = False  # others that moved with it joined it: an object of parts


class Trackers:
    """The set of trackers of one run; ``update`` once per tick with that tick's snapshots."""

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()
        self._live: dict[int, _Track] = {}
        self._candidates: list[tuple[float, float, float, int, int]] = []
        """Last tick's snapshots too small to start a tracker (``_by_evidence``)."""
        self._next_id = 1
        self._jump: tuple[float, float, float, float] | None = None
        self.history: list[Tracker] = []
        """Every tracker that ended, in the order they ended."""

    @property
    def alive(self) -> tuple[Tracker, ...]:
        return tuple(track.tracker for track in self._live.values())

    def any_alive(self) -> bool:
        """Whether a tracker is alive (``alive`` without building it)."""
        return bool(self._live)

    def last_snapshots(self) -> list[Snapshot]:
        """The live trackers' most recent snapshots, in the order of ``alive``."""
        return [track.last for track in self._live.values()]

    def out_of_view_snapshots(self) -> list[tuple[Snapshot, float]]:
        """The most recent snapshot and the size of each live tracker that went unseen last
        tick with its place out of view (``out_of_view``), in the order of ``alive``."""
        return [(track.last, track.size) for track in self._live.values() if track.away > 0]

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

    def grow(self, tracker_id: int, radius: float) -> None:
        """Raise a live tracker's size to at least ``radius`` (m): a lower bound of its
        object's extent known otherwise (the outline the map released where its object was
        found: ``grounding.objects.extent``). Its claims, its fragments' fit and its reach follow."""
        track = self._live[tracker_id]
        track.size = max(track.size, float(radius))

    def _claims(
        self, track: _Track, snapshot: Snapshot, span: bool = True, other_side: bool = False
    ) -> bool:
        """Whether a tracker claims a snapshot; out of view, by its object's span (``span``),
        and up to twice its size beyond the part last seen for readings that are dynamic only
        as its object's other side (``other_side``: ``grounding.objects.unseen_floor.other_side``)."""
        (ax, ay), (bx, by) = track.last.center, snapshot.center
        size = track.size
        if span and track.away:  # back into view, seen from another side: anywhere on it
            size = max(size, 2.0 * size - track.last.radius)
        reach = max(size, snapshot.radius) + self.config.margin * (1 + track.missed)
        if self._jump is not None:  # the map frame moved under the objects this tick
            x, y, shift, turn = self._jump
            reach += shift + turn * math.hypot(ax - x, ay - y)
        if other_side and track.away:
            # its object seen from another side: up to twice its size beyond the part last seen
            reach = max(reach, track.last.radius + 2.0 * track.size + self.config.margin)
        return math.hypot(ax - bx, ay - by) <= reach

    def _near_pairs(
        self, ids: list[int], snapshots: tuple[Snapshot, ...], sides: list[bool]
    ) -> list[list[int]]:
        """Per tracker of ``ids``, the snapshots (indices, in order) it may claim: those
        within its largest reach (``_claims``'s, any span or side) and a margin, found over all
        pairs at once; ``_claims`` decides on these alone (a long run keeps hundreds of trackers
        out of view alive, and most pairs are metres apart)."""
        if not ids or not snapshots:
            return [[] for _ in ids]
        m = self.config.margin
        tracks = [self._live[i] for i in ids]
        a = np.array([(*t.last.center, t.size, t.last.radius, t.missed) for t in tracks])
        b = np.array([(*s.center, s.radius) for s in snapshots])
        size = np.maximum(a[:, 2], 2.0 * a[:, 2] - a[:, 3])  # the span's, if away
        side = a[:, 3] + 2.0 * a[:, 2] + m
        reach = np.maximum(size[:, None], b[None, :, 2]) + (m * (1 + a[:, 4]))[:, None]
        reach = np.maximum(reach, side[:, None])
        if self._jump is not None:
            x, y, shift, turn = self._jump
            reach = reach + (shift + turn * np.hypot(a[:, 0] - x, a[:, 1] - y))[:, None]
        dx = a[:, None, 0] - b[None, :, 0]
        dy = a[:, None, 1] - b[None, :, 1]
        close = dx * dx + dy * dy <= (reach * (1 + 1e-9) + 1e-9) ** 2
        return [np.flatnonzero(row).tolist() for row in close]

    def _end(self, track: _Track, reason: EndReason) -> Tracker:
        done = replace(track.tracker, ended=track.last.t, end_reason=reason)
        self.history.append(done)
        return done

    def _claims_of(
        self,
        ids: list[int],
        snapshots: tuple[Snapshot, ...],
        other_side: Callable[[Snapshot], bool] | None = None,
    ) -> tuple[dict[int, list[int]], dict[int, list[int]]]:
        sides = [other_side is not None and other_side(s) for s in snapshots]
        near = self._near_pairs(ids, snapshots, sides)
        claims = {
            i: [
                k for k in near[q] if self._claims(self._live[i], snapshots[k], other_side=sides[k])
            ]
            for q, i in enumerate(ids)
        }
        claimants: dict[int, list[int]] = {k: [] for k in range(len(snapshots))}
        for i in ids:
            for k in claims[i]:
                claimants[k].append(i)
        if all(len(who) < 2 for who in claimants.values()):
            return claims, claimants  # no snapshot claimed twice: none of the rules below drops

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
        # A claim by an out-of-view tracker's span alone gives way to another tracker's
        # claim within its size, and of several such claims only the nearest stands (the
        # two arms of an L tracked apart, both out of view: a reading between them is not two
        # objects merging).
        for k, who in claimants.items():
            if len(who) < 2:
                continue
            by_span = [
                i
                for i in who
                if self._live[i].away
                and not self._claims(self._live[i], snapshots[k], False, sides[k])
            ]
            if by_span and len(by_span) == len(who):
                by_span.remove(min(by_span, key=lambda i: d(i, k)))
            dropped += [(i, k) for i in by_span]
        for i, k in set(dropped):
            claims[i].remove(k)
            claimants[k].remove(i)
        return claims, claimants

    def _fuse(
        self,
        ids: list[int],
        snapshots: tuple[Snapshot, ...],
        other_side: Callable[[Snapshot], bool] | None = None,
    ) -> tuple[
        tuple[tuple[Snapshot, ...], dict[int, list[Snapshot]]] | None,
        tuple[dict[int, list[int]], dict[int, list[int]]] | None,
    ]:
        """Join the fragments of one object: snapshots that only one tracker claims and that
        together still fit its size (grown by the margin). When there is nothing to join, None
        and the claims (``_claims_of``: the snapshots are unchanged, and so are they); else
        the snapshots and, by ``id`` of each joined one, its fragments, and None."""
        claims, claimants = self._claims_of(ids, snapshots, other_side)
        groups = []
        for i in ids:
            mine = claims[i]
            if len(mine) < 2 or any(len(claimants[k]) > 1 for k in mine):
                continue
            track = self._live[i]
            fused = fuse_snapshots([snapshots[k] for k in mine])
            if fused.radius <= track.size + self.config.margin * (1 + track.missed):
                groups.append((mine, fused))
        if not groups:
            return None, (claims, claimants)
        consumed = set().union(*(set(g) for g, _ in groups))
        out = [s for k, s in enumerate(snapshots) if k not in consumed]
        out += [fused for _, fused in groups]
        parts = {id(fused): [snapshots[k] for k in g] for g, fused in groups}
        return (tuple(sorted(out, key=lambda s: s.support[0] if s.support else -1)), parts), None

    def update(
        self,
        t: float,
        snapshots: tuple[Snapshot, ...],
        in_view: Callable[[Snapshot], bool] | None = None,
        spacing: Callable[[Snapshot], float] | None = None,
        other_side: Callable[[Snapshot], bool] | None = None,
        jump: tuple[float, float, float, float] | None = None,
    ) -> TrackerUpdate:
        """Associate this tick's snapshots (taken at time ``t``) with the live trackers.

        The snapshots returned are this tick's, except that the fragments of one tracker's
        object are joined into one snapshot (see ``fuse_snapshots``).

        Args:
            t: the scan's time, s.
            snapshots: its snapshots.
            in_view: whether this scan's beams reach the place of a tracker's last snapshot
                (called with it for the trackers claiming nothing); None: every place is.
            spacing: the distance between neighbouring beams at a snapshot, m (the laser's
                increment times the snapshot's range: ``far_birth_spacing``); None: the far
                rule is off.
            other_side: whether a snapshot's readings are dynamic only as the other side of an
                object out of view (``grounding.objects.unseen_floor.other_side``): a tracker out of
                view claims it up to its last circle grown by twice its size, and it starts
                no tracker; None: no snapshot is.
            jump: (x, y, shift, turn): the robot at (x, y) and the pose estimate's correction
                this tick, ``shift`` m and ``turn`` rad: every object's place moved with it, by
                up to shift + turn x its range, and its tracker reaches that much farther.
                None: no correction.
        """
        previous, self._candidates = self._candidates, []
        self._jump = jump
        if not snapshots and not self._live:
            return _NOTHING
        ids = list(self._live)
        fused, unchanged = self._fuse(ids, snapshots, other_side)
        joined: set[int] = set()  # the ids of the joined snapshots
        fragments: dict[int, list[Snapshot]] = {}
        if fused is not None:
            snapshots, fragments = fused
            joined = set(fragments)
            claims, claimants = self._claims_of(ids, snapshots, other_side)
        else:
            claims, claimants = unchanged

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
                self._step(track, t, fragments.get(id(track.last), [track.last]))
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
                grace = self.config.joined_grace_ticks if track.joined else self.config.grace_ticks
                if track.missed > grace:
                    ended.append(self._end(track, EndReason.NO_SUCCESSOR))
                    del self._live[i]

        started: list[Tracker] = []
        out: list[Snapshot] = []
        for k, snapshot in enumerate(snapshots):
            tid = assigned.get(k)
            mine = not (other_side is not None and other_side(snapshot))
            may = tid is None and mine and self._may_start(snapshot, spacing)
            if tid is None and mine and not may and self.config.evidence_ticks > 0:
                may = self._by_evidence(snapshot, previous)
            if may:
                tid = self._next_id
                self._next_id += 1
                tracker = Tracker(id=tid, started=t)
                self._live[tid] = _Track(tracker, snapshot, size=snapshot.radius)
                started.append(tracker)
            tagged = _tagged(snapshot, tid)
            if tid is not None:
                track = self._live[tid]
                track.last = tagged
                if not track.parts:  # just born
                    track.parts = tuple(p.center for p in fragments.get(id(snapshot), [snapshot]))
            out.append(tagged)
        if self.config.join_radius > 0:
            out = self._join(t, out, ended)
        seen = tuple(sorted(s.tracker for s in out if s.tracker is not None))
        return TrackerUpdate(tuple(out), self.alive, seen, tuple(ended), tuple(started))

    def _step(self, track: _Track, t: float, parts: list[Snapshot]) -> None:
        """Record a tracker's displacement since its last snapshot: the median of its fragments'
        moves, each to the nearest fragment of its last snapshot within the claim reach."""
        now = tuple(p.center for p in parts)
        reach = self.config.margin * (1 + track.missed)
        before = track.parts
        moves = []
        for x, y in now:
            if not before:
                break
            if len(before) == 1:  # the nearest of one (``min`` without its key calls)
                px, py = before[0]
            else:
                px, py = min(before, key=lambda q: (q[0] - x) ** 2 + (q[1] - y) ** 2)
            if math.hypot(x - px, y - py) <= reach:
                moves.append((x - px, y - py))
        track.parts = now
        if moves:
            if len(moves) == 1:  # its median (``_median`` of one value)
                ((dx, dy),) = moves
                track.steps.append((t, float(dx), float(dy)))
            else:
                xs, ys = [m[0] for m in moves], [m[1] for m in moves]
                track.steps.append((t, _median(xs), _median(ys)))
            while len(track.steps) > self.config.join_window:
                track.steps.popleft()

    def _together(self, a: _Track, b: _Track) -> bool:
        """Whether two trackers moved together over the ticks both were seen of their last steps."""
        c = self.config
        sa = {t: (dx, dy) for t, dx, dy in a.steps}
        common = [(sa[t], (dx, dy)) for t, dx, dy in b.steps if t in sa]
        if len(common) < c.join_window // 2:
            return False
        ax = sum(p[0][0] for p in common)
        ay = sum(p[0][1] for p in common)
        bx = sum(p[1][0] for p in common)
        by = sum(p[1][1] for p in common)
        return (
            min(math.hypot(ax, ay), math.hypot(bx, by)) >= c.join_motion
            and math.hypot(ax - bx, ay - by) <= c.join_tolerance
        )

    def _join(self, t: float, out: list[Snapshot], ended: list[Tracker]) -> list[Snapshot]:
        """Join the trackers seen this tick that move together (see the module's docstring):
        the younger ends (``EndReason.MERGE``), the older takes the union snapshot."""
        limit = 2.0 * self.config.join_radius
        while True:
            seen = sorted((s.tracker, k) for k, s in enumerate(out) if s.tracker is not None)
            pair = None
            for n, (ia, ka) in enumerate(seen):
                for ib, kb in seen[n + 1 :]:
                    sa, sb = out[ka], out[kb]
                    if math.dist(sa.center, sb.center) > limit:
                        continue
                    a, b = self._live[ia], self._live[ib]
                    if not self._together(a, b):
                        continue
                    union = fuse_snapshots([sa, sb])
                    if union.radius <= self.config.join_radius:
                        pair = (ia, ka, ib, kb, union)
                        break
                if pair is not None:
                    break
            if pair is None:
                return out
            ia, ka, ib, kb, union = pair
            older, younger = self._live[ia], self._live[ib]
            ended.append(self._end(younger, EndReason.MERGE))
            del self._live[ib]
            union = _tagged(union, ia)
            older.last = union
            older.size = max(older.size, younger.size, union.radius)
            older.parts = older.parts + younger.parts
            older.joined = True
            out = [s for k, s in enumerate(out) if k not in (ka, kb)] + [union]
            out.sort(key=lambda s: s.support[0] if s.support else -1)

    def _by_evidence(
        self, snapshot: Snapshot, previous: list[tuple[float, float, float, int, int]]
    ) -> bool:
        """Whether a snapshot too small to start a tracker does so by the evidence of the
        last ticks (``TrackerConfig.evidence_ticks``; ``previous``: the last tick's
        candidates); else it is one of this tick's, (cx, cy, r, consecutive ticks, readings
        in all)."""
        c = self.config
        if 2.0 * snapshot.radius < c.far_birth_spacing:
            return False  # no wider than a leg: no evidence of an object
        n = len(snapshot.support)
        cx, cy = snapshot.center
        ticks, points = 1, n
        for px, py, pr, pticks, ppoints in previous:
            if math.hypot(cx - px, cy - py) <= snapshot.radius + pr + c.margin:
                ticks, points = max(ticks, pticks + 1), max(points, ppoints + n)
        if ticks >= c.evidence_ticks and points >= c.evidence_points:
            return True
        self._candidates.append((cx, cy, snapshot.radius, ticks, points))
        return False

    def _may_start(
        self, snapshot: Snapshot, spacing: Callable[[Snapshot], float] | None = None
    ) -> bool:
        """Whether a snapshot no tracker took has the readings to start one."""
        n = len(snapshot.support)
        c = self.config
        if n >= c.min_birth_points:
            return True
        if n < c.wide_birth_points:
            return False
        if snapshot.radius >= c.wide_birth_radius:
            return True
        if spacing is None or c.far_birth_share <= 0 or n < 2:
            return False
        s = spacing(snapshot)
        return s >= c.far_birth_spacing and snapshot.radius >= c.far_birth_share * s * (n - 1) / 2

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
    from grounding.objects.snapshots import min_enclosing_circle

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


def _median(values: list[float]) -> float:
    """The median of a few values (numpy's costs microseconds a call; this runs per tracker
    per tick)."""
    v = sorted(values)
    mid = len(v) // 2
    return float(v[mid]) if len(v) % 2 else 0.5 * (v[mid - 1] + v[mid])


def _tagged(snapshot: Snapshot, tracker: int | None) -> Snapshot:
    """The snapshot with its ``tracker`` set: a copy of its fields, not built and checked anew
    (it was checked when it was made; ``dataclasses.replace`` costs several microseconds a call,
    and this is on the per-tick path)."""
    if snapshot.tracker == tracker:
        return snapshot
    tagged = object.__new__(Snapshot)
    fields = getattr(tagged, "__dict__", None)
    if fields is None:  # a Snapshot with slots: build it
        return Snapshot(
            snapshot.t, snapshot.support, snapshot.center, snapshot.radius, snapshot.points,
            tracker,
        )  # fmt: skip
    fields.update(snapshot.__dict__)
    fields["tracker"] = tracker
    return tagged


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
    the circle sees it. A no-return towards it whose two neighbours both read short of the near
    side is a dropout, not a beam through what hides it (``random(2)``, seed 2: one no-return
    through the wide box that hid the small one ended the small box's tracker).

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
    near = d - r - slack
    reach = ranges[lo:hi] >= near
    if not reach.any():
        return False
    if bool(np.any(reach & (ranges[lo:hi] < range_max))):
        return True
    # only no-returns reach it: one between two readings short of the place is a dropout (what
    # a no-return also is: ``GridConfig.l_free_no_return``), not a view through what hides it
    padded = np.concatenate(((range_max,), ranges, (range_max,)))
    sides = (padded[lo:hi] >= near) | (padded[lo + 2 : hi + 2] >= near)
    return bool(np.any(reach & sides))
