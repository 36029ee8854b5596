"""Situated views (Eq 8): which ticks' views of a tracked object a shape percept keeps.

The rule (``ViewSelector.offer``): a tick's view of the followed object is *eligible* when its
snapshot has at least ``min_support`` readings, its support keeps ``edge`` beams away from both
ends of the scan (both bounding rays exist and the object is not cut by the edge of the field of
view), and its mean bearing is within ``max_bearing`` of straight ahead. An eligible
view is *kept* when it is the first, or when the robot has moved around the object since the last
kept view: its bearing seen from the object's centre estimate has changed by at least
``min_turn`` or its distance to it by at least ``min_step``. At most ``max_views`` are kept (the
first ones: with the default 15 degrees, 20 views cover most of a turn around the object).

The object's centre estimate is the running mean of its snapshots' circle centres, in the map
frame of the robot's own pose estimates: perception only, never the simulator's truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from kb.ontology import SituatedView, Snapshot
from sim.sensors import Pose, wrap_angle


@dataclass(frozen=True)
class ViewConfig:
    """The view selection rule's settings (module doc)."""

    min_support: int = 3
    edge: int = 3
    max_bearing: float = math.radians(60.0)
    min_turn: float = math.radians(15.0)
    min_step: float = 0.3
    max_views: int = 20


@dataclass
class ViewSelector:
    """Collects the situated views of one followed object, tick by tick (module doc's rule).

    Args:
        config: the rule's settings.
    """

    config: ViewConfig = field(default_factory=ViewConfig)
    views: list[SituatedView] = field(default_factory=list)
    _kept_at: list[tuple[float, float]] = field(default_factory=list)
    _centres: list[tuple[float, float]] = field(default_factory=list)

    @property
    def centre(self) -> tuple[float, float] | None:
        """The object's centre estimate (mean snapshot centre), map frame, or None."""
        if not self._centres:
            return None
        x, y = np.mean(np.asarray(self._centres), axis=0)
        return float(x), float(y)

    @property
    def full(self) -> bool:
        return len(self.views) >= self.config.max_views

    def offer(self, t: float, pose: Pose, snapshot: Snapshot, ranges: np.ndarray) -> bool:
        """Offer this tick's snapshot of the followed object; return whether its view was kept."""
        self._centres.append(snapshot.center)
        support = snapshot.support
        n = len(ranges)
        cfg = self.config
        if (
            len(support) < cfg.min_support
            or support[0] < cfg.edge
            or support[-1] > n - 1 - cfg.edge
        ):
            return False
        middle = (support[0] + support[-1]) / 2
        if abs(middle - (n - 1) / 2) * (math.pi / (n - 1)) > cfg.max_bearing:
            return False
        if self.full:
            return False
        cx, cy = self.centre  # type: ignore[misc]
        bearing = math.atan2(pose.y - cy, pose.x - cx)
        distance = math.hypot(pose.x - cx, pose.y - cy)
        if self._kept_at:
            b0, d0 = self._kept_at[-1]
            if (
                abs(wrap_angle(bearing - b0)) < self.config.min_turn
                and abs(distance - d0) < self.config.min_step
            ):
                return False
        tracker = snapshot.tracker if snapshot.tracker is not None else -1
        self.views.append(
            SituatedView(
                tracker,
                float(t),
                (float(pose.x), float(pose.y)),
                float(pose.theta),
                tuple(int(i) for i in support),
                tuple(float(r) for r in ranges),
            )
        )
        self._kept_at.append((bearing, distance))
        return True

    def of_tracker(self, tracker: int) -> tuple[SituatedView, ...]:
        """The kept views, all named as views of ``tracker`` (the object followed across a
        tracker's end and its successor's birth is one object)."""
        return tuple(
            SituatedView(tracker, v.t, v.loc, v.head, v.support, v.ranges) for v in self.views
        )
