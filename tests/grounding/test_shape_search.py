"""The compiled shape-distance search: its kernel against ``_pair``, its Jacobian against finite
differences, its minima against the previous optimiser's (``shape_distance_baseline``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.shapes.shape import _pair, consistent_shape, pack
from grounding.shapes.shape_search import (
    _cost,
    _cost_jacobian,
    _geometry,
    _local,
    _packed,
    cross_cost,
    prepare,
    shape_distance,
    shape_distance_baseline,
)
from ontogeny.experiments.synthetic_views import circle_views
from sim.sensors import Pose


def _model(kind: str, k: int, occasion: int, views: int = 12):
    pose = Pose(float(occasion), float(k), 0.7 * k + occasion)
    return consistent_shape(
        pack(
            circle_views(
                kind, pose, n_views=views, pose_noise=(0.01, 0.01), rng=[k, occasion],
                start=0.4 * occasion,
            )
        )
    )  # fmt: skip


def test_local_error_is_the_kernels_and_its_derivative_the_pieces() -> None:
    model = pack(circle_views("chair", Pose(0.5, -0.2, 0.3), n_views=6, rng=2))
    geometry = _geometry(model.bounds, model.ranges, model.angle_min, model.angle_increment)
    rng = np.random.default_rng(5)
    checked = 0
    for j in range(model.n_views):
        # Readings of every kind: around the object (inside the wedge, in front of and behind
        # b's readings), beside it and behind the sensor.
        pose = Pose(*model.poses[j])
        centre = model.world_points().mean(axis=0)
        points = centre + rng.normal(0.0, 0.4, (300, 2))
        local = pose.to_local(points)
        for qx, qy in local:
            ex, ey, *_ = _local(
                qx, qy, geometry, j, model.ranges, model.angle_min, model.angle_increment, True
            )
            wx, wy = pose.to_world(np.array([[qx, qy]]))[0]
            c, s = math.cos(pose.theta), math.sin(pose.theta)
            px, py = _pair(
                wx, wy, pose.x, pose.y, c, s, model.bounds[j, 0], model.bounds[j, 1],
                model.ranges[j], model.angle_min, model.angle_increment,
            )  # fmt: skip
            assert (ex, ey) == pytest.approx((px, py), abs=1e-9)
            # de/dq against central differences, where both sides lie on one piece.
            h = 1e-7
            _, _, f00, f01, f10, f11 = _local(
                qx, qy, geometry, j, model.ranges, model.angle_min, model.angle_increment, True
            )
            for col, (dx, dy) in enumerate(((h, 0.0), (0.0, h))):
                plus = _local(qx + dx, qy + dy, geometry, j, model.ranges, model.angle_min,
                              model.angle_increment, False)  # fmt: skip
                minus = _local(qx - dx, qy - dy, geometry, j, model.ranges, model.angle_min,
                               model.angle_increment, False)  # fmt: skip
                forward = ((plus[0] - ex) / h, (plus[1] - ey) / h)
                backward = ((ex - minus[0]) / h, (ey - minus[1]) / h)
                if max(abs(forward[0] - backward[0]), abs(forward[1] - backward[1])) > 1e-3:
                    continue  # a seam between pieces
                column = (f00, f10) if col == 0 else (f01, f11)
                assert column == pytest.approx(forward, abs=1e-4)
                checked += 1
    assert checked > 1000


def test_normal_equations_match_finite_differences_of_the_cost() -> None:
    a, b = _model("l-shape", 0, 0), _model("l-shape", 0, 1)
    wa, va, ga = _packed(a)
    wb, _, gb = _packed(b)
    vb = np.empty((b.n_views, 4))
    hess, grad = np.empty((3, 3)), np.empty(3)
    match = shape_distance(a, b)
    rng = np.random.default_rng(1)
    agreed = 0
    for _ in range(20):
        t = np.array(match.transform) + rng.normal(0.0, [0.01, 0.01, 0.02])
        cost = _cost_jacobian(
            wa, va, ga, a.ranges, wb, b.poses, gb, b.ranges, t, a.angle_min, a.angle_increment,
            vb, hess, grad,
        )  # fmt: skip
        full = _cost(
            wa, va, ga, a.ranges, wb, b.poses, gb, b.ranges, t, a.angle_min, a.angle_increment,
            np.inf, vb,
        )  # fmt: skip
        assert cost == pytest.approx(full, rel=1e-12)
        numeric = np.empty(3)
        for c in range(3):
            step = np.zeros(3)
            step[c] = 1e-7
            up = _cost(wa, va, ga, a.ranges, wb, b.poses, gb, b.ranges, t + step, a.angle_min,
                       a.angle_increment, np.inf, vb)  # fmt: skip
            down = _cost(wa, va, ga, a.ranges, wb, b.poses, gb, b.ranges, t - step, a.angle_min,
                         a.angle_increment, np.inf, vb)  # fmt: skip
            numeric[c] = (up - down) / 2e-7 / 2.0  # d(cost/2)/dT = J^T e
        if np.allclose(grad, numeric, rtol=1e-3, atol=1e-6 * max(1.0, np.abs(numeric).max())):
            agreed += 1
    # A cost summed over thousands of piecewise-smooth terms may straddle a seam now and then.
    assert agreed >= 16


def test_fast_search_finds_the_baselines_minimum() -> None:
    kinds = ["chair", "box-medium", "recycle-bin", "l-shape"]
    shapes = [_model(kind, k, occasion) for k, kind in enumerate(kinds) for occasion in range(2)]
    names = [kind for kind in kinds for _ in range(2)]
    same, different = [], []
    for i in range(len(shapes)):
        for j in range(i + 1, len(shapes)):
            fast = shape_distance(shapes[i], shapes[j])
            old = shape_distance_baseline(shapes[i], shapes[j])
            # The reported d is mu(A u T(B)) at the reported T.
            assert cross_cost(
                shapes[i].thinned(6), shapes[j].thinned(6), fast.transform
            ) == pytest.approx(fast.distance, rel=1e-9)
            (same if names[i] == names[j] else different).append(fast.distance / old.distance)
    # Same kind (the chair included): as low as the baseline's minimum, within 5 %.
    assert max(same) < 1.05
    # Different kinds: the same minimum within 30 % (half of them within 2 %), never far lower
    # than a real minimum would allow.
    assert max(different) < 1.3 and np.median(different) < 1.02


def test_giving_up_on_far_pairs_keeps_every_decided_pair_exact() -> None:
    """``beyond``: a pair searched whole has the very d it had without it; a pair given up on is
    truly farther than ``beyond``, and so is its estimate."""
    kinds = ("cylinder", "hexagon", "box-small", "chair")
    shapes = [_model(kind, k, occasion) for k, kind in enumerate(kinds) for occasion in (0, 1)]
    beyond = 1e-4
    exact = bounded = 0
    for i in range(len(shapes)):
        for j in range(i + 1, len(shapes)):
            full = shape_distance(shapes[i], shapes[j])
            fast = shape_distance(shapes[i], shapes[j], beyond=beyond)
            if fast.exact:
                exact += 1
                assert fast.distance == full.distance and fast.transform == full.transform
            else:
                bounded += 1
                assert fast.distance > beyond and full.distance > beyond
    # Both happen: the near pairs (one kind, cylinder and hexagon) are searched whole.
    assert exact >= len(kinds) and bounded >= 6
    same = shape_distance(shapes[0], shapes[1], beyond=beyond)
    assert same.exact


def test_a_prepared_shape_carries_what_d_reads_and_gives_the_same_d() -> None:
    """``prepare``: d between prepared shapes (sent through a pickle, as to a worker) is d
    between fresh ones, bit for bit, and the prepared copy needs no thinning of its own."""
    import pickle

    a, b = _model("box-small", 0, 0), _model("box-medium", 1, 1)
    fresh = shape_distance(a, b)
    a2, b2 = (pickle.loads(pickle.dumps(prepare(s))) for s in (_model("box-small", 0, 0),
                                                               _model("box-medium", 1, 1)))  # fmt: skip
    assert 6 in b2._thin and "packed" in b2._thin[6]._thin
    again = shape_distance(a2, b2)
    assert again.distance == fresh.distance and again.transform == fresh.transform


def test_the_thorough_search_aligns_a_chair_pair_the_default_search_misses() -> None:
    """``thorough``: two synthetic occasions of the chair (four thin legs), whose alignment the
    default search misses (d 8.5e-3 m^2), are aligned when the poor d is searched again (d about
    their own mu); a pair the default already aligns keeps its d and T, and the thorough d is
    never above the default's when both searched the whole way."""
    from ontogeny.experiments.near_neighbours import synthetic_shape
    from sim.objects import CATALOGUE

    one, seven = (synthetic_shape(CATALOGUE["chair"], seed) for seed in (1, 7))
    missed = shape_distance(one, seven)
    found = shape_distance(one, seven, thorough=True)
    assert missed.distance > 1e-3
    assert found.distance < 3 * max(one.mu, seven.mu) and found.distance < 3e-5
    kinds = ("cylinder", "hexagon", "box-small", "chair")
    shapes = [_model(kind, k, occasion) for k, kind in enumerate(kinds) for occasion in (0, 1)]
    for i in range(len(shapes)):
        for j in range(i + 1, len(shapes)):
            default = shape_distance(shapes[i], shapes[j])
            again = shape_distance(shapes[i], shapes[j], thorough=True)
            assert again.distance <= default.distance
            if default.distance <= 3 * max(shapes[i].mu, shapes[j].mu):
                assert again.transform == default.transform


def test_the_thorough_search_searches_an_alike_pair_given_up_on_the_whole_way() -> None:
    """With ``beyond`` and ``thorough``, a pair of alike size (``_alike``) is never left as a
    bound: the chair pair above is given up on by the first pass and found by the whole search."""
    from ontogeny.experiments.near_neighbours import synthetic_shape
    from sim.objects import CATALOGUE

    one, seven = (synthetic_shape(CATALOGUE["chair"], seed) for seed in (1, 7))
    first = shape_distance(one, seven, beyond=1e-4)
    whole = shape_distance(one, seven, beyond=1e-4, thorough=True)
    assert whole.exact and whole.distance < 3e-5
    assert not first.exact or first.distance > 1e-3
