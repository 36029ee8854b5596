"""Walking paths: where a walker is after walking a distance along its waypoints, looped or back and forth."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from sim.errors import ScenarioError

Point = tuple[float, float]


class WalkPath:
    """A walker's route: the polyline through its waypoints, walked over and over.

    With ``loop`` the route closes (after the last waypoint the walker heads back to the first);
    without, the walker turns round at each end and walks back (there and back, forever).

    Args:
        waypoints: at least two points, m; consecutive points must differ.
        loop: close the route instead of walking it back and forth.

    >>> path = WalkPath([(0.0, 0.0), (2.0, 0.0)], loop=False)
    >>> path.length, path.at(3.0)
    (4.0, (1.0, 0.0, 3.141592653589793))
    """

    def __init__(self, waypoints: Sequence[Point], loop: bool = True) -> None:
        points = [(float(x), float(y)) for x, y in waypoints]
        if len(points) < 2:
            raise ScenarioError(f"a walk needs at least two waypoints, actual count: {len(points)}")
        route = points + [points[0]] if loop else points + points[-2::-1]
        self.waypoints = tuple(points)
        self.loop = loop
        self._points = np.array(route, dtype=np.float64)
        legs = np.diff(self._points, axis=0)
        self._lengths = np.hypot(legs[:, 0], legs[:, 1])
        if np.any(self._lengths == 0.0):
            raise ScenarioError("consecutive waypoints of a walk must differ")
        self._headings = np.arctan2(legs[:, 1], legs[:, 0])
        self._starts = np.concatenate(([0.0], np.cumsum(self._lengths)))
        self.length = float(self._starts[-1])
        """The route's length once round, m."""

    def legs(self) -> list[tuple[Point, Point]]:
        """The route's straight legs, in walking order, once round (each leg once)."""
        n = len(self.waypoints)
        pairs = [(self.waypoints[i], self.waypoints[i + 1]) for i in range(n - 1)]
        if self.loop:
            pairs.append((self.waypoints[-1], self.waypoints[0]))
        return pairs

    def at(self, distance: float) -> tuple[float, float, float]:
        """Where the walker is after walking ``distance`` m from the first waypoint: x, y, heading."""
        s = math.fmod(distance, self.length)
        if s < 0:
            s += self.length
        k = int(np.searchsorted(self._starts, s, side="right")) - 1
        k = min(max(k, 0), len(self._lengths) - 1)
        u = (s - self._starts[k]) / self._lengths[k]
        a, b = self._points[k], self._points[k + 1]
        return (
            float(a[0] + u * (b[0] - a[0])),
            float(a[1] + u * (b[1] - a[1])),
            float(self._headings[k]),
        )
