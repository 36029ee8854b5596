"""The planar laser: a numba ray caster over segments and circles, with range noise and dropouts.

The world is reduced, once per tick, to two arrays of primitives (``shape_geometry``): segments
(walls, polygon edges) and circles. ``cast_rays`` finds each beam's nearest hit in closed form;
``Lidar.scan`` turns the true ranges into what a laser reports.

What a beam reads (the documented rules):

- the distance to the nearest primitive along the beam, plus Gaussian noise of ``noise_sigma``,
  clipped to ``[range_min, range_max]``;
- ``range_max`` when it hits nothing within ``range_max``;
- ``range_max`` when the nearest surface is closer than ``range_min``: a real laser gets no
  return from a surface inside its minimum range, and that surface blocks everything behind it;
- ``range_max`` with probability ``dropout_prob`` (a lost return).

Wherever the scan reads ``range_max``, the beam's hit index is -1: the hit array says what the
laser *saw*, so evaluation agrees with the scan.

The laser's origin must be inside no primitive. The robot never sees itself because the world
leaves the robot's own shape out of the geometry; a beam starting inside a circle would not see
that circle at all, and one starting inside a polygon would see the polygon's far side.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numba
import numpy as np
import pymunk

from sim.sensors import (
    ANGLE_INCREMENT,
    ANGLE_MIN,
    N_BEAMS,
    RANGE_MAX,
    RANGE_MIN,
    LaserScan,
    Pose,
)

_NO_SEGMENTS = np.zeros((0, 4), dtype=np.float64)
_NO_CIRCLES = np.zeros((0, 3), dtype=np.float64)
_NO_OWNERS = np.zeros(0, dtype=np.int64)


@dataclass(frozen=True)
class LidarConfig:
    """The laser's geometry and its error model.

    Args:
        n_beams: number of beams.
        angle_min: bearing of beam 0 about the heading, rad (the robot's right).
        angle_increment: angle between neighbouring beams, rad.
        range_min: nearest surface that gives a return, m.
        range_max: the reading of a beam with no return, m.
        noise_sigma: standard deviation of the Gaussian noise on every hit, m (0 for none).
        dropout_prob: probability that a beam loses its return and reads ``range_max`` (0 for none).
    """

    n_beams: int = N_BEAMS
    angle_min: float = ANGLE_MIN
    angle_increment: float = ANGLE_INCREMENT
    range_min: float = RANGE_MIN
    range_max: float = RANGE_MAX
    noise_sigma: float = 0.01
    dropout_prob: float = 0.002

    def __post_init__(self) -> None:
        if not isinstance(self.n_beams, int) or self.n_beams < 1:
            raise ValueError(f"n_beams must be a positive integer, actual value: {self.n_beams!r}")
        for name in ("angle_min", "angle_increment", "range_min", "range_max"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite, actual value: {getattr(self, name)!r}")
        if self.angle_increment <= 0:
            raise ValueError(
                f"angle_increment must be positive, actual value: {self.angle_increment!r}"
            )
        if not (self.range_max > self.range_min >= 0):
            raise ValueError(
                f"the laser needs range_max > range_min >= 0, actual values: "
                f"range_min={self.range_min!r}, range_max={self.range_max!r}"
            )
        if not (math.isfinite(self.noise_sigma) and self.noise_sigma >= 0):
            raise ValueError(
                f"noise_sigma must be finite and >= 0, actual value: {self.noise_sigma!r}"
            )
        if not (0 <= self.dropout_prob < 1):
            raise ValueError(f"dropout_prob must be in [0, 1), actual value: {self.dropout_prob!r}")

    def bearings(self) -> np.ndarray:
        """Each beam's bearing about the heading, rad (float64[n_beams])."""
        return self.angle_min + self.angle_increment * np.arange(self.n_beams, dtype=np.float64)


@numba.njit(cache=True, inline="always")
def _segment_t(dx, dy, ax, ay, ex, ey, a_cross_e, best):
    """Distance along the unit ray D to the segment A + u E (A relative to the origin), or inf.

    Solves O + t D = A + u E by Cramer's rule, t = cross(A, E) / cross(D, E) and u = cross(A, D)
    / cross(D, E), comparing numerators so that only a hit nearer than ``best`` divides. A ray
    parallel to the segment misses it (grazing along an edge is a set of measure zero, and the
    next edge catches it).
    """
    denom = dx * ey - dy * ex
    if denom > 0.0:
        if a_cross_e < 0.0 or a_cross_e >= best * denom:
            return math.inf
        u_num = ax * dy - ay * dx
        if u_num < 0.0 or u_num > denom:
            return math.inf
    elif denom < 0.0:
        if a_cross_e > 0.0 or a_cross_e <= best * denom:
            return math.inf
        u_num = ax * dy - ay * dx
        if u_num > 0.0 or u_num < denom:
            return math.inf
    else:
        return math.inf
    return a_cross_e / denom


@numba.njit(cache=True, inline="always")
def _circle_t(dx, dy, fx, fy, c):
    """Distance along the unit ray D to where it enters the circle, or inf.

    F = O - C and c = |F|^2 - r^2; the entry is the smaller root of t^2 + 2 (F.D) t + c = 0.
    From inside the circle (c <= 0, against the rule) it is never seen.
    """
    if c <= 0.0:
        return math.inf
    b = fx * dx + fy * dy
    if b >= 0.0:
        return math.inf  # the centre is behind the origin: with the origin outside, no hit
    disc = b * b - c
    if disc < 0.0:
        return math.inf
    # c / (-b + sqrt(disc)) is the smaller root, without the cancellation of -b - sqrt(disc)
    return c / (-b + math.sqrt(disc))


@numba.njit(cache=True, inline="always")
def _beam_span(phi_lo, span, angle0, increment, n, out):
    """Writes into ``out`` the index ranges of the beams (at ``angle0 + i * increment``) whose
    direction may fall in the arc ``[phi_lo, phi_lo + span]``: two ranges, for the arc and for
    it one turn on, each widened by a beam either side so that rounding never loses a hit (the
    exact test rejects the extra beams)."""
    two_pi = 2.0 * math.pi
    rel = (phi_lo - angle0) % two_pi
    for j in range(2):
        lo = rel - j * two_pi
        out[2 * j] = max(0, int(math.floor(lo / increment)) - 1)
        out[2 * j + 1] = min(n - 1, int(math.floor((lo + span) / increment)) + 1)


@numba.njit(cache=True)
def _is_fan(bearings: np.ndarray) -> bool:
    """Whether the bearings are evenly spaced, increasing and span less than a turn."""
    n = bearings.shape[0]
    if n < 2:
        return False
    increment = (bearings[n - 1] - bearings[0]) / (n - 1)
    if not (increment > 0.0 and increment * (n - 1) < 2.0 * math.pi):
        return False
    return np.max(np.abs(bearings - (bearings[0] + np.arange(n) * increment))) <= 1e-9


@numba.njit(cache=True)
def _cast_into(
    ox, oy, heading, bearings, cos_b, sin_b, fan, segments, circles, range_max, ranges, hit
):
    """``cast_rays`` into given arrays, with the bearings' cosines and sines computed once."""
    n = bearings.shape[0]
    n_seg = segments.shape[0]
    n_circ = circles.shape[0]
    ranges[:] = range_max
    hit[:] = -1
    if n == 0:
        return
    ch = math.cos(heading)
    sh = math.sin(heading)
    dirs = np.empty((n, 2))
    for i in range(n):
        dirs[i, 0] = ch * cos_b[i] - sh * sin_b[i]
        dirs[i, 1] = sh * cos_b[i] + ch * sin_b[i]
    # What does not depend on the ray is computed once a scan: each segment's start A relative
    # to the origin, its direction E and cross(A, E); each circle's F = O - C and |F|^2 - r^2.
    seg = np.empty((n_seg, 5))
    for k in range(n_seg):
        ax = segments[k, 0] - ox
        ay = segments[k, 1] - oy
        ex = segments[k, 2] - segments[k, 0]
        ey = segments[k, 3] - segments[k, 1]
        seg[k, 0] = ax
        seg[k, 1] = ay
        seg[k, 2] = ex
        seg[k, 3] = ey
        seg[k, 4] = ax * ey - ay * ex
    circ = np.empty((n_circ, 3))
    for k in range(n_circ):
        fx = ox - circles[k, 0]
        fy = oy - circles[k, 1]
        circ[k, 0] = fx
        circ[k, 1] = fy
        circ[k, 2] = fx * fx + fy * fy - circles[k, 2] * circles[k, 2]

    if not fan:
        for i in range(n):
            dx = dirs[i, 0]
            dy = dirs[i, 1]
            best = range_max
            best_k = -1
            for k in range(n_seg):
                t = _segment_t(dx, dy, seg[k, 0], seg[k, 1], seg[k, 2], seg[k, 3], seg[k, 4], best)
                if t < best:
                    best = t
                    best_k = k
            for k in range(n_circ):
                t = _circle_t(dx, dy, circ[k, 0], circ[k, 1], circ[k, 2])
                if t < best:
                    best = t
                    best_k = n_seg + k
            ranges[i] = best
            hit[i] = best_k
        return

    # Primitive by primitive, over the beams it spans: the same tests in the same order per
    # beam (segments by index, then circles), so the same nearest hit and the same index.
    increment = (bearings[n - 1] - bearings[0]) / (n - 1)
    angle0 = heading + bearings[0]
    span_idx = np.empty(4, dtype=np.int64)
    for k in range(n_seg):
        ax, ay, ex, ey, a_cross_e = seg[k, 0], seg[k, 1], seg[k, 2], seg[k, 3], seg[k, 4]
        # the segment is out of reach if its nearest point is beyond range_max
        ee = ex * ex + ey * ey
        u = 0.0 if ee == 0.0 else min(1.0, max(0.0, -(ax * ex + ay * ey) / ee))
        px = ax + u * ex
        py = ay + u * ey
        if px * px + py * py >= range_max * range_max:
            continue
        phi_a = math.atan2(ay, ax)
        phi_b = math.atan2(ay + ey, ax + ex)
        d = (phi_b - phi_a + math.pi) % (2.0 * math.pi) - math.pi
        _beam_span(phi_a + min(d, 0.0), abs(d), angle0, increment, n, span_idx)
        for j in range(2):
            for i in range(span_idx[2 * j], span_idx[2 * j + 1] + 1):
                t = _segment_t(dirs[i, 0], dirs[i, 1], ax, ay, ex, ey, a_cross_e, ranges[i])
                if t < ranges[i]:
                    ranges[i] = t
                    hit[i] = k
    for k in range(n_circ):
        fx, fy, c = circ[k, 0], circ[k, 1], circ[k, 2]
        dist = math.sqrt(fx * fx + fy * fy)
        r = circles[k, 2]
        if dist - r >= range_max or dist <= r:
            continue  # out of reach, or (against the rule) around the origin: never seen
        half = math.asin(r / dist)
        _beam_span(math.atan2(-fy, -fx) - half, 2.0 * half, angle0, increment, n, span_idx)
        for j in range(2):
            for i in range(span_idx[2 * j], span_idx[2 * j + 1] + 1):
                t = _circle_t(dirs[i, 0], dirs[i, 1], fx, fy, c)
                if t < ranges[i]:
                    ranges[i] = t
                    hit[i] = n_seg + k


@numba.njit(cache=True)
def cast_rays(
    ox: float,
    oy: float,
    heading: float,
    bearings: np.ndarray,
    segments: np.ndarray,
    circles: np.ndarray,
    range_max: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Casts one ray per bearing from ``(ox, oy)`` and returns the nearest hits, noise-free.

    With evenly spaced, increasing bearings over less than a turn (a laser's fan) each
    primitive is tested only against the beams within its angular extent as seen from the
    origin, and primitives out of reach are skipped; other bearings test every primitive on
    every ray. Both give the same result.

    Args:
        ox, oy: the rays' origin in the world frame, m; it must lie inside no primitive.
        heading: the laser's heading, rad; ray ``i`` points at ``heading + bearings[i]``.
        bearings: float64[n], rad.
        segments: float64 (N, 4), rows ``x1, y1, x2, y2``, m.
        circles: float64 (M, 3), rows ``cx, cy, r``, m.
        range_max: rays are cut at this length, m.

    Returns:
        ``(ranges, hit)``: float64[n] distances to the nearest hit (``range_max`` where none), and
        int64[n] the index of the primitive hit: ``0..N-1`` a segment, ``N..N+M-1`` a circle, -1
        nothing.
    """
    n = bearings.shape[0]
    ranges = np.empty(n)
    hit = np.empty(n, dtype=np.int64)
    _cast_into(
        ox,
        oy,
        heading,
        bearings,
        np.cos(bearings),
        np.sin(bearings),
        _is_fan(bearings),
        segments,
        circles,
        range_max,
        ranges,
        hit,
    )
    return ranges, hit


@numba.njit(cache=True)
def _scan(
    ox,
    oy,
    heading,
    bearings,
    cos_b,
    sin_b,
    fan,
    segments,
    circles,
    noise,
    uniform,
    sigma,
    dropout_prob,
    range_min,
    range_max,
):
    """One sweep: the true ranges, then what the laser reports of them (the rules in the
    module's docstring). Returns float32 ranges and the hit indices, -1 wherever the reading
    is ``range_max``."""
    n = bearings.shape[0]
    true_ranges = np.empty(n)
    hit = np.empty(n, dtype=np.int64)
    _cast_into(
        ox,
        oy,
        heading,
        bearings,
        cos_b,
        sin_b,
        fan,
        segments,
        circles,
        range_max,
        true_ranges,
        hit,
    )
    ranges = np.empty(n, dtype=np.float32)
    max_32 = np.float32(range_max)
    for i in range(n):
        r = true_ranges[i]
        if hit[i] < 0 or r < range_min or uniform[i] < dropout_prob:
            ranges[i] = range_max
            hit[i] = -1
            continue
        ranges[i] = max(r + sigma * noise[i], range_min)
        if ranges[i] >= max_32:
            # a hit whose noise carries it to the maximum (in float32) reads as no return
            ranges[i] = range_max
            hit[i] = -1
    return ranges, hit


@dataclass(frozen=True, eq=False)
class Geometry:
    """What the laser can see: segments and circles, each owned by a shape.

    Attributes:
        segments: float64 (N, 4), rows ``x1, y1, x2, y2``, world frame, m.
        circles: float64 (M, 3), rows ``cx, cy, r``, m.
        owners: int64[N + M], for each primitive (segments first, then circles) the index of the
            shape it came from in the list given to ``shape_geometry``.
        n_shapes: the length of that list (so that ``concat`` can number the shapes of both).

    Arrays that already have the right dtype, shape and C order are held as given, not copied,
    so a world may rewrite them in place between scans (the circles' radii are checked only
    here, on construction).
    """

    segments: np.ndarray = field(default_factory=lambda: _NO_SEGMENTS)
    circles: np.ndarray = field(default_factory=lambda: _NO_CIRCLES)
    owners: np.ndarray = field(default_factory=lambda: _NO_OWNERS)
    n_shapes: int = 0

    def __post_init__(self) -> None:
        segments = np.ascontiguousarray(self.segments, dtype=np.float64).reshape(-1, 4)
        circles = np.ascontiguousarray(self.circles, dtype=np.float64).reshape(-1, 3)
        owners = np.ascontiguousarray(self.owners, dtype=np.int64).reshape(-1)
        if owners.size != segments.shape[0] + circles.shape[0]:
            raise ValueError(
                f"a geometry needs one owner per primitive, actual values: {owners.size} owners for "
                f"{segments.shape[0]} segments and {circles.shape[0]} circles"
            )
        if circles.size and not np.all(circles[:, 2] > 0):
            raise ValueError(
                f"circle radii must be positive, actual values: {circles[circles[:, 2] <= 0, 2]}"
            )
        object.__setattr__(self, "segments", segments)
        object.__setattr__(self, "circles", circles)
        object.__setattr__(self, "owners", owners)

    @property
    def n_primitives(self) -> int:
        return int(self.owners.size)

    def owner_of(self, hit: int | np.ndarray) -> int | np.ndarray:
        """The shape index each hit index came from (-1 for -1); an int or an int64 array."""
        if isinstance(hit, (int, np.integer)):
            return int(self.owners[hit]) if hit >= 0 else -1
        hit = np.asarray(hit, dtype=np.int64)
        return np.where(hit >= 0, self.owners[np.maximum(hit, 0)] if self.owners.size else -1, -1)

    @staticmethod
    def concat(a: Geometry, b: Geometry) -> Geometry:
        """The union of two geometries; ``b``'s shapes are numbered after ``a``'s.

        Hit indices follow ``cast_rays``: the segments of ``a`` then of ``b``, then the circles of
        ``a`` then of ``b``.
        """
        n_seg_a = a.segments.shape[0]
        n_seg_b = b.segments.shape[0]
        b_owners = b.owners + a.n_shapes
        owners = np.concatenate(
            (a.owners[:n_seg_a], b_owners[:n_seg_b], a.owners[n_seg_a:], b_owners[n_seg_b:])
        )
        return Geometry(
            np.concatenate((a.segments, b.segments)),
            np.concatenate((a.circles, b.circles)),
            owners,
            a.n_shapes + b.n_shapes,
        )


def shape_geometry(shapes: Sequence[pymunk.Shape]) -> Geometry:
    """The laser's view of pymunk shapes at their bodies' current poses.

    A ``Segment`` becomes one segment (its radius is ignored), a ``Poly`` its edges (its rounding
    radius is ignored), a ``Circle`` a circle. Leave out the robot's own shape.

    Raises:
        ValueError: a shape without a body, or of another kind.
    """
    segments: list[tuple[float, float, float, float]] = []
    circles: list[tuple[float, float, float]] = []
    seg_owners: list[int] = []
    circ_owners: list[int] = []
    for index, shape in enumerate(shapes):
        body = shape.body
        if body is None:
            raise ValueError(f"shape {index} has no body, so it has no pose: {shape!r}")
        if isinstance(shape, pymunk.Poly):
            points = [body.local_to_world(v) for v in shape.get_vertices()]
            for j, p in enumerate(points):
                q = points[(j + 1) % len(points)]
                segments.append((p[0], p[1], q[0], q[1]))
                seg_owners.append(index)
        elif isinstance(shape, pymunk.Segment):
            a = body.local_to_world(shape.a)
            b = body.local_to_world(shape.b)
            segments.append((a[0], a[1], b[0], b[1]))
            seg_owners.append(index)
        elif isinstance(shape, pymunk.Circle):
            c = body.local_to_world(shape.offset)
            circles.append((c[0], c[1], shape.radius))
            circ_owners.append(index)
        else:
            raise ValueError(
                f"shape {index} must be a pymunk Poly, Segment or Circle, actual type: "
                f"{type(shape).__name__}"
            )
    return Geometry(
        np.array(segments, dtype=np.float64).reshape(-1, 4),
        np.array(circles, dtype=np.float64).reshape(-1, 3),
        np.array(seg_owners + circ_owners, dtype=np.int64),
        len(shapes),
    )


class Lidar:
    """A laser with ``config``'s geometry and error model.

    >>> lidar = Lidar(LidarConfig(noise_sigma=0.0, dropout_prob=0.0))
    >>> room = Geometry(segments=[[2.0, -9.0, 2.0, 9.0]], owners=[0], n_shapes=1)
    >>> scan, hit = lidar.scan(0.0, Pose(0.0, 0.0, 0.0), room, np.random.default_rng(0))
    >>> float(scan.ranges[90]), int(hit[90])
    (2.0, 0)
    """

    def __init__(self, config: LidarConfig | None = None) -> None:
        self.config = config if config is not None else LidarConfig()
        self._bearings = self.config.bearings()
        self._bearings.flags.writeable = False
        self._cos = np.cos(self._bearings)
        self._sin = np.sin(self._bearings)
        self._fan = bool(_is_fan(self._bearings))

    @property
    def bearings(self) -> np.ndarray:
        """Each beam's bearing about the heading, rad (float64[n_beams], read-only)."""
        return self._bearings

    def scan(
        self, t: float, pose: Pose, geometry: Geometry, rng: np.random.Generator
    ) -> tuple[LaserScan, np.ndarray]:
        """One sweep from ``pose`` over ``geometry``.

        Every call draws, in this order, ``n_beams`` standard normals (noise) and then
        ``n_beams`` uniforms (dropouts) from ``rng``, whatever the config, so the generator's
        stream does not depend on the noise settings or on what the beams hit.

        Args:
            t: time of the sweep, s.
            pose: the laser's pose (the robot's centre and heading), world frame.
            geometry: what there is to see (see ``shape_geometry``).
            rng: the source of noise and dropouts.

        Returns:
            ``(scan, hit)``: the LaserScan, and int64[n_beams] the primitive each beam saw
            (``-1`` wherever the scan reads ``range_max``).
        """
        return self.sweep(t, float(pose.x), float(pose.y), float(pose.theta), geometry, rng)

    def sweep(
        self,
        t: float,
        x: float,
        y: float,
        theta: float,
        geometry: Geometry,
        rng: np.random.Generator,
    ) -> tuple[LaserScan, np.ndarray]:
        """``scan`` from the pose (x, y, theta), each a float."""
        cfg = self.config
        ranges, hit = _scan(
            x,
            y,
            theta,
            self._bearings,
            self._cos,
            self._sin,
            self._fan,
            geometry.segments,
            geometry.circles,
            rng.standard_normal(cfg.n_beams),
            rng.random(cfg.n_beams),
            cfg.noise_sigma,
            cfg.dropout_prob,
            cfg.range_min,
            cfg.range_max,
        )
        laser_scan = LaserScan.trusted(  # float32, 1-D, n_beams; the config checked the rest
            t, ranges, cfg.angle_min, cfg.angle_increment, cfg.range_min, cfg.range_max
        )
        return laser_scan, hit
