"""Shapes (Eq 8, 11-13): situated views, error vectors, inconsistency, consistent shapes, distance.

A shape percept is a set of situated views <loc(rho), head(rho), Supp(tau), z> (Eq 8). Between
two views a and b, each reading p of a (the endpoint of a support beam of a, placed by a's pose)
is checked against b (Figure 3, read as issue 9 specifies it):

- b's *bounding rays* leave b's sensor along the beams just outside the extreme indices of b's
  support (bearings of ``min(Supp) - 1`` and ``max(Supp) + 1``): beams that saw past the object.
  A reading beyond the left ray (counter-clockwise of it, seen from b) gets ``e_L``, the shortest
  displacement bringing it onto that ray (a half-line: its foot, or b's sensor when p is behind
  it); ``e_R`` likewise for the right ray.
- A reading inside the wedge but nearer to b's sensor than b's own reading on the beam it falls
  on lies in space b saw empty: ``e_I`` is the displacement along b's beam out to b's reading. A
  beam is one ``angle_increment`` wide and poses are uncertain by about that much, so "b's
  reading on that beam" is the least of the readings of that beam and its two neighbours. When a
  beam 2 to ``ESCAPE_BEAMS`` away stopped in front of the point, and moving the point sideways
  (perpendicular to the beam) onto that beam's footprint is shorter, ``e_I`` is that sideways
  displacement instead: the shortest way out of the empty space, as ``e_L`` and ``e_R`` are (a
  point on the edge of a chair leg seen through the gap beside it is 2 cm wrong, not 3 m).
- Otherwise (inside the wedge and at or beyond b's reading) the reading is consistent: zero.

**Normalisation.** ``mu(A)`` (Eq 11) is the *mean* of ``|e_L|^2 + |e_R|^2 + |e_I|^2`` over every
ordered pair of distinct views (a, b) and every reading of a kept for the shape (at most
``ShapeConfig.points_per_view`` support readings per view, evenly spaced): m^2, so ``sqrt(mu)`` is
the root-mean-square violation per reading and pair, whatever the number of views and readings.
The shape distance d(A, B) (Eq 13) is that same mean over the union of A and T(B).

The error vectors run in one numba kernel (``_errors``); ``error_vector_reference`` is the plain
Python reading of the rule above that the tests check the kernel against. The shape distance's
search (Eq 12-13) is ``grounding.shapes.shape_search``, which builds on this module.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numba
import numpy as np
from scipy.optimize import least_squares

from kb.errors import ShapeError
from kb.ontology import Shape, SituatedView
from sim.sensors import ANGLE_INCREMENT, ANGLE_MIN, Pose, wrap_angle

# --- the rule, in plain Python (the reference) ------------------------------------------------


def error_vector_reference(
    point: tuple[float, float],
    pose: Pose,
    support: Sequence[int],
    ranges: Sequence[float],
    angle_min: float = ANGLE_MIN,
    angle_increment: float = ANGLE_INCREMENT,
) -> tuple[str, tuple[float, float]]:
    """The error vector of one reading against one view, by the module's rule, in plain Python.

    Args:
        point: the reading's endpoint in the map frame, m.
        pose: view b's sensor pose in the map frame.
        support: b's support (beam indices).
        ranges: b's whole scan, m.
        angle_min: bearing of b's beam 0, rad.
        angle_increment: bearing step, rad.

    Returns:
        which vector it is (``"L"``, ``"R"``, ``"I"``, or ``""`` when consistent) and the vector
        in the map frame (x, y), m.
    """
    q = pose.to_local(np.array([point], dtype=np.float64))[0]
    phi = math.atan2(q[1], q[0])
    right = angle_min + angle_increment * (min(support) - 1)
    left = angle_min + angle_increment * (max(support) + 1)
    mid, half = (left + right) / 2, (left - right) / 2
    delta = wrap_angle(phi - mid)
    kind = ""
    local = (0.0, 0.0)
    if delta > half or delta < -half:
        kind = "L" if delta > half else "R"
        ray = left if kind == "L" else right
        u = (math.cos(ray), math.sin(ray))
        along = q[0] * u[0] + q[1] * u[1]
        foot = (along * u[0], along * u[1]) if along > 0 else (0.0, 0.0)
        local = (foot[0] - q[0], foot[1] - q[1])
    else:
        beam = math.floor((phi - angle_min) / angle_increment + 0.5)
        near = [ranges[k] for k in (beam - 1, beam, beam + 1) if 0 <= k < len(ranges)]
        reach = min(near) if near else math.inf
        rq = math.hypot(q[0], q[1])
        if rq < reach:
            kind = "I"
            local = ((reach - rq) * math.cos(phi), (reach - rq) * math.sin(phi))
            # Or sideways out of the empty space, to the nearest beam (2 to ESCAPE_BEAMS away)
            # that stopped in front of the point, if that is shorter.
            for d in range(2, ESCAPE_BEAMS + 1):
                ways = []
                for sign in (-1, 1):
                    i = beam + sign * d
                    if 0 <= i < len(ranges) and ranges[i] <= rq:
                        gap = abs(phi - (angle_min + angle_increment * i)) - angle_increment
                        ways.append((rq * max(0.0, gap), sign))
                if ways:
                    lateral, sign = min(ways)
                    if lateral < reach - rq:
                        local = (-sign * lateral * math.sin(phi), sign * lateral * math.cos(phi))
                    break
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    return kind, (c * local[0] - s * local[1], s * local[0] + c * local[1])


# --- the kernel -------------------------------------------------------------------------------


ESCAPE_BEAMS = 3
"""How many beams to either side the interior rule looks for a way out of the space b saw empty."""


@numba.njit(cache=True, inline="always")
def _pair(
    wx: float,
    wy: float,
    bx: float,
    by: float,
    cj: float,
    sj: float,
    right: float,
    left: float,
    ranges: np.ndarray,
    angle_min: float,
    increment: float,
) -> tuple[float, float]:
    """The error vector of the reading at (wx, wy) against the view at (bx, by) heading
    (cos, sin) = (cj, sj), in b's frame."""
    dx, dy = wx - bx, wy - by
    qx = cj * dx + sj * dy
    qy = -sj * dx + cj * dy
    phi = math.atan2(qy, qx)
    mid = 0.5 * (left + right)
    half = 0.5 * (left - right)
    delta = phi - mid
    delta = delta - 2.0 * math.pi * math.floor((delta + math.pi) / (2.0 * math.pi))
    if delta > half or delta < -half:
        ray = left if delta > half else right
        ux, uy = math.cos(ray), math.sin(ray)
        along = qx * ux + qy * uy
        if along > 0.0:
            return along * ux - qx, along * uy - qy
        return -qx, -qy
    n = ranges.shape[0]
    beam = int(math.floor((phi - angle_min) / increment + 0.5))
    rq = math.sqrt(qx * qx + qy * qy)
    reach = np.inf
    for i in range(beam - 1, beam + 2):
        if 0 <= i < n and ranges[i] < reach:
            reach = ranges[i]
    if rq >= reach:
        return 0.0, 0.0
    out = reach - rq
    sideways = np.inf
    side = 0.0
    for d in range(2, ESCAPE_BEAMS + 1):
        for sign in (-1, 1):
            i = beam + sign * d
            if 0 <= i < n and ranges[i] <= rq:
                lateral = rq * max(0.0, abs(phi - (angle_min + increment * i)) - increment)
                if lateral < sideways:
                    sideways = lateral
                    side = sign
        if sideways < np.inf:
            break
    if sideways < out:
        # Perpendicular to the beam, towards the beam that stopped in front of the point.
        return -side * sideways * math.sin(phi), side * sideways * math.cos(phi)
    return out * math.cos(phi), out * math.sin(phi)


@numba.njit(cache=True)
def _errors(
    poses_a: np.ndarray,
    points: np.ndarray,
    owner: np.ndarray,
    poses_b: np.ndarray,
    bounds_b: np.ndarray,
    ranges_b: np.ndarray,
    ta: np.ndarray,
    tb: np.ndarray,
    angle_min: float,
    increment: float,
    same: bool,
    out: np.ndarray,
) -> float:
    """Error vectors of readings of set A against the views of set B; returns their sum of squares.

    Args:
        poses_a: (Va, 3) poses of A's views; ``ta`` (x, y, theta) is composed before each
            (``ta o pose``), as ``tb`` before each of ``poses_b``.
        points: (P, 2) A's readings in their own view's sensor frame; ``owner[k]`` their view.
        poses_b: (Vb, 3) poses of B's views; ``bounds_b`` (Vb, 2) right and left ray bearings.
        ranges_b: (Vb, n) B's scans.
        same: A and B are one set (pairs of a view with itself are skipped).
        out: (P, Vb, 2) written with each vector in b's sensor frame (zero when skipped).
    """
    ca, sa = math.cos(ta[2]), math.sin(ta[2])
    cb, sb = math.cos(tb[2]), math.sin(tb[2])
    vb = poses_b.shape[0]
    bx = np.empty(vb)
    by = np.empty(vb)
    bc = np.empty(vb)
    bs = np.empty(vb)
    for j in range(vb):
        bx[j] = tb[0] + cb * poses_b[j, 0] - sb * poses_b[j, 1]
        by[j] = tb[1] + sb * poses_b[j, 0] + cb * poses_b[j, 1]
        bc[j] = math.cos(tb[2] + poses_b[j, 2])
        bs[j] = math.sin(tb[2] + poses_b[j, 2])
    total = 0.0
    for k in range(points.shape[0]):
        a = owner[k]
        ax = ta[0] + ca * poses_a[a, 0] - sa * poses_a[a, 1]
        ay = ta[1] + sa * poses_a[a, 0] + ca * poses_a[a, 1]
        th = ta[2] + poses_a[a, 2]
        c, s = math.cos(th), math.sin(th)
        wx = ax + c * points[k, 0] - s * points[k, 1]
        wy = ay + s * points[k, 0] + c * points[k, 1]
        for j in range(vb):
            if same and j == a:
                out[k, j, 0] = 0.0
                out[k, j, 1] = 0.0
                continue
            ex, ey = _pair(
                wx, wy, bx[j], by[j], bc[j], bs[j], bounds_b[j, 0], bounds_b[j, 1], ranges_b[j],
                angle_min, increment,
            )  # fmt: skip
            out[k, j, 0] = ex
            out[k, j, 1] = ey
            total += ex * ex + ey * ey
    return total


@numba.njit(cache=True)
def _self_jacobian(
    poses: np.ndarray,
    points: np.ndarray,
    owner: np.ndarray,
    bounds: np.ndarray,
    ranges: np.ndarray,
    angle_min: float,
    increment: float,
    base: np.ndarray,
    step: float,
    jac: np.ndarray,
) -> None:
    """Forward-difference Jacobian of one shape's error vectors (``base``, (P, V, 2)) with
    respect to each view's pose (x, y, theta), written into ``jac`` (P * V * 2, 3 V).

    Moving view v changes only its own readings' vectors and every reading's vector against v,
    so each column costs O(P + P_v V) pair evaluations instead of a whole evaluation.
    """
    nv = poses.shape[0]
    npts = points.shape[0]
    hc = np.cos(poses[:, 2])
    hs = np.sin(poses[:, 2])
    for v in range(nv):
        for c in range(3):
            col = 3 * v + c
            px, py, pt = poses[v, 0], poses[v, 1], poses[v, 2]
            if c == 0:
                px += step
            elif c == 1:
                py += step
            else:
                pt += step
            for k in range(npts):
                a = owner[k]
                if a == v:
                    cs, sn = math.cos(pt), math.sin(pt)
                    wx = px + cs * points[k, 0] - sn * points[k, 1]
                    wy = py + sn * points[k, 0] + cs * points[k, 1]
                    for j in range(nv):
                        if j == a:
                            continue
                        ex, ey = _pair(
                            wx, wy, poses[j, 0], poses[j, 1], hc[j], hs[j], bounds[j, 0],
                            bounds[j, 1], ranges[j], angle_min, increment,
                        )  # fmt: skip
                        row = (k * nv + j) * 2
                        jac[row, col] = (ex - base[k, j, 0]) / step
                        jac[row + 1, col] = (ey - base[k, j, 1]) / step
                else:
                    cs, sn = math.cos(poses[a, 2]), math.sin(poses[a, 2])
                    wx = poses[a, 0] + cs * points[k, 0] - sn * points[k, 1]
                    wy = poses[a, 1] + sn * points[k, 0] + cs * points[k, 1]
                    ex, ey = _pair(
                        wx, wy, px, py, math.cos(pt), math.sin(pt), bounds[v, 0], bounds[v, 1], ranges[v],
                        angle_min, increment,
                    )  # fmt: skip
                    row = (k * nv + v) * 2
                    jac[row, col] = (ex - base[k, v, 0]) / step
                    jac[row + 1, col] = (ey - base[k, v, 1]) / step


# --- packed shapes ----------------------------------------------------------------------------


@dataclass(frozen=True)
class ShapeConfig:
    """How shapes are built and compared.

    Args:
        points_per_view: support readings kept per view (evenly spaced, both ends included).
        min_views: fewer views make no shape (Eq 11 needs pairs).
        sigma_xy: m, the localizer's assumed error: a view's correction of this size costs as
            much as ``prior_weight`` of mu.
        sigma_theta: rad, likewise for heading.
        prior_weight: m^2, the weight of the pull towards the localizer's estimates.
        starts: headings gamma tried by the shape distance (evenly spaced over a turn).
        refine: how many of the best starts are refined (``grounding.shapes.shape_search``).
        distance_points: readings per view the shape distance uses (``ShapeModel.thinned``).
        start_points: readings per view that rank the starts.
        nudged: around this many of the best starts, lambda is also tried ``nudge`` m off the
            centres' seed in x and y (8 more starts each).
        outlier_mu: m^2, a consistent shape's mu above which its worst view is dropped.
        keep: the share of the views always kept.
        rough: the headings are first ranked on every other view (``start_points`` readings
            each); this many of the best are ranked again on every view.
        polish: the refined starts are refined on ``start_points`` readings per view, then this
            many of the best on ``distance_points``.
    """

    points_per_view: int = 10
    min_views: int = 2
    sigma_xy: float = 0.03
    sigma_theta: float = 0.03
    prior_weight: float = 1e-4
    starts: int = 72
    refine: int = 4
    distance_points: int = 6
    start_points: int = 2
    nudged: int = 3
    nudge: float = 0.03
    outlier_mu: float = 2e-5
    keep: float = 0.6
    rough: int = 24
    polish: int = 2


@dataclass(frozen=True, eq=False)
class ShapeModel:
    """A shape in memory: its views as arrays in one frame, ready for the kernel.

    The frame is the map's, or (``in_object_frame``) the object's: origin at the readings'
    centroid, axes of the map. ``mu`` is Eq 11 normalised (module doc); ``sum_sq`` and ``pairs``
    are its numerator and denominator.
    """

    tracker: int
    times: np.ndarray
    poses: np.ndarray
    points: np.ndarray
    owner: np.ndarray
    bounds: np.ndarray
    ranges: np.ndarray
    supports: tuple[tuple[int, ...], ...]
    angle_min: float
    angle_increment: float
    sum_sq: float = 0.0
    pairs: int = 0
    centroid: np.ndarray = field(default_factory=lambda: np.zeros(2))
    origin: Pose = Pose(0.0, 0.0, 0.0)
    """Where this model's frame lies in the frame its views were given in (the map's)."""
    _thin: dict = field(default_factory=dict, repr=False)

    @property
    def n_views(self) -> int:
        return int(self.poses.shape[0])

    @property
    def mu(self) -> float:
        return self.sum_sq / self.pairs if self.pairs else 0.0

    def world_points(self) -> np.ndarray:
        """Every kept reading in the shape's frame, (P, 2), m."""
        out = np.empty_like(self.points)
        for v in range(self.n_views):
            rows = self.owner == v
            out[rows] = Pose(*self.poses[v]).to_world(self.points[rows])
        return out

    def with_poses(self, poses: np.ndarray) -> ShapeModel:
        """The same views at other poses, with mu recomputed."""
        moved = _replace(self, poses=np.ascontiguousarray(poses, dtype=np.float64))
        total, pairs = _self_terms(moved)
        return _replace(
            moved, sum_sq=total, pairs=pairs, centroid=_seed_centre(moved.world_points()), _thin={}
        )

    def thinned(self, per_view: int) -> ShapeModel:
        """The same views with at most ``per_view`` readings each (evenly spaced), mu recomputed.

        Kept once per size, so a shape compared many times is thinned once.
        """
        if per_view in self._thin:
            return self._thin[per_view]
        keep = []
        for v in range(self.n_views):
            rows = np.flatnonzero(self.owner == v)
            if rows.size > per_view:
                rows = rows[np.round(np.linspace(0, rows.size - 1, per_view)).astype(int)]
            keep.append(rows)
        rows = np.concatenate(keep)
        thin = _replace(
            self, points=np.ascontiguousarray(self.points[rows]), owner=self.owner[rows], _thin={}
        ).with_poses(self.poses)
        self._thin[per_view] = thin
        return thin

    def in_object_frame(self) -> ShapeModel:
        """The shape moved so that the readings' centroid is the origin (axes unchanged)."""
        cx, cy = self.world_points().mean(axis=0)
        poses = self.poses.copy()
        poses[:, 0] -= cx
        poses[:, 1] -= cy
        origin = self.origin.compose(Pose(float(cx), float(cy), 0.0))
        return _replace(self, poses=poses, centroid=np.zeros(2), origin=origin, _thin={})

    def to_views(self) -> tuple[SituatedView, ...]:
        """The views as the KB's ``SituatedView`` records (poses as in this model)."""
        return tuple(
            SituatedView(
                self.tracker,
                float(self.times[v]),
                (float(self.poses[v, 0]), float(self.poses[v, 1])),
                float(self.poses[v, 2]),
                self.supports[v],
                tuple(float(r) for r in self.ranges[v]),
            )
            for v in range(self.n_views)
        )

    def to_shape(self) -> Shape:
        """The KB's ``Shape`` record of this model (``inconsistency`` = mu)."""
        return Shape(self.tracker, self.to_views(), float(self.mu))


def _seed_centre(points: np.ndarray) -> np.ndarray:
    """The point that seeds lambda: the centre of the readings' smallest enclosing circle, which
    (unlike their mean) does not move with how densely each side was seen."""
    from grounding.objects.snapshots import min_enclosing_circle

    cx, cy, _ = min_enclosing_circle(points)
    return np.array([cx, cy])


def _replace(model: ShapeModel, **changes: object) -> ShapeModel:
    fields = {name: getattr(model, name) for name in model.__dataclass_fields__}
    fields.update(changes)
    return ShapeModel(**fields)  # type: ignore[arg-type]


def pack(
    views: Sequence[SituatedView],
    config: ShapeConfig | None = None,
    *,
    angle_min: float = ANGLE_MIN,
    angle_increment: float = ANGLE_INCREMENT,
) -> ShapeModel:
    """Situated views (Eq 8) as a ``ShapeModel`` in the map frame, with its mu (unoptimised).

    Raises:
        ShapeError: fewer than ``config.min_views`` views, views of several trackers, views of
            different beam counts, or a view whose support is empty or touches the scan's edge
            (it has no bounding ray there).
    """
    config = config or ShapeConfig()
    views = tuple(views)
    if len(views) < config.min_views:
        raise ShapeError(
            f"a shape needs at least {config.min_views} situated views, actual count: {len(views)}"
        )
    trackers = {v.tracker for v in views}
    if len(trackers) != 1:
        raise ShapeError(
            f"a shape's views must be of one tracker, actual trackers: {sorted(trackers)}"
        )
    n = len(views[0].ranges)
    poses, points, owner, bounds, supports = [], [], [], [], []
    ranges = np.empty((len(views), n))
    for v, view in enumerate(views):
        if len(view.ranges) != n:
            raise ShapeError(
                f"a shape's views must have scans of one beam count, actual counts: {n} and "
                f"{len(view.ranges)} (view at t={view.t})"
            )
        support = tuple(sorted(int(i) for i in view.support))
        if not support or support[0] < 1 or support[-1] > n - 2:
            raise ShapeError(
                f"a situated view's support must lie inside the scan (1..{n - 2}) so both "
                f"bounding rays exist, actual support: {support[:1]}..{support[-1:]} at t={view.t}"
            )
        z = np.asarray(view.ranges, dtype=np.float64)
        ranges[v] = z
        keep = np.asarray(support)
        if keep.size > config.points_per_view:
            keep = keep[np.round(np.linspace(0, keep.size - 1, config.points_per_view)).astype(int)]
        bearing = angle_min + angle_increment * keep
        points.append(np.column_stack((z[keep] * np.cos(bearing), z[keep] * np.sin(bearing))))
        owner.append(np.full(keep.size, v, dtype=np.int64))
        bounds.append(
            (
                angle_min + angle_increment * (support[0] - 1),
                angle_min + angle_increment * (support[-1] + 1),
            )
        )
        poses.append((view.loc[0], view.loc[1], view.head))
        supports.append(support)
    model = ShapeModel(
        tracker=views[0].tracker,
        times=np.array([v.t for v in views], dtype=np.float64),
        poses=np.array(poses, dtype=np.float64),
        points=np.ascontiguousarray(np.concatenate(points)),
        owner=np.concatenate(owner),
        bounds=np.array(bounds, dtype=np.float64),
        ranges=ranges,
        supports=tuple(supports),
        angle_min=float(angle_min),
        angle_increment=float(angle_increment),
    )
    return model.with_poses(model.poses)


_IDENTITY = np.zeros(3)
_NFEV = 12
"""Residual evaluations per least-squares refinement of a shape distance."""
JACOBIAN_STEP = 1e-4
"""m and rad: the forward-difference step of the consistent-shape Jacobian."""


def _terms(
    a: ShapeModel, b: ShapeModel, ta: np.ndarray, tb: np.ndarray, same: bool
) -> tuple[float, np.ndarray]:
    out = np.empty((a.points.shape[0], b.n_views, 2))
    total = _errors(
        a.poses, a.points, a.owner, b.poses, b.bounds, b.ranges, ta, tb,
        a.angle_min, a.angle_increment, same, out,
    )  # fmt: skip
    return total, out


def _self_terms(model: ShapeModel) -> tuple[float, int]:
    total, _ = _terms(model, model, _IDENTITY, _IDENTITY, True)
    return total, int(model.points.shape[0] * (model.n_views - 1))


def error_vectors(a: ShapeModel, b: ShapeModel) -> np.ndarray:
    """Every reading of ``a`` against every view of ``b`` (both in one frame): (P, Vb, 2), m.

    Each vector is in b's sensor frame (its length is frame-free); a view is not checked against
    itself when ``a is b``.
    """
    return _terms(a, b, _IDENTITY, _IDENTITY, a is b)[1]


def inconsistency(model: ShapeModel) -> float:
    """mu(A) (Eq 11), normalised as the module says: m^2 per reading and ordered view pair."""
    return _self_terms(model)[0] / max(1, model.points.shape[0] * (model.n_views - 1))


# --- consistent shapes ------------------------------------------------------------------------


def consistent_shape(
    views: Sequence[SituatedView] | ShapeModel, config: ShapeConfig | None = None
) -> ShapeModel:
    """Minimise mu over small per-view pose corrections, regularised towards the estimates.

    Each view's pose (the localizer's estimate) gets a correction (dx, dy, dtheta), added to it;
    ``scipy.optimize.least_squares`` minimises mu plus ``prior_weight * mean((d/sigma)^2)``.
    While mu stays above ``config.outlier_mu`` after the fit, the view that contributes most to
    it is dropped and the rest fitted again, down to ``config.keep`` of the views (a view that
    agrees with none of the others: the object nudged, a tracker on something else).
    Returns the shape in its object frame (``ShapeModel.in_object_frame``).
    """
    config = config or ShapeConfig()
    model = views if isinstance(views, ShapeModel) else pack(views, config)
    fitted = _fit(model, config)
    least = max(config.min_views, math.ceil(config.keep * model.n_views))
    while fitted.mu > config.outlier_mu and fitted.n_views > least:
        vectors = error_vectors(fitted, fitted)
        squares = (vectors**2).sum(axis=2)
        blame = np.bincount(fitted.owner, squares.sum(axis=1), fitted.n_views) + squares.sum(0)
        keep = [v for v in range(fitted.n_views) if v != int(np.argmax(blame))]
        model = _subset(model, keep)
        fitted = _fit(model, config)
    return fitted.in_object_frame()


def _subset(model: ShapeModel, keep: Sequence[int]) -> ShapeModel:
    """The model with only the views ``keep`` (in that order)."""
    index = {v: k for k, v in enumerate(keep)}
    rows = np.flatnonzero(np.isin(model.owner, list(keep)))
    return _replace(
        model,
        times=model.times[list(keep)],
        poses=np.ascontiguousarray(model.poses[list(keep)]),
        points=np.ascontiguousarray(model.points[rows]),
        owner=np.array([index[int(v)] for v in model.owner[rows]], dtype=np.int64),
        bounds=np.ascontiguousarray(model.bounds[list(keep)]),
        ranges=np.ascontiguousarray(model.ranges[list(keep)]),
        supports=tuple(model.supports[v] for v in keep),
        _thin={},
    ).with_poses(model.poses[list(keep)])


def _fit(model: ShapeModel, config: ShapeConfig) -> ShapeModel:
    """The per-view pose corrections' least squares; the model at the corrected poses."""
    base = model.poses.copy()
    v = model.n_views
    pairs = max(1, model.points.shape[0] * (v - 1))
    scale = 1.0 / math.sqrt(pairs)
    sigma = np.tile([config.sigma_xy, config.sigma_xy, config.sigma_theta], v)
    prior = math.sqrt(config.prior_weight / v)
    out = np.empty((model.points.shape[0], v, 2))

    n_res = out.size
    reg = prior / sigma
    jac = np.zeros((n_res + 3 * v, 3 * v))
    jac[n_res:, :] = np.diag(reg)

    def evaluate(x: np.ndarray) -> np.ndarray:
        poses = base + x.reshape(v, 3)
        _errors(
            poses, model.points, model.owner, poses, model.bounds, model.ranges,
            _IDENTITY, _IDENTITY, model.angle_min, model.angle_increment, True, out,
        )  # fmt: skip
        return poses

    def residuals(x: np.ndarray) -> np.ndarray:
        evaluate(x)
        return np.concatenate((out.ravel() * scale, reg * x))

    def jacobian(x: np.ndarray) -> np.ndarray:
        poses = evaluate(x)
        block = jac[:n_res]
        block[:] = 0.0
        _self_jacobian(
            poses, model.points, model.owner, model.bounds, model.ranges,
            model.angle_min, model.angle_increment, out, JACOBIAN_STEP, block,
        )  # fmt: skip
        block *= scale
        return jac

    fit = least_squares(residuals, np.zeros(3 * v), jac=jacobian, method="lm", max_nfev=50)
    return model.with_poses(_without_drift(base, base + fit.x.reshape(v, 3)))


def _without_drift(before: np.ndarray, after: np.ndarray) -> np.ndarray:
    """``after`` moved rigidly so that, on average, the views keep the localizer's frame: mu is
    blind to a common motion of all views, so the optimisation may drift them together."""
    turn = float(
        np.mean([wrap_angle(float(a - b)) for a, b in zip(after[:, 2], before[:, 2], strict=True)])
    )
    centre = after[:, :2].mean(axis=0)
    spin = Pose(0.0, 0.0, -turn)
    moved = after.copy()
    moved[:, :2] = spin.to_world(after[:, :2] - centre) + before[:, :2].mean(axis=0)
    moved[:, 2] = after[:, 2] - turn
    return moved
