"""The scan the perceiver was built for, and the rule that cleans a raw scan before any use.

The cleaning rule (a recorded log or a real sensor may send anything):

- NaN and +/-inf are "no return": the beam reads ``range_max``;
- a negative reading, or one below ``range_min``, is "no return" too (the sensor saw nothing it
  can measure), so it reads ``range_max``;
- a reading above ``range_max`` is saturated to ``range_max``; so is one within float32 rounding
  of it (scans hold float32: 8.183 reads 8.1829996, which must still mean "no return").

Every later stage treats a reading equal to ``range_max`` as "nothing there": it is never an
obstacle and never dynamic, and the map neither clears nor marks cells along it (a no-return
says nothing about how far the beam went).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from kb.errors import ConfigurationError, PerceptionError
from sim.sensors import ANGLE_INCREMENT, ANGLE_MIN, N_BEAMS, LaserScan

_FLOAT32_EPS = 4.0 * float(np.finfo(np.float32).eps)
"""Relative: a reading this close below range_max is range_max rounded to float32."""
_ANGLE_TOLERANCE = 1e-6
"""Radians: two fields of view within this are the same (logs print angles with few digits)."""


@dataclass(frozen=True)
class ScanSpec:
    """The beam layout a pipeline is built for: the number of beams and their bearings.

    Args:
        n_beams: the number of beams.
        angle_min: bearing of beam 0 about the heading, rad.
        angle_increment: bearing step between consecutive beams, rad.
    """

    n_beams: int = N_BEAMS
    angle_min: float = ANGLE_MIN
    angle_increment: float = ANGLE_INCREMENT

    def __post_init__(self) -> None:
        if self.n_beams < 1:
            raise ConfigurationError(
                f"a scan needs at least one beam, actual value: {self.n_beams}"
            )
        if not (math.isfinite(self.angle_increment) and self.angle_increment > 0):
            raise ConfigurationError(
                f"angle_increment must be positive, actual value: {self.angle_increment}"
            )

    @classmethod
    def of(cls, scan: LaserScan) -> ScanSpec:
        """The spec of a given scan."""
        return cls(scan.n, float(scan.angle_min), float(scan.angle_increment))

    def describe(self) -> str:
        """``181 beams from -90 to 90 degrees, 1 degree apart``."""
        first = math.degrees(self.angle_min)
        last = math.degrees(self.angle_min + (self.n_beams - 1) * self.angle_increment)
        step = math.degrees(self.angle_increment)
        return f"{self.n_beams} beams from {first:g} to {last:g} degrees, {step:g} degree(s) apart"

    def bearings(self) -> np.ndarray:
        """Each beam's bearing about the heading, rad (float64[n])."""
        return self.angle_min + self.angle_increment * np.arange(self.n_beams, dtype=np.float64)

    def check(self, scan: LaserScan) -> None:
        """Raise ``PerceptionError`` when ``scan`` has another beam count or field of view.

        >>> ScanSpec(3, 0.0, 0.1).check(LaserScan(0.0, [1.0, 1.0], 0.0, 0.1))
        Traceback (most recent call last):
        ...
        kb.errors.PerceptionError: the scan must have the layout the perceiver was built for (3 beams from 0 to 11.4592 degrees, 5.72958 degree(s) apart), actual layout: 2 beams from 0 to 5.72958 degrees, 5.72958 degree(s) apart
        """
        same = (
            scan.n == self.n_beams
            and abs(scan.angle_min - self.angle_min) <= _ANGLE_TOLERANCE
            and abs(scan.angle_increment - self.angle_increment) <= _ANGLE_TOLERANCE / self.n_beams
        )
        if not same:
            raise PerceptionError(
                f"the scan must have the layout the perceiver was built for ({self.describe()}), "
                f"actual layout: {ScanSpec.of(scan).describe()}"
            )


def clean_ranges(ranges: np.ndarray, range_min: float, range_max: float) -> np.ndarray:
    """Apply the module's cleaning rule to raw ranges; return a new float64 array.

    >>> clean_ranges(np.array([np.nan, -1.0, 0.01, 1.5, 9.0, np.inf]), 0.02, 8.0).tolist()
    [8.0, 8.0, 8.0, 1.5, 8.0, 8.0]
    """
    return _clean(np.ascontiguousarray(ranges), float(range_min), float(range_max), _FLOAT32_EPS)


@numba.njit(cache=True)
def _clean(ranges: np.ndarray, range_min: float, range_max: float, eps: float) -> np.ndarray:
    out = np.empty(ranges.shape[0], dtype=np.float64)
    saturated = range_max * (1.0 - eps)
    for i in range(ranges.shape[0]):
        r = float(ranges[i])
        # NaN fails every comparison, so it lands in the no-return branch.
        out[i] = r if (range_min <= r < saturated) else range_max
    return out


def clean_scan(scan: LaserScan, spec: ScanSpec) -> np.ndarray:
    """Check ``scan`` against ``spec`` and return its cleaned ranges (float64[n], m)."""
    spec.check(scan)
    return clean_ranges(scan.ranges, float(scan.range_min), float(scan.range_max))
