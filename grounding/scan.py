"""The scan layout a perceiver works with, and the rule that cleans a raw scan before any use.

The layout is ROS's (``sensor_msgs/LaserScan``): beam ``i`` of ``n`` has bearing ``angle_min + i *
angle_increment`` about the heading, and readings mean something between ``range_min`` and
``range_max``. Any layout works (the simulator's 181 beams over 180 degrees, a 768-beam laser over
270 degrees); a perceiver takes its layout from the first scan (or its config), and a later scan
of another layout is one ``PerceptionError`` naming both.

The cleaning rule follows ROS's REP 117 (a recorded log or a real sensor may send anything):

- +inf is "no return within range": the beam reads ``range_max``, and so does a reading above
  ``range_max`` or within float32 rounding of it (scans hold float32: 8.183 reads 8.1829996,
  which must still mean "no return");
- NaN (an erroneous reading), -inf and any reading below ``range_min`` or at most 0 (too close
  to measure; some drivers send 0 for a beam that saw nothing it can measure) are *invalid*: the
  beam reads ``INVALID`` (0.0), which no return can read.

Every later stage treats a reading equal to ``range_max`` as "nothing there within range": it
is never an obstacle and never dynamic, and the map clears space along it (weakly, up to
``GridConfig.no_return_range``) but never marks it. An invalid reading tells nothing about free
space: it neither clears nor marks, and it is never a return (``is_return``: ``0 < r <
range_max``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from kb.errors import ConfigurationError, PerceptionError
from sim.sensors import ANGLE_INCREMENT, ANGLE_MIN, N_BEAMS, RANGE_MAX, RANGE_MIN, LaserScan

_FLOAT32_EPS = 4.0 * float(np.finfo(np.float32).eps)
"""Relative: a reading this close below range_max is range_max rounded to float32."""
_ANGLE_TOLERANCE = 1e-6
"""Radians: two fields of view within this are the same (logs print angles with few digits)."""
_RANGE_TOLERANCE = 1e-6
"""Relative: two range limits within this are the same (float32 messages round them)."""
INVALID = 0.0
"""The cleaned reading of an invalid beam (NaN, -inf, at most 0, below ``range_min``), m."""


@dataclass(frozen=True)
class ScanSpec:
    """The laser layout a perceiver works with, as ROS's ``LaserScan`` describes it.

    Args:
        n_beams: the number of beams.
        angle_min: bearing of beam 0 about the heading, rad.
        angle_increment: bearing step between consecutive beams, rad.
        range_min: the least reading that is a return, m.
        range_max: the reading of a beam with no return, m.

    Raises:
        ConfigurationError: a value breaks its rule (no beams, a step that is not positive, a
            field of view over a full turn, range limits out of order).
    """

    n_beams: int = N_BEAMS
    angle_min: float = ANGLE_MIN
    angle_increment: float = ANGLE_INCREMENT
    range_min: float = RANGE_MIN
    range_max: float = RANGE_MAX

    def __post_init__(self) -> None:
        if isinstance(self.n_beams, bool) or not isinstance(self.n_beams, int | np.integer):
            raise ConfigurationError(
                f"a scan's beam count must be an integer, actual value: {self.n_beams!r}"
            )
        if self.n_beams < 1:
            raise ConfigurationError(
                f"a scan needs at least one beam, actual value: {self.n_beams}"
            )
        if not math.isfinite(self.angle_min):
            raise ConfigurationError(f"angle_min must be finite, actual value: {self.angle_min}")
        if not (math.isfinite(self.angle_increment) and self.angle_increment > 0):
            raise ConfigurationError(
                f"angle_increment must be positive, actual value: {self.angle_increment}"
            )
        fov = (self.n_beams - 1) * self.angle_increment
        if fov >= 2 * math.pi + _ANGLE_TOLERANCE:
            raise ConfigurationError(
                f"a scan's beams must span less than a full turn, actual span: "
                f"{math.degrees(fov):g} degrees ({self.n_beams} beams, "
                f"{math.degrees(self.angle_increment):g} degree(s) apart)"
            )
        if not (
            math.isfinite(self.range_min)
            and math.isfinite(self.range_max)
            and self.range_max > self.range_min >= 0
        ):
            raise ConfigurationError(
                f"a scan needs finite range_max > range_min >= 0, actual values: "
                f"range_min={self.range_min}, range_max={self.range_max}"
            )

    @classmethod
    def of(cls, scan: LaserScan) -> ScanSpec:
        """The layout of a given scan."""
        return cls(
            scan.n,
            float(scan.angle_min),
            float(scan.angle_increment),
            float(scan.range_min),
            float(scan.range_max),
        )

    @property
    def angle_max(self) -> float:
        """Bearing of the last beam, rad."""
        return self.angle_min + (self.n_beams - 1) * self.angle_increment

    def describe(self) -> str:
        """``181 beams from -90 to 90 degrees, 1 degree(s) apart, ranges 0.02 to 8 m``."""
        first = math.degrees(self.angle_min)
        last = math.degrees(self.angle_max)
        step = math.degrees(self.angle_increment)
        return (
            f"{self.n_beams} beams from {first:g} to {last:g} degrees, {step:g} degree(s) apart, "
            f"ranges {self.range_min:g} to {self.range_max:g} m"
        )

    def bearings(self) -> np.ndarray:
        """Each beam's bearing about the heading, rad (float64[n])."""
        return self.angle_min + self.angle_increment * np.arange(self.n_beams, dtype=np.float64)

    def angle_degrees(self, index: float) -> float:
        """The bearing of a (fractional) beam index in the percept ``angle``'s units.

        Degrees with 90 straight ahead, counter-clockwise positive (the paper's units). For the
        default laser (1-degree beams from -90 degrees) this is the index itself, bit for bit.

        >>> ScanSpec().angle_degrees(93.75)
        93.75
        >>> ScanSpec(768, -math.radians(135), math.radians(270) / 767).angle_degrees(383.5)
        90.0
        """
        return (90.0 + math.degrees(self.angle_min)) + math.degrees(self.angle_increment) * index

    def same(self, scan: LaserScan) -> bool:
        """Whether ``scan`` has this layout (within the rounding a log or a message adds)."""
        return (
            scan.n == self.n_beams
            and abs(scan.angle_min - self.angle_min) <= _ANGLE_TOLERANCE
            and abs(scan.angle_increment - self.angle_increment) <= _ANGLE_TOLERANCE / self.n_beams
            and abs(scan.range_min - self.range_min) <= _RANGE_TOLERANCE * max(1.0, self.range_max)
            and abs(scan.range_max - self.range_max) <= _RANGE_TOLERANCE * self.range_max
        )

    def check(self, scan: LaserScan) -> None:
        """Raise ``PerceptionError`` when ``scan`` has another layout (beams, angles or ranges).

        >>> ScanSpec(3, 0.0, 0.1).check(LaserScan(0.0, [1.0, 1.0], 0.0, 0.1))
        Traceback (most recent call last):
        ...
        kb.errors.PerceptionError: the scan at t = 0 s must have the layout the perceiver works with (3 beams from 0 to 11.4592 degrees, 5.72958 degree(s) apart, ranges 0.02 to 8 m), actual layout: 2 beams from 0 to 5.72958 degrees, 5.72958 degree(s) apart, ranges 0.02 to 8 m
        """
        if not self.same(scan):
            raise PerceptionError(
                f"the scan at t = {scan.t:g} s must have the layout the perceiver works with "
                f"({self.describe()}), actual layout: {ScanSpec.of(scan).describe()}"
            )


def clean_ranges(ranges: np.ndarray, range_min: float, range_max: float) -> np.ndarray:
    """Apply the module's cleaning rule to raw ranges; return a new float64 array.

    >>> clean_ranges(np.array([np.nan, -1.0, 0.01, 1.5, 9.0, np.inf, -np.inf]), 0.02, 8.0).tolist()
    [0.0, 0.0, 0.0, 1.5, 8.0, 8.0, 0.0]
    """
    return _clean(np.ascontiguousarray(ranges), float(range_min), float(range_max), _FLOAT32_EPS)


@numba.njit(cache=True)
def _clean(ranges: np.ndarray, range_min: float, range_max: float, eps: float) -> np.ndarray:
    out = np.empty(ranges.shape[0], dtype=np.float64)
    saturated = range_max * (1.0 - eps)
    for i in range(ranges.shape[0]):
        r = float(ranges[i])
        if r >= saturated:  # +inf, beyond or at range_max: no return within range
            out[i] = range_max
        elif range_min <= r and r > 0.0:  # a return
            out[i] = r
        else:  # NaN (fails every comparison), -inf, <= 0, below range_min: invalid
            out[i] = INVALID
    return out


def clean_scan(scan: LaserScan, spec: ScanSpec) -> np.ndarray:
    """Check ``scan`` against ``spec`` and return its cleaned ranges (float64[n], m).

    The spec's range limits apply (the scan's equal them, within float32 rounding).
    """
    spec.check(scan)
    return clean_ranges(scan.ranges, spec.range_min, spec.range_max)


@dataclass(frozen=True)
class SelfMaskConfig:
    """Which beams see the robot's own body, and are masked (read ``INVALID``) for good.

    As ROS's ``laser_filters`` do, two ways, each optional:

    - ``footprint``: a box ``(xmin, ymin, xmax, ymax)`` in the laser's frame (m, x along the
      laser's heading, y to its left; a ``LaserScanBoxFilter``): a reading whose endpoint lies
      inside it is the robot's own body, on every scan;
    - ``learn_s`` > 0 (off by default: in the simulator it masked beams it should not, a
      dev-seed recall fell from 100 to 98.6 %, and a simulated bag's run changed): in the
      run's first ``learn_s`` seconds, a beam whose reading stays within
      ``tolerance`` (m, plus ``tolerance_share`` of the range) of where it began, below
      ``body_range``, while the robot travels ``min_travel`` and turns ``min_turn`` (by its
      odometry) is masked from then on: the world moves past a robot that moves, its own body
      does not. Both the travel and the turn are needed: driving along a wall holds a side beam
      still, turning in front of it does not. Only returns count: a beam invalid all along (a
      NaN at the sky) is not masked, it may return later (and an invalid reading neither
      clears nor marks anyway).

    Raises:
        ConfigurationError: a box that is not finite with xmin < xmax and ymin < ymax, or a
            negative setting.
    """

    footprint: tuple[float, float, float, float] | None = None
    learn_s: float = 0.0
    tolerance: float = 0.02
    tolerance_share: float = 0.01
    body_range: float = 1.5
    min_travel: float = 0.3
    min_turn: float = math.radians(20.0)

    def __post_init__(self) -> None:
        box = self.footprint
        if box is not None:
            if len(box) != 4 or not all(math.isfinite(float(v)) for v in box):
                raise ConfigurationError(
                    f"a footprint box must be four finite numbers xmin,ymin,xmax,ymax (m), "
                    f"actual value: {box!r}"
                )
            if not (box[0] < box[2] and box[1] < box[3]):
                raise ConfigurationError(
                    f"a footprint box needs xmin < xmax and ymin < ymax, actual value: {box!r}"
                )
        for name in ("learn_s", "tolerance", "tolerance_share", "body_range", "min_travel",
                     "min_turn"):  # fmt: skip
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigurationError(
                    f"SelfMaskConfig.{name} must be finite and >= 0, actual value: {value}"
                )


class SelfMask:
    """The beams that see the robot's own body (``SelfMaskConfig``), applied to cleaned scans.

    ``apply`` sets the masked beams of a cleaned scan to ``INVALID`` in place and returns it;
    ``masked`` is the bool mask found so far (learned beams, and the footprint's on the last
    scan), ``learned`` the beams learned from the run's first seconds.
    """

    def __init__(self, config: SelfMaskConfig, spec: ScanSpec) -> None:  # noqa: D107
        self.config = config
        self.spec = spec
        n = spec.n_beams
        self.learned = np.zeros(n, dtype=bool)
        self.masked = np.zeros(n, dtype=bool)
        self._cos = np.cos(spec.bearings())
        self._sin = np.sin(spec.bearings())
        self._start_t: float | None = None
        self._ref = np.full(n, np.nan)  # each beam's reading when its still run began
        self._travel = np.zeros(n)  # path length and turn since then, m and rad
        self._turn = np.zeros(n)
        self._last: tuple[float, float, float] | None = None
        self._last_t = 0.0

    @property
    def learning(self) -> bool:
        """Whether beams are still being learned (within ``learn_s`` of the first scan)."""
        return self.config.learn_s > 0 and (
            self._start_t is None or self._last_t - self._start_t <= self.config.learn_s
        )

    def apply(self, t: float, odometry: tuple[float, float, float], ranges: np.ndarray):
        """Mask a cleaned scan taken at ``t`` with the robot at ``odometry`` (x, y, theta)."""
        c = self.config
        if self._start_t is None:
            self._start_t = t
        self._last_t = t
        if self.learning:
            self._learn(odometry, ranges)
        mask = self.learned
        box = c.footprint
        if box is not None:
            lx = ranges * self._cos
            ly = ranges * self._sin
            inside = (ranges > 0) & (lx >= box[0]) & (lx <= box[2])
            inside &= (ly >= box[1]) & (ly <= box[3])
            mask = mask | inside
        self.masked = mask
        if mask.any():
            ranges[mask] = INVALID
        return ranges

    def _learn(self, odometry: tuple[float, float, float], ranges: np.ndarray) -> None:
        c = self.config
        x, y, th = (float(v) for v in odometry)
        if self._last is not None:
            step = math.hypot(x - self._last[0], y - self._last[1])
            turn = abs((th - self._last[2] + math.pi) % (2 * math.pi) - math.pi)
            self._travel += step
            self._turn += turn
        self._last = (x, y, th)
        near = (ranges > 0.0) & (ranges < c.body_range)  # returns only: an invalid beam
        # (a NaN outdoors, the sky) may read again later, and is left alone
        still = near & (np.abs(ranges - self._ref) <= c.tolerance + c.tolerance_share * ranges)
        restart = ~still  # NaN reference (the first scan) restarts too
        self._ref[restart] = ranges[restart]
        self._travel[restart] = 0.0
        self._turn[restart] = 0.0
        self._ref[~near] = np.nan
        self.learned |= still & (self._travel >= c.min_travel) & (self._turn >= c.min_turn)
