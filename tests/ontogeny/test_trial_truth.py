"""The babbling trials' evaluation truth and placement, made cheaper, say what they said before."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pymunk

from ontogeny.experiments.action_trials import (
    HEAVY_KINDS,
    PUSHABLE_KINDS,
    _hits_object,
    _in_front,
)
from sim.objects import CATALOGUE
from sim.robot import ROBOT_RADIUS
from sim.sensors import Pose


def test_what_most_support_beams_hit_is_what_counter_most_common_says():
    """Ties go to what the first beam hit, as ``Counter.most_common`` breaks them; with two
    objects among the beams each is counted on its own (3 of one, 2 of another, 4 walls: a wall)."""
    rng = np.random.default_rng(2)
    for _ in range(2000):
        owners = rng.integers(0, int(rng.integers(2, 4)), 181).tolist()
        support = tuple(sorted(rng.choice(181, int(rng.integers(1, 12)), replace=False).tolist()))
        expected = Counter(owners[i] for i in support).most_common(1)[0][0] > 0
        assert _hits_object(owners, support) == expected
    assert _hits_object([1, 0, 1, 0], (0, 1, 2, 3)) and not _hits_object([0, 1, 1, 0], (0, 1, 2, 3))
    assert not _hits_object([1, 1, 1, 2, 2, 0, 0, 0, 0], tuple(range(9)))


def _in_front_built_anew(
    kind: str, robot: Pose, bearing: float, theta: float, clearance: float
) -> tuple[float, float]:
    """``_in_front`` as it was: a new body of the kind built at every try."""
    heading = robot.theta + bearing
    reach = ROBOT_RADIUS + CATALOGUE[kind].radius + clearance
    for _ in range(4):
        x = robot.x + reach * math.cos(heading)
        y = robot.y + reach * math.sin(heading)
        _, shapes = CATALOGUE[kind].build(Pose(x, y, theta), pymunk.Body.KINEMATIC)
        for shape in shapes:
            shape.cache_bb()
        nearest = min(s.point_query((robot.x, robot.y)).distance for s in shapes)
        reach -= nearest - ROBOT_RADIUS - clearance
    return robot.x + reach * math.cos(heading), robot.y + reach * math.sin(heading)


def test_the_object_is_placed_where_a_new_body_per_try_placed_it():
    """``_in_front`` moves one kept probe body per kind: the same spots, bit for bit, as a new
    body built at every try, every kind (polygons and circles), in any order of calls."""
    rng = np.random.default_rng(5)
    for _ in range(300):
        kind = str(rng.choice(PUSHABLE_KINDS + HEAVY_KINDS))
        robot = Pose(*rng.uniform(1.0, 3.0, 2), float(rng.uniform(-math.pi, math.pi)))
        bearing, theta = rng.uniform(-1.4, 1.4), rng.uniform(-math.pi, math.pi)
        clearance = float(rng.uniform(0.0, 1.5))
        args = (kind, robot, float(bearing), float(theta), clearance)
        assert _in_front(*args) == _in_front_built_anew(*args)
