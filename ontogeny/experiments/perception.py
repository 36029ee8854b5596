"""Scoring a perception run against the simulator's ground truth (evaluation only: it reads truth).

Per tick, ``PerceptionScorer.record`` takes what perception made of the frame (``Percepts``) and
what the simulator knows (``World.truth()``, whose ``beam_object`` names the object each beam hit).
The figures (``PerceptionScore``):

- a snapshot *belongs* to the object that more than half of its support beams hit (else to none);
  an object *has a tracker* at a tick when a tracked snapshot belongs to it, and its tracker is the
  one whose snapshot holds most of its beams;
- ``detection_recall``: over (object, tick) pairs with at least ``min_beams`` beams on the object,
  the share that have a tracker. Objects the experimenter placed during the run count, and an
  object there from the start counts once it has moved ``MOVED_AWAY`` from where it was (pushed,
  walking, moved by the experimenter); until then it is part of the static world the robot maps
  (the paper's premise: an object is noticed when it moves into space once seen clear);
  ``placed_recall`` and ``moved_recall`` split it into the two;
- ``detection_recall_on_seen_floor``: the same, but an object the experimenter puts on floor the
  robot had not seen clear counts, like one present from t = 0, only once it moves away or
  ``min_beams`` of its readings in one scan would have violated the static map as the robot had
  it before the object was put there (until then, from the robot's side, it is furniture that
  was always there: the static world's premise); ``placed_recall_on_seen_floor`` over the placed
  objects; ``unseen_floor_pairs``, how many pairs of ``detection_recall`` it leaves out. The map
  is the robot's own (the run's grid is passed to ``record``; ``ClearBefore`` keeps its
  ever-clear mark and occupied cells as they were at the tick before the placement, and the
  test is ``grounding.objects.snapshots.dynamic_readings``'), so a map that marks less floor clear
  leaves more out: read ``unseen_floor_pairs`` beside it;
- placements: an object that appears (absent or not present, then present) with at least
  ``min_beams`` beams on it; its latency is the ticks until it has a tracker;
- ``spurious_trackers``: trackers none of whose snapshots ever belonged to an object that had
  moved: an object there from the start that has not moved since (by more than ``MOVED``) is part
  of the static world, and a tracker on it is a false detection against the static map just
  like one on a wall (an object placed by the experimenter has moved into view);
- ``id_switches``: changes of an object's tracker between consecutive ticks on which it has one,
  within a stretch of ticks in which it stays in view (at least ``min_beams`` beams each tick)
  and is not moved by the experimenter (a jump of more than ``TELEPORT`` in a tick);
- ``duplicate_trackers``: trackers that held a snapshot belonging to an object at a tick when
  another tracker was the object's (a second tracker on one object); ``duplicate_tracker_ticks``
  counts those (tracker, tick) pairs;
- re-identification: a gap is a run of ticks an object is out of view between a tick it had a
  tracker and the next tick it has one; after an *occlusion* (its centre stayed within the laser's
  field of view and range all the gap long) or a *return* into view (it left the field of view),
  ``reid_after_occlusion_share`` / ``reid_after_return_share`` are the shares of gaps after which
  its tracker is the one before (``reid_occlusions``, ``reid_returns``: how many gaps);
- matching by distance (``MATCH``, 0.5 m, centre to true centre, greedy nearest first, one
  snapshot per object, over the objects that moved at all: placed, or strayed ``MOVED`` from
  where they were at the start): ``match_recall`` over the pairs of ``detection_recall``,
  ``match_precision`` over tracked snapshots (a snapshot on an object nudged by less than
  ``MOVED_AWAY`` is no false match: the object is no longer the static world, the spurious
  trackers' rule, though it need not be detected yet); ``people_recall`` and
  ``people_precision`` for the scenario's walkers (precision over the tracked snapshots not on
  another object);
- percept accuracy, on the (object, tick) pairs that have a tracker: ``angle_vs_beams_*``
  compares the angle percept (a bearing in degrees, 90 ahead: on the default laser the mean
  support index, Eq 6) with the mean bearing of the beams truth says hit the object (segmentation
  agreement; its old keys ``angle_within_1deg_share`` and ``angle_err_median_deg`` are kept),
  ``bearing_err_*`` with the bearing of the object's true visible centre (the mean of the
  noise-free points of its outline those beams hit, from the true robot pose); ``dist`` against
  the least noise-free range to the object over those beams (cast against the object's own
  outline from the true robot pose);
- localization: distance and heading error of the pose estimate against the true robot pose.
"""

from __future__ import annotations

import math
import time
from collections import Counter, defaultdict
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from os import PathLike
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from grounding.pipeline import Perception, PerceptionConfig, Percepts
from kb.errors import PerceptionError
from kb.ontology import Tracker
from sim.sensors import Pose, wrap_angle

if TYPE_CHECKING:
    from sim.objects import ObjectKind

MIN_BEAMS = 3
TELEPORT = 0.3
"""m in one tick: faster than anything the robot pushes; the experimenter moved the object."""
MOVED = 0.02
"""m, or rad of turn: an object there from the start that has strayed this far from its first
pose has moved (pushed, walked, or moved by the experimenter); until then it is part of the
static world, and from then on it counts as an object to detect."""
MOVED_AWAY = 0.1
"""m: an object there from the start counts as one to detect once it has strayed this far from
its first pose (two map cells: its faces then stand in space the map saw clear); a nudge of a
few centimetres leaves it in the cells the map holds occupied, where no reading can violate the
static map."""
MATCH = 0.5
"""m: a tracked snapshot matches an object when its centre is this near the object's true centre
(the walking-people figures)."""


@dataclass(frozen=True)
class PerceptionScore:
    """The accuracy figures of one run (see the module's docstring for their definitions)."""

    ticks: int
    detection_pairs: int
    detection_recall: float
    placements: int
    placement_latency_max_ticks: float
    trackers_total: int
    spurious_trackers: int
    spurious_trackers_per_10k_scans: float
    id_switches: int
    angle_within_1deg_share: float
    """The old name of ``angle_vs_beams_within_1deg_share``."""
    dist_within_2cm_share: float
    angle_err_median_deg: float
    """The old name of ``angle_vs_beams_err_median_deg``."""
    dist_err_median_m: float
    loc_err_median_m: float
    loc_err_max_m: float
    head_err_median_deg: float
    head_err_max_deg: float
    angle_vs_beams_within_1deg_share: float = math.nan
    angle_vs_beams_err_median_deg: float = math.nan
    bearing_err_median_deg: float = math.nan
    bearing_err_p95_deg: float = math.nan
    bearing_within_1deg_share: float = math.nan
    duplicate_trackers: int = 0
    duplicate_tracker_ticks: int = 0
    reid_occlusions: int = 0
    reid_after_occlusion_share: float = math.nan
    reid_returns: int = 0
    reid_after_return_share: float = math.nan
    match_recall: float = math.nan
    match_precision: float = math.nan
    placed_pairs: int = 0
    placed_recall: float = math.nan
    """``detection_recall`` over the objects the experimenter placed (its old definition)."""
    moved_pairs: int = 0
    moved_recall: float = math.nan
    """``detection_recall`` over the objects there from the start, once moved away (pushed by
    the robot, walking)."""
    people_pairs: int = 0
    people_recall: float = math.nan
    people_precision: float = math.nan
    unseen_floor_pairs: int = 0
    """Pairs of ``detection_recall`` left out of ``detection_recall_on_seen_floor``: an object
    put on floor the laser never crossed, not yet moved away nor seen where the floor was."""
    detection_recall_on_seen_floor: float = math.nan
    placed_recall_on_seen_floor: float = math.nan

    def as_dict(self) -> dict[str, float | int | None]:
        """The figures as a JSON-ready dict (NaN, for "nothing to measure", becomes None)."""
        out: dict[str, float | int | None] = {}
        for key, value in asdict(self).items():
            out[key] = None if isinstance(value, float) and not math.isfinite(value) else value
        return out


def _median(values: list[float]) -> float:
    return float(np.median(values)) if values else math.nan


def _ratio(part: int, whole: int) -> float:
    return part / whole if whole else math.nan


def _share(values: list[bool]) -> float:
    return float(np.mean(values)) if values else math.nan


def object_ranges(
    kind: str | ObjectKind,
    pose: tuple[float, float, float],
    robot: tuple[float, float, float],
    bearings: np.ndarray,
) -> np.ndarray:
    """Noise-free ranges from the robot to one object's outline along each beam (inf: a miss).

    ``kind`` is an ``ObjectKind`` (a scenario's, ``Scenario.kind(name)``) or a catalogue name.
    """
    from sim.lidar import cast_rays
    from sim.objects import KINDS

    k = KINDS[kind] if isinstance(kind, str) else kind
    frame = Pose(*pose)
    segments = []
    for poly in k.polygons:
        pts = [tuple(p) for p in frame.to_world(poly).tolist()]
        for a, b in zip(pts, pts[1:] + pts[:1], strict=True):
            segments.append((*a, *b))
    circles = [(*frame.to_world([(cx, cy)])[0].tolist(), r) for cx, cy, r in k.circles]
    far = 1e3
    ranges, hit = cast_rays(
        float(robot[0]),
        float(robot[1]),
        float(robot[2]),
        np.ascontiguousarray(bearings, dtype=np.float64),
        np.array(segments, dtype=np.float64).reshape(-1, 4),
        np.array(circles, dtype=np.float64).reshape(-1, 3),
        far,
    )
    return np.where(hit >= 0, ranges, np.inf)


@dataclass
class _ObjectTick:
    beams: tuple[int, ...]
    tracker: int | None
    x: float
    y: float
    in_field: bool = True  # its centre within the laser's field of view and range
    initial: bool = False  # there from the start (counted once it moved away)
    unseen_floor: bool = False  # put on floor never crossed, not yet moved nor seen on seen floor


class ClearBefore(NamedTuple):
    """The robot's static map as it was at one tick (copies): its ever-clear mark and occupancy."""

    ever_clear: np.ndarray
    occupied: np.ndarray
    xmin: float
    ymin: float
    resolution: float

    @classmethod
    def of(cls, grid: Any) -> ClearBefore:
        """Copies of an ``OccupancyGrid``'s mark and occupied cells."""
        xmin, ymin = grid.origin
        return cls(
            np.array(grid.ever_clear, dtype=bool),
            np.asarray(grid.occupied(), dtype=bool).copy(),
            float(xmin),
            float(ymin),
            float(grid.resolution),
        )

    def violations(self, xy: np.ndarray, margin_cells: int = 1) -> int:
        """How many of the points (k, 2) violate this map: their cell ever-clear and no cell
        within ``margin_cells`` occupied (``grounding.objects.snapshots.dynamic_readings``' test)."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        i = np.floor((xy[:, 0] - self.xmin) / self.resolution).astype(np.int64)
        j = np.floor((xy[:, 1] - self.ymin) / self.resolution).astype(np.int64)
        nx, ny = self.ever_clear.shape
        count = 0
        for ci, cj in zip(i.tolist(), j.tolist(), strict=True):
            if not (0 <= ci < nx and 0 <= cj < ny and self.ever_clear[ci, cj]):
                continue
            near = self.occupied[
                max(ci - margin_cells, 0) : ci + margin_cells + 1,
                max(cj - margin_cells, 0) : cj + margin_cells + 1,
            ]
            count += not near.any()
        return count


class PerceptionScorer:
    """Accumulates a run's ticks and scores them; ``record`` once per tick, then ``score``.

    Args:
        min_beams: an object counts as in view at a tick with at least this many beams on it.
        kinds: the objects' kinds by name (``Scenario.kinds``); None: the catalogue's.
    """

    def __init__(
        self, min_beams: int = MIN_BEAMS, kinds: Mapping[str, ObjectKind] | None = None
    ) -> None:
        self.min_beams = min_beams
        self.kinds = kinds
        self.ticks = 0
        self._initial: set[str] = set()  # objects there from the start: part of the static world
        self._at_rest: dict[str, tuple[float, float, float]] = {}  # ... and never moved: pose
        self._first: dict[str, tuple[float, float]] = {}  # ... where they were at the start
        self._moved_away: set[str] = set()  # ... and those that have moved MOVED_AWAY from it
        self._present: dict[str, bool] = {}
        self._clear: ClearBefore | None = None  # the robot's ever-clear mark a tick ago
        # put by the experimenter and not yet seen on floor seen clear: (x, y, the mark before)
        self._put: dict[str, tuple[float, float, ClearBefore]] = {}
        self._last_xy: dict[str, tuple[float, float]] = {}
        self._history: dict[str, list[tuple[int, _ObjectTick]]] = defaultdict(list)
        self._tracker_objects: dict[int, Counter[str]] = defaultdict(Counter)
        self._trackers_seen: set[int] = set()
        self._pending: dict[str, int] = {}  # name -> tick of its placement, until detected
        self.latencies: list[int] = []
        self.missed_placements: list[tuple[str, int]] = []
        self.ended: dict[int, Tracker] = {}
        self._angle_err: list[float] = []
        self._dist_err: list[float] = []
        self._bearing_err: list[float] = []
        self._loc_err: list[float] = []
        self._head_err: list[float] = []
        self._duplicates: set[int] = set()
        self._duplicate_ticks = 0
        self._match_pairs = self._matched = 0
        self._people_pairs = self._people_matched = 0
        self._tracked_snaps = self._tracked_matched = 0
        self._people_snaps = self._people_snaps_matched = 0
        self.true_dist: list[float] = []
        self.dist_signed: list[tuple[float, int, str, int]] = []
        self.object_trackers: dict[str, list[int]] = defaultdict(list)
        """Each object's trackers in order of first association."""
        self.static_detections: dict[int, Counter[str]] = defaultdict(Counter)
        """Per tracker, its snapshots on objects at rest since the start (by object)."""

    def record(
        self,
        percepts: Percepts,
        truth: Any,
        bearings: np.ndarray | None = None,
        range_max: float | None = None,
        grid: Any = None,
    ) -> None:
        """Score one tick: perception's output and the simulator's truth at the same time.

        ``bearings`` are the beams' bearings about the heading (rad), from the frame's scan
        (``LaserScan.bearings()``); None means the default laser layout (``sim.sensors``).
        ``range_max`` (m, default ``sim.sensors.RANGE_MAX``) bounds the field of view that tells
        an occlusion from an object out of view. ``grid`` is the run's map
        (``OccupancyGrid``) after this tick: its ever-clear mark tells the floor the robot had
        seen clear (``detection_recall_on_seen_floor``); None leaves nothing out of that figure.
        """
        from sim.sensors import RANGE_MAX

        k = self.ticks
        self.ticks += 1
        robot = truth.robot
        est = percepts.pose
        self._loc_err.append(math.hypot(est[0] - robot[0], est[1] - robot[1]))
        self._head_err.append(abs(math.degrees(wrap_angle(est[2] - robot[2]))))
        for tracker in percepts.ended:
            self.ended[tracker.id] = tracker
        beam_object = truth.beam_object
        bearings = _bearings(len(beam_object), bearings)
        reach = float(RANGE_MAX if range_max is None else range_max)

        for name, obj in truth.objects.items():
            rest = self._at_rest.get(name)
            if k == 0 and obj.present:
                self._at_rest[name] = (obj.pose[0], obj.pose[1], obj.pose[2])
                self._first[name] = (obj.pose[0], obj.pose[1])
            first = self._first.get(name)
            if (
                first is not None
                and name not in self._moved_away
                and (not obj.present or math.dist(first, (obj.pose[0], obj.pose[1])) > MOVED_AWAY)
            ):
                self._moved_away.add(name)
            if (
                k > 0
                and rest is not None
                and (
                    not obj.present
                    or math.hypot(obj.pose[0] - rest[0], obj.pose[1] - rest[1]) > MOVED
                    or abs(wrap_angle(obj.pose[2] - rest[2])) > MOVED
                )
            ):
                del self._at_rest[name]  # moved or taken away: no longer the static world

        beams_of: dict[str, list[int]] = defaultdict(list)
        for i, name in enumerate(beam_object):
            if name is not None:
                beams_of[name].append(i)

        # Which object each tracked snapshot belongs to.
        best: dict[str, tuple[int, int]] = {}  # object -> (overlap, tracker)
        on_object: dict[str, set[int]] = defaultdict(set)
        tracked = []
        for snap in percepts.snapshots:
            if snap.tracker is None:
                continue
            tracked.append(snap)
            self._trackers_seen.add(snap.tracker)
            names = Counter(beam_object[i] for i in snap.support)
            name, count = names.most_common(1)[0]
            if name is None or 2 * count <= len(snap.support):
                continue
            if name in self._at_rest:
                self.static_detections[snap.tracker][name] += 1
                continue  # a false detection against the static world, as on a wall
            self._tracker_objects[snap.tracker][name] += 1
            on_object[name].add(snap.tracker)
            if name not in best or count > best[name][0]:
                best[name] = (count, snap.tracker)
        for name, trackers in on_object.items():
            extra = trackers - {best[name][1]}
            self._duplicate_ticks += len(extra)  # a second tracker on one object
            self._duplicates |= extra

        values: dict[int, dict[str, object]] = defaultdict(dict)
        for p in percepts.percepts:
            if p.subject is not None:
                values[p.subject][p.name] = p.value

        # Matching by distance (the walking-people figures): each object that has moved at all
        # and each tracked snapshot pair up greedily, nearest first, within MATCH; a second
        # snapshot on one object stays unmatched. Recall is over the objects that count (placed,
        # or moved away); a snapshot matched to one that moved less (a nudge of a few cm, more
        # than MOVED: no longer the static world) is no false match either.
        counted = {
            name: obj
            for name, obj in truth.objects.items()
            if obj.present and (name not in self._first or name in self._moved_away)
        }
        movers = {
            name: obj
            for name, obj in truth.objects.items()
            if obj.present and name not in self._at_rest
        }
        pairs = sorted(
            (math.dist(s.center, (o.pose[0], o.pose[1])), si, name)
            for si, s in enumerate(tracked)
            for name, o in movers.items()
        )
        snap_of: dict[str, int] = {}
        used: set[int] = set()
        for d, si, name in pairs:
            if d > MATCH:
                break
            if si in used or name in snap_of:
                continue
            used.add(si)
            snap_of[name] = si
        self._tracked_snaps += len(tracked)
        self._tracked_matched += len(used)
        if any(o.walking for o in truth.objects.values()):
            # precision on people: the tracked snapshots not on another object that counts
            on_people = sum(1 for name in snap_of if truth.objects[name].walking)
            self._people_snaps += len(tracked) - (len(snap_of) - on_people)
            self._people_snaps_matched += on_people
        for name in counted:
            if len(beams_of.get(name, ())) >= self.min_beams:
                hit = name in snap_of
                self._match_pairs += 1
                self._matched += hit
                if truth.objects[name].walking:
                    self._people_pairs += 1
                    self._people_matched += hit

        ranges = np.asarray(percepts.ranges, dtype=np.float64)
        for name, obj in truth.objects.items():
            present = bool(obj.present)
            placed_now = present and not self._present.get(name, False) and k > 0
            self._present[name] = present
            if k == 0 and present:
                self._initial.add(name)
            if not present:
                self._initial.discard(name)  # once taken away, its next placement counts
                self._pending.pop(name, None)
                self._put.pop(name, None)
                self._last_xy.pop(name, None)
                continue
            xy = (float(obj.pose[0]), float(obj.pose[1]))
            last_xy = self._last_xy.get(name)
            self._last_xy[name] = xy
            if name in self._initial and name not in self._moved_away:
                continue  # the static world, until it moves away
            beams = tuple(beams_of.get(name, ()))
            put_now = placed_now or (last_xy is not None and math.dist(last_xy, xy) > TELEPORT)
            if put_now and self._clear is not None:
                self._put[name] = (*xy, self._clear)  # put there by the experimenter
            if name in self._put:
                px, py, before = self._put[name]
                ends = None
                if beams:  # its readings, where the robot puts them
                    along = float(est[2]) + bearings[list(beams)]
                    r = ranges[list(beams)]
                    ends = np.column_stack((est[0] + r * np.cos(along), est[1] + r * np.sin(along)))
                if math.dist((px, py), xy) > MOVED_AWAY or (
                    ends is not None and before.violations(ends) >= self.min_beams
                ):
                    del self._put[name]  # it moved, or shows itself on floor seen clear
            tracker = best[name][1] if name in best else None
            if placed_now and len(beams) >= self.min_beams:
                self._pending[name] = k
            if name in self._pending and tracker is not None:
                self.latencies.append(k - self._pending.pop(name))
            elif name in self._pending and k - self._pending[name] > 10:
                self.missed_placements.append((name, self._pending.pop(name)))
            rel = Pose(*robot).relative(Pose(obj.pose[0], obj.pose[1], 0.0))
            in_field = (
                math.hypot(rel.x, rel.y) < reach
                and bearings[0] <= math.atan2(rel.y, rel.x) <= bearings[-1]
            )
            self._history[name].append(
                (
                    k,
                    _ObjectTick(
                        beams,
                        tracker,
                        obj.pose[0],
                        obj.pose[1],
                        in_field,
                        name in self._initial,
                        name in self._put,
                    ),
                )
            )
            if tracker is not None and tracker not in self.object_trackers[name]:
                self.object_trackers[name].append(tracker)
            if tracker is not None and len(beams) >= self.min_beams:
                v = values[tracker]
                # angle is a bearing in degrees, 90 ahead (the mean index on the default laser)
                along = bearings[list(beams)]
                true_angle = 90.0 + math.degrees(float(np.mean(along)))
                self._angle_err.append(abs(float(v["angle"]) - true_angle))
                true_r = object_ranges(
                    obj.kind if self.kinds is None else self.kinds[obj.kind],
                    tuple(obj.pose),
                    tuple(robot),
                    along,
                )
                self.true_dist.append(float(np.min(true_r)))
                self._dist_err.append(abs(float(v["dist"]) - float(np.min(true_r))))
                self.dist_signed.append(
                    (float(v["dist"]) - float(np.min(true_r)), len(beams), name, k)
                )
                seen = np.isfinite(true_r)
                if seen.any():
                    # the true visible centre: the mean of the outline's points the beams hit
                    r, b = true_r[seen], along[seen]
                    cx, cy = float(np.mean(r * np.cos(b))), float(np.mean(r * np.sin(b)))
                    true_bearing = math.atan2(cy, cx)
                    # the angle percept is a bearing in degrees with 90 ahead (for the default
                    # laser, the mean support index)
                    estimated = math.radians(float(v["angle"]) - 90.0)
                    self._bearing_err.append(
                        abs(math.degrees(wrap_angle(estimated - true_bearing)))
                    )
        if grid is not None:  # the mark as it is after this tick, for objects put there later
            self._clear = ClearBefore.of(grid)

    def _reidentification(self) -> tuple[int, int, int, int]:
        """(occlusions, re-identified after them, returns into view, re-identified after them).

        A gap is a run of ticks an object is out of view (fewer than ``min_beams`` beams) between
        a tick it had a tracker and the first tick after it has one again, with no move by the
        experimenter in it; an occlusion when its centre stayed within the laser's field of view
        and range all the gap long (something hid it), else a return into view. It is
        re-identified when the tracker after the gap is the one before.
        """
        occl = occl_ok = back = back_ok = 0
        for ticks in self._history.values():
            last: int | None = None  # tracker on the last in-view tick
            gap = False
            hidden = True
            prev: _ObjectTick | None = None
            prev_k: int | None = None
            for k, ot in ticks:
                if prev is not None and (
                    prev_k != k - 1 or math.dist((prev.x, prev.y), (ot.x, ot.y)) > TELEPORT
                ):
                    last, gap, hidden = None, False, True  # moved or taken away: a new object
                prev, prev_k = ot, k
                in_view = len(ot.beams) >= self.min_beams
                if not in_view:
                    if last is not None:
                        gap = True
                        hidden = hidden and ot.in_field
                    continue
                if ot.tracker is None:
                    continue
                if gap and last is not None:
                    same = ot.tracker == last
                    if hidden:
                        occl += 1
                        occl_ok += same
                    else:
                        back += 1
                        back_ok += same
                last, gap, hidden = ot.tracker, False, True
        return occl, occl_ok, back, back_ok

    def score(self) -> PerceptionScore:
        """The run's figures so far."""
        pairs = detected = switches = 0
        by_origin = {True: [0, 0], False: [0, 0]}  # initial? -> [pairs, detected]
        seen_floor = {True: [0, 0], False: [0, 0]}  # the same, on seen floor (or moved)
        unseen = 0
        for ticks in self._history.values():
            prev_k, prev_tracker, prev_xy = None, None, None
            for k, ot in ticks:
                in_view = len(ot.beams) >= self.min_beams
                if in_view:
                    pairs += 1
                    detected += ot.tracker is not None
                    by_origin[ot.initial][0] += 1
                    by_origin[ot.initial][1] += ot.tracker is not None
                    if ot.unseen_floor:
                        unseen += 1
                    else:
                        seen_floor[ot.initial][0] += 1
                        seen_floor[ot.initial][1] += ot.tracker is not None
                jumped = prev_xy is not None and math.dist(prev_xy, (ot.x, ot.y)) > TELEPORT
                prev_xy = (ot.x, ot.y)
                if not in_view or prev_k is None or k != prev_k + 1 or jumped:
                    prev_tracker = None
                if in_view and ot.tracker is not None:
                    if prev_tracker is not None and ot.tracker != prev_tracker:
                        switches += 1
                    prev_tracker = ot.tracker
                prev_k = k if in_view else None
        spurious = sum(1 for t in self._trackers_seen if not self._tracker_objects.get(t))
        total = len(self._trackers_seen)
        latency = (
            math.inf
            if self.missed_placements
            else (float(max(self.latencies)) if self.latencies else math.nan)
        )
        occl, occl_ok, back, back_ok = self._reidentification()
        angle_share = _share([e <= 1.0 for e in self._angle_err])
        angle_median = _median(self._angle_err)
        return PerceptionScore(
            ticks=self.ticks,
            detection_pairs=pairs,
            detection_recall=detected / pairs if pairs else math.nan,
            placements=len(self.latencies) + len(self.missed_placements),
            placement_latency_max_ticks=latency,
            trackers_total=total,
            spurious_trackers=spurious,
            spurious_trackers_per_10k_scans=1e4 * spurious / self.ticks if self.ticks else math.nan,
            id_switches=switches,
            angle_within_1deg_share=angle_share,
            dist_within_2cm_share=_share([e <= 0.02 for e in self._dist_err]),
            angle_err_median_deg=angle_median,
            dist_err_median_m=_median(self._dist_err),
            loc_err_median_m=_median(self._loc_err),
            loc_err_max_m=max(self._loc_err) if self._loc_err else math.nan,
            head_err_median_deg=_median(self._head_err),
            head_err_max_deg=max(self._head_err) if self._head_err else math.nan,
            angle_vs_beams_within_1deg_share=angle_share,
            angle_vs_beams_err_median_deg=angle_median,
            bearing_err_median_deg=_median(self._bearing_err),
            bearing_err_p95_deg=(
                float(np.percentile(self._bearing_err, 95)) if self._bearing_err else math.nan
            ),
            bearing_within_1deg_share=_share([e <= 1.0 for e in self._bearing_err]),
            duplicate_trackers=len(self._duplicates),
            duplicate_tracker_ticks=self._duplicate_ticks,
            reid_occlusions=occl,
            reid_after_occlusion_share=occl_ok / occl if occl else math.nan,
            reid_returns=back,
            reid_after_return_share=back_ok / back if back else math.nan,
            match_recall=self._matched / self._match_pairs if self._match_pairs else math.nan,
            match_precision=(
                self._tracked_matched / self._tracked_snaps if self._tracked_snaps else math.nan
            ),
            placed_pairs=by_origin[False][0],
            placed_recall=(
                by_origin[False][1] / by_origin[False][0] if by_origin[False][0] else math.nan
            ),
            moved_pairs=by_origin[True][0],
            moved_recall=by_origin[True][1] / by_origin[True][0]
            if by_origin[True][0]
            else math.nan,
            unseen_floor_pairs=unseen,
            detection_recall_on_seen_floor=_ratio(
                seen_floor[True][1] + seen_floor[False][1],
                seen_floor[True][0] + seen_floor[False][0],
            ),
            placed_recall_on_seen_floor=_ratio(seen_floor[False][1], seen_floor[False][0]),
            people_pairs=self._people_pairs,
            people_recall=(
                self._people_matched / self._people_pairs if self._people_pairs else math.nan
            ),
            people_precision=(
                self._people_snaps_matched / self._people_snaps if self._people_snaps else math.nan
            ),
        )


def _bearings(n: int, bearings: np.ndarray | None) -> np.ndarray:
    """The scan's bearings, checked against the truth's beam count; the default layout if None."""
    if bearings is None:
        from sim.sensors import ANGLE_INCREMENT, ANGLE_MIN

        bearings = ANGLE_MIN + ANGLE_INCREMENT * np.arange(n, dtype=np.float64)
    if len(bearings) != n:
        raise PerceptionError(
            f"bearings must have one entry per beam of the truth ({n}), actual count: "
            f"{len(bearings)}"
        )
    return np.asarray(bearings, dtype=np.float64)


@dataclass
class PerceptionRun:
    """A run of the perception pipeline (babbling in the simulator, or a log), with its score.

    ``score`` is None for a log (no truth); ``true`` is then empty (0, 3).
    """

    source: str
    score: PerceptionScore | None
    trackers: tuple[Tracker, ...]
    estimated: np.ndarray
    true: np.ndarray
    odometry: np.ndarray
    last: Percepts
    perception: Perception
    scorer: PerceptionScorer | None
    seconds_wall: float
    frames: list[Percepts] = field(default_factory=list)
    dynamic_readings: int = 0
    returned_readings: int = 0
    consistency: float | None = None
    """The share of static readings within one cell of an occupied cell of the map as it was
    before their scan (``grounding.map.consistency.ConsistencyMeter``), when measured."""

    @property
    def ticks(self) -> int:
        return int(self.estimated.shape[0])

    @property
    def dynamic_share(self) -> float:
        """The share of returned readings (not no-returns) that were classified dynamic."""
        return self.dynamic_readings / self.returned_readings if self.returned_readings else 0.0


def run_perception(
    scenario: Any = "recycle-bin",
    seconds: float | None = 60.0,
    *,
    seed: int | None = 0,
    babble_seed: int | None = None,
    config: PerceptionConfig | None = None,
    on_tick: Callable[[int, Percepts, Any], None] | None = None,
    keep_frames: bool = False,
    world_options: Mapping[str, Any] | None = None,
    log: str | PathLike[str] | None = None,
    measure_consistency: bool = False,
    driver: Any = None,
    experience: Any = None,
) -> PerceptionRun:
    """Babble the robot in a scenario for ``seconds``, perceive every tick and score it.

    The robot is given its true start pose (a robot put down at a known place on its map); from
    then on only the sensor stream reaches the pipeline. ``babble_seed`` defaults to ``seed``.
    With ``log``, the frames come from a recorded log instead (``sim.replay.Replay``, to its end
    or for ``seconds``), the map frame is the log's first odometry pose, and nothing is scored.

    Args:
        scenario: a scenario name (``sim.scenario.SCENARIO_NAMES``), path or ``Scenario``.
        seconds: simulated time, s (None: 60 s for a scenario, the whole log for a log).
        seed: the world's seed.
        babble_seed: the babbler's seed.
        config: the pipeline's settings.
        on_tick: called after each tick with (tick index, percepts, truth or None).
        keep_frames: keep every tick's ``Percepts`` in ``frames`` (memory: ~5 kB per tick).
        world_options: more keyword arguments for ``sim.world.World``.
        log: a recorded log to perceive instead of the simulator.
        measure_consistency: score the map against its own scans (costs time in the "map"
            stage's timing).
        driver: a ``grounding.loop.Driver`` (``command(percepts) -> MotorCommand``) to drive
            the robot instead of the babbler (a held command, a control law).
        experience: an ``ontogeny.experience.Experience`` already built (a recording's, say),
            run as it is instead of one made from the arguments above.
    """
    from ontogeny.experience import Experience

    if experience is not None:
        pass
    elif log is not None:
        experience = Experience.from_log(log, config=config)
    else:
        experience = Experience.in_world(
            scenario,
            seed=seed,
            babble_seed=babble_seed,
            config=config,
            driver=driver,
            world_options=world_options,
        )
    source = experience.source
    n = experience.ticks(seconds) - 1
    perception = experience.perception
    meter = None
    if measure_consistency:
        from grounding.map.consistency import ConsistencyMeter

        meter = ConsistencyMeter(perception.grid)
    scorer = None
    if experience.world is not None:
        scorer = PerceptionScorer(kinds=experience.world.scenario.kinds)
    est = np.zeros((n + 1, 3))
    tru = np.zeros((n + 1, 3) if scorer is not None else (0, 3))
    odo = np.zeros((n + 1, 3))
    frames: list[Percepts] = []
    dynamic = returned = 0
    start = time.perf_counter()
    for k, (frame, percepts, truth) in enumerate(experience.run(seconds)):
        if scorer is not None:
            scorer.record(
                percepts, truth, frame.scan.bearings(), frame.scan.range_max, perception.grid
            )
            tru[k] = tuple(truth.robot)
        est[k] = percepts.pose
        odo[k] = frame.odometry.pose
        dynamic += int(np.count_nonzero(percepts.dynamic))
        returned += int(np.count_nonzero(percepts.ranges < frame.scan.range_max))
        if keep_frames:
            frames.append(percepts)
        if on_tick is not None:
            on_tick(k, percepts, truth)
    wall = time.perf_counter() - start
    for tracker in perception.finish():
        if scorer is not None:
            scorer.ended[tracker.id] = tracker
    return PerceptionRun(
        source=source,
        score=scorer.score() if scorer is not None else None,
        trackers=tuple(perception.trackers.history),
        estimated=est,
        true=tru,
        odometry=odo,
        last=percepts,
        perception=perception,
        scorer=scorer,
        seconds_wall=wall,
        frames=frames,
        dynamic_readings=dynamic,
        returned_readings=returned,
        consistency=meter.consistency if meter is not None else None,
    )
