"""Situated views of a catalogue kind cast from the simulator's geometry: for tests and benchmarks.

These views come from the truth (exact poses, a ray caster), never from perception: they are the
controlled input that the shape algorithms are checked and timed on, and nothing the robot learns
from. ``ontogeny.experiments.classify`` learns shapes from the robot's own views instead.
"""

from __future__ import annotations

import math

import numpy as np

from kb.ontology import SituatedView
from sim.lidar import LidarConfig, cast_rays
from sim.objects import CATALOGUE, ObjectKind
from sim.sensors import Pose


def kind_primitives(kind: ObjectKind | str, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    """The kind's outline at ``pose`` as the ray caster's segments (N, 4) and circles (M, 3)."""
    kind = CATALOGUE[kind] if isinstance(kind, str) else kind
    segments = []
    for polygon in kind.polygons:
        corners = pose.to_world(np.array(polygon, dtype=np.float64))
        segments += [(*corners[j], *corners[(j + 1) % len(corners)]) for j in range(len(corners))]
    circles = [(*pose.to_world(np.array([[cx, cy]]))[0], r) for cx, cy, r in kind.circles]
    return (
        np.array(segments, dtype=np.float64).reshape(-1, 4),
        np.array(circles, dtype=np.float64).reshape(-1, 3),
    )


def circle_views(
    kind: ObjectKind | str,
    pose: Pose = Pose(0.0, 0.0, 0.0),  # noqa: B008 (immutable)
    *,
    n_views: int = 20,
    radius: float = 1.2,
    noise: float = 0.01,
    pose_noise: tuple[float, float] = (0.0, 0.0),
    rng: np.random.Generator | int | None = 0,
    tracker: int = 1,
    start: float = 0.0,
    sweep: float = 2 * math.pi,
) -> tuple[SituatedView, ...]:
    """Views of one object from ``n_views`` points on a circle around it, each facing it.

    Args:
        kind: the catalogue kind (or name).
        pose: the object's pose.
        n_views: how many views, evenly spaced over ``sweep`` radians from ``start``.
        radius: the circle's radius about the object's centroid, m.
        noise: the range noise's standard deviation, m (the simulator's laser: 0.01).
        pose_noise: standard deviations (m, rad) of the error put on each view's pose, as a
            localizer's would be.
        rng: the noise's generator or seed.
        tracker: the views' tracker id.

    The support is every beam that hits the object (the sight is clear: no room around it).
    """
    rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    segments, circles = kind_primitives(kind, pose)
    config = LidarConfig()
    bearings = config.bearings()
    views = []
    for k in range(n_views):
        around = start + sweep * k / n_views
        x = pose.x + radius * math.cos(around)
        y = pose.y + radius * math.sin(around)
        heading = around + math.pi
        ranges, hit = cast_rays(x, y, heading, bearings, segments, circles, config.range_max)
        ranges = np.where(
            hit >= 0, ranges + noise * rng.standard_normal(ranges.size), config.range_max
        )
        support = tuple(int(i) for i in np.flatnonzero(hit >= 0))
        ex, eth = pose_noise
        views.append(
            SituatedView(
                tracker,
                start + k * 0.1,
                (x + ex * rng.standard_normal(), y + ex * rng.standard_normal()),
                heading + eth * rng.standard_normal(),
                support,
                tuple(float(r) for r in ranges),
            )
        )
    return tuple(views)
