"""Object pose (Eq 14): loc(tau) and head(tau) of a tracker whose shape matches a concept.

Given the concept's shape A (in its object frame), the robot's pose in the object frame is the
argmin over (lambda, gamma) of d(A, {<lambda, gamma, Supp_t(tau), z_t>}): the current view, as a
one-view shape in the robot's own frame, moved by T onto A (``grounding.shapes.shape``). The first
tick searches every start (``shape_distance``); each later tick starts from the last estimate
(``refine_match``). With the robot's pose in the map (its localizer) and in the object frame,
the object's frame in the map is ``robot.compose(T.inverse())``: loc(tau) is its origin, head(tau)
its heading, both in the map. Each later tick starts from the robot's pose in the last tick's
object frame. The heading is that of the concept's frame, so a symmetric shape's
heading is known only up to its symmetry.

``ObjectPoses`` keeps the match of each tracker across ticks; a tracker that ends hands its match
to a new tracker born within ``follow`` of its last loc (the same object, a new tracker). A later
tick is refined from two starts, the object where it was and the object carried with the robot
(the robot where it was in the object frame: what a push does); the carried one is kept when its
d is clearly the smaller (``carried_share``: a straight face seen while driving along it fits
both alike, and the object is then taken to have stayed). A
one-view match is consistent with the view anywhere the view's readings fall inside the shape,
so from the first start alone a pushed object was often left where it was (d 1e-4, below
``reseed_above``), and its loc did not move.

A tracker re-matched to another concept (``match`` again, a different concept: more of the object
was seen) changes loc(tau)'s frame: the new shape's centre and axes, not the old one's. Its first
pose in the new frame is found (it seeds the next) but not given as a percept: loc(tau) and
head(tau) are not perceived on that tick, so no delta over a babble step, live or read back from
the knowledge base, spans the two frames (a jump of the frame is not a push).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from grounding.objects.snapshots import min_enclosing_circle
from grounding.shapes.shape import ShapeConfig, ShapeModel, _self_terms, pack
from grounding.shapes.shape_search import refine_match, shape_distance
from kb.ontology import Percept, SituatedView, Snapshot
from sim.sensors import ANGLE_INCREMENT, ANGLE_MIN, Pose

_ONE_VIEW = ShapeConfig(min_views=1)


def view_shape(support: tuple[int, ...], ranges: np.ndarray, tracker: int = 0) -> ShapeModel:
    """One tick's view of a tracker as a one-view shape, in the robot's own frame.

    The same model as ``grounding.shapes.shape.pack`` of the one view (its checks aside: the caller
    gives a support inside the scan), built directly: ``pack`` is general, and this runs on
    every tick of every matched tracker.
    """
    z = np.asarray(ranges, dtype=np.float64)
    keep = np.asarray(sorted(int(i) for i in support), dtype=np.int64)
    if keep.size > _ONE_VIEW.points_per_view:
        keep = keep[np.round(np.linspace(0, keep.size - 1, _ONE_VIEW.points_per_view)).astype(int)]
    bearing = ANGLE_MIN + ANGLE_INCREMENT * keep
    points = np.ascontiguousarray(
        np.column_stack((z[keep] * np.cos(bearing), z[keep] * np.sin(bearing)))
    )
    first, last = min(support), max(support)
    model = ShapeModel(
        tracker=tracker,
        times=np.zeros(1),
        poses=np.zeros((1, 3)),
        points=points,
        owner=np.zeros(keep.size, dtype=np.int64),
        bounds=np.array(
            [[ANGLE_MIN + ANGLE_INCREMENT * (first - 1), ANGLE_MIN + ANGLE_INCREMENT * (last + 1)]]
        ),
        ranges=z.reshape(1, -1).copy(),
        supports=(tuple(sorted(int(i) for i in support)),),
        angle_min=float(ANGLE_MIN),
        angle_increment=float(ANGLE_INCREMENT),
    )
    sum_sq, pairs = _self_terms(model)
    cx, cy, _ = min_enclosing_circle(points)
    return replace(model, sum_sq=sum_sq, pairs=pairs, centroid=np.array([cx, cy]))


def view_shape_packed(support: tuple[int, ...], ranges: np.ndarray, tracker: int = 0) -> ShapeModel:
    """``view_shape`` by ``grounding.shapes.shape.pack`` (what it must equal)."""
    view = SituatedView(
        tracker, 0.0, (0.0, 0.0), 0.0, tuple(support), tuple(np.asarray(ranges, float).tolist())
    )
    return pack([view], _ONE_VIEW)


def object_pose(
    shape: ShapeModel,
    robot: Pose,
    support: tuple[int, ...],
    ranges: np.ndarray,
    seed: Pose | None = None,
    config: ShapeConfig | None = None,
    view: ShapeModel | None = None,
) -> tuple[Pose, Pose, float]:
    """Eq 14 for one tick: (the object's frame in the map, the robot in the object frame, d).

    Args:
        shape: the concept's shape, in its object frame.
        robot: the robot's pose estimate in the map.
        support: the tracker's support this tick.
        ranges: this tick's scan.
        seed: last tick's estimate of the object's frame in the map (None: search every
            start); the search starts from the robot's pose in that frame (the object has not
            moved since, to first order).
        view: ``view_shape(support, ranges)`` when the caller has it already (the same tick's
            view matched from several seeds is built once).
    """
    view = view_shape(support, ranges) if view is None else view
    match = (
        shape_distance(shape, view, config)
        if seed is None
        else refine_match(shape, view, seed.relative(robot), config)
    )
    in_object = match.transform  # the view's pose (the identity) moved into A's frame
    return robot.compose(in_object.inverse()), in_object, match.distance


def trim_support(
    outline: np.ndarray,
    frames: tuple[Pose, ...],
    robot: Pose,
    support: tuple[int, ...],
    ranges: np.ndarray,
    tolerance: float,
    least: int = 5,
) -> tuple[int, ...]:
    """The support without the readings at either end that lie off the object's outline.

    ``outline``: the concept's shape's readings in its object frame, (P, 2), m; ``frames``: where
    the object may be now (the object's frame in the map: last tick's estimate, and the one
    carried with the robot). A reading is on the outline when it lies within ``tolerance`` m of
    one of the outline's readings with the object at one of ``frames``. Readings off it are
    dropped from the support's ends inwards, up to the first on it: a static face never seen
    before, revealed beside the object, joins its readings in one snapshot, and Eq 14 would
    slide the shape along it. The support is kept whole when fewer than ``least`` readings would
    be left (the object moved farther than the tolerance, or the view is not of it).
    """
    keep = np.asarray(support, dtype=np.int64)
    z = np.asarray(ranges, dtype=np.float64)[keep]
    bearing = robot.theta + ANGLE_MIN + ANGLE_INCREMENT * keep
    ends = np.column_stack((robot.x + z * np.cos(bearing), robot.y + z * np.sin(bearing)))
    near = np.zeros(keep.size, dtype=bool)
    for frame in frames:
        local = frame.inverse().to_world(ends)  # the readings in the object frame
        d2 = ((local[:, None, :] - outline[None, :, :]) ** 2).sum(axis=2).min(axis=1)
        near |= d2 <= tolerance * tolerance
    on = np.flatnonzero(near)
    if on.size == 0 or on[-1] - on[0] + 1 < least:
        return tuple(support)
    return tuple(int(i) for i in keep[on[0] : on[-1] + 1])


@dataclass
class _Followed:
    shape: ShapeModel
    concept: int
    seed: Pose | None = None
    loc: tuple[float, float] | None = None
    in_object: Pose | None = None
    switched: bool = False
    """The concept changed since loc(tau) was last given: the next pose is not a percept."""
    _outline: np.ndarray | None = None

    def outline(self) -> np.ndarray:
        """The shape's readings in its object frame, thinned to at most 400 (``trim_support``)."""
        if self._outline is None:
            points = self.shape.world_points()
            step = max(1, len(points) // 400)
            self._outline = np.ascontiguousarray(points[::step])
        return self._outline


@dataclass
class ObjectPoses:
    """loc and head percepts, tick by tick, of the trackers matched to concepts.

    Args:
        follow: m, a new tracker born this near a lost matched tracker's last loc inherits its
            match.
        lost_after: ticks a matched tracker may go unseen before its match is handed on.
        reseed_above: d above which the last estimate is distrusted and every start searched.
        period: s; above 0, the poses are found only on ticks at multiples of it (for a caller
            that reads loc and head only there, as babbling's steps of ``period`` do: each
            tick then starts from the robot's pose in the object frame found ``period`` ago,
            and searches every start when that is off by more than ``reseed_above``); 0: every
            tick.
        carried_share: the match from the carried start (the object moved with the robot) is
            kept when its d is below this share of the match from where the object was.
        trim: m; above 0, a followed tracker's support loses the readings at its ends that lie
            more than this off the shape's outline with the object where it was or carried
            (``trim_support``) before it is matched; 0: the support as the snapshot has it.
    """

    follow: float = 0.5
    reseed_above: float = 1e-3
    period: float = 0.0
    carried_share: float = 0.5
    trim: float = 0.0
    config: ShapeConfig = field(default_factory=ShapeConfig)
    matched: dict[int, _Followed] = field(default_factory=dict)
    distances: dict[int, float] = field(default_factory=dict)

    def match(
        self, tracker: int, concept: int, shape: ShapeModel, where: Pose | None = None
    ) -> None:
        """Say that ``tracker``'s shape matches ``concept`` (whose shape is ``shape``).

        ``where``: the object's frame in the map when known (its shape was just learned there:
        ``shape.origin``), the first tick's seed; None searches every start. A tracker already
        followed as another concept switches frames: its next pose is not given (module doc).
        """
        loc = None if where is None else (where.x, where.y)
        before = self.matched.get(tracker)
        switched = before is not None and (before.concept != concept or before.switched)
        self.matched[tracker] = _Followed(shape, concept, where, loc, switched=switched)

    def update(
        self, t: float, robot: Pose, snapshots: tuple[Snapshot, ...], ranges: np.ndarray
    ) -> list[Percept]:
        """This tick's loc and head percepts of every matched tracker seen (subject: the tracker)."""
        if self.period > 0 and abs(t / self.period - round(t / self.period)) > 1e-6:
            return []
        seen = {s.tracker: s for s in snapshots if s.tracker is not None}
        for tracker, snapshot in seen.items():
            if tracker in self.matched:
                continue
            for old in list(self.matched):
                followed = self.matched[old]
                if (
                    old not in seen
                    and followed.loc is not None
                    and (math.dist(followed.loc, snapshot.center) <= self.follow)
                ):
                    self.matched[tracker] = self.matched.pop(old)
                    break
        percepts: list[Percept] = []
        n = len(ranges)
        for tracker, followed in self.matched.items():
            snapshot = seen.get(tracker)
            if snapshot is None or len(snapshot.support) < 3:
                continue
            support = snapshot.support
            carried = (
                None if followed.in_object is None else robot.compose(followed.in_object.inverse())
            )  # the object went with the robot
            if self.trim > 0 and followed.seed is not None:
                # (before the scan's ends are checked: a face beside the object may reach them)
                frames = (followed.seed,) + (() if carried is None else (carried,))
                support = trim_support(
                    followed.outline(), frames, robot, support, ranges, self.trim
                )
            if support[0] < 1 or support[-1] > n - 2:
                continue
            view = view_shape(support, ranges)  # one view, matched from each seed
            pose, in_object, d = object_pose(
                followed.shape, robot, support, ranges, followed.seed, self.config, view
            )
            if carried is not None:
                other = object_pose(
                    followed.shape, robot, support, ranges, carried, self.config, view
                )
                if other[2] < self.carried_share * d:
                    pose, in_object, d = other
            if followed.seed is not None and d > self.reseed_above:
                pose, in_object, d = object_pose(
                    followed.shape, robot, support, ranges, None, self.config, view
                )
            followed.seed = pose
            followed.in_object = in_object
            followed.loc = (pose.x, pose.y)
            self.distances[tracker] = d
            if followed.switched:  # the first pose in a new concept's frame (module doc)
                followed.switched = False
                continue
            percepts.append(Percept(tracker, t, "loc", (float(pose.x), float(pose.y))))
            percepts.append(Percept(tracker, t, "head", float(pose.theta)))
        return percepts
