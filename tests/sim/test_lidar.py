"""Tests of the laser: exact hits against pymunk, closed forms and a plain-Python caster; noise."""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pytest

from sim.lidar import Geometry, Lidar, LidarConfig, cast_rays, shape_geometry
from sim.sensors import Pose

EXACT = LidarConfig(noise_sigma=0.0, dropout_prob=0.0)


def reference_cast(ox, oy, heading, bearings, segments, circles, range_max):
    """A plain-Python caster, written independently: vectors, a 2x2 solve and the quadratic."""
    ranges, hits = [], []
    n_seg = len(segments)
    for bearing in bearings:
        d = np.array([math.cos(heading + bearing), math.sin(heading + bearing)])
        best, best_k = range_max, -1
        for k, (x1, y1, x2, y2) in enumerate(segments):
            # [d, -(b - a)] [t, u]^T = a - o
            m = np.array([[d[0], -(x2 - x1)], [d[1], -(y2 - y1)]])
            if abs(np.linalg.det(m)) < 1e-15:
                continue
            t, u = np.linalg.solve(m, np.array([x1 - ox, y1 - oy]))
            if 0.0 <= t < best and 0.0 <= u <= 1.0:
                best, best_k = t, k
        for k, (cx, cy, r) in enumerate(circles):
            f = np.array([ox - cx, oy - cy])
            # |f + t d|^2 = r^2  <=>  t^2 + 2 (f.d) t + |f|^2 - r^2 = 0
            b, c = float(f @ d), float(f @ f) - r * r
            if b * b - c < 0:
                continue
            t = -b - math.sqrt(b * b - c)
            if 0.0 <= t < best:
                best, best_k = t, n_seg + k
        ranges.append(best)
        hits.append(best_k)
    return np.array(ranges), np.array(hits)


def random_space(rng: np.random.Generator, n_objects: int = 6):
    """A pymunk space: a walled room of random size and random boxes, polygons, circles, sticks."""
    w, h = rng.uniform(3.0, 9.0), rng.uniform(3.0, 9.0)
    space = pymunk.Space()
    sb = space.static_body
    corners = [(0, 0), (w, 0), (w, h), (0, h)]
    shapes: list[pymunk.Shape] = [
        pymunk.Segment(sb, corners[i], corners[(i + 1) % 4], 0.0) for i in range(4)
    ]
    for i in range(n_objects):
        body = pymunk.Body(1.0, 1.0)
        body.position = (float(rng.uniform(0.3, w - 0.3)), float(rng.uniform(0.3, h - 0.3)))
        body.angle = float(rng.uniform(-math.pi, math.pi))
        kind = i % 4
        if kind == 0:
            shape = pymunk.Poly.create_box(body, tuple(rng.uniform(0.1, 0.8, 2)))
        elif kind == 1:
            # pymunk takes the convex hull of the points
            shape = pymunk.Poly(body, [tuple(p) for p in rng.uniform(-0.4, 0.4, (6, 2))])
        elif kind == 2:
            offset = tuple(rng.uniform(-0.2, 0.2, 2))
            shape = pymunk.Circle(body, float(rng.uniform(0.05, 0.4)), offset)
        else:
            a, b = rng.uniform(-0.5, 0.5, (2, 2))
            shape = pymunk.Segment(body, tuple(a), tuple(b), 0.0)
        space.add(body, shape)
        shapes.append(shape)
    space.add(*shapes[:4])
    return space, shapes, (w, h)


def free_origin(rng, space, room, clearance=0.05):
    """A point inside the room and at least ``clearance`` from every shape."""
    w, h = room
    while True:
        p = (float(rng.uniform(0.1, w - 0.1)), float(rng.uniform(0.1, h - 0.1)))
        q = space.point_query_nearest(p, clearance, pymunk.ShapeFilter())
        if q is None:
            return p


def test_cast_rays_agrees_with_pymunk_segment_query_on_10000_random_rays():
    rng = np.random.default_rng(20240502)
    range_max = 8.0
    n_rays = hits_seen = 0
    for _ in range(50):
        space, shapes, room = random_space(rng)
        geometry = shape_geometry(shapes)
        for _ in range(2):
            ox, oy = free_origin(rng, space, room)
            heading = float(rng.uniform(-math.pi, math.pi))
            # a laser's fan of random width and resolution (the caster's fast path), and rays in
            # random directions (its general path)
            n_fan = int(rng.integers(2, 200))
            fan = float(rng.uniform(-math.pi, 0)) + np.arange(n_fan) * rng.uniform(0.001, 0.03)
            for bearings in (fan, rng.uniform(-math.pi, math.pi, 40)):
                ranges, hit = cast_rays(
                    ox, oy, heading, bearings, geometry.segments, geometry.circles, range_max
                )
                for i, bearing in enumerate(bearings):
                    a = heading + bearing
                    end = (ox + range_max * math.cos(a), oy + range_max * math.sin(a))
                    q = space.segment_query_first((ox, oy), end, 0.0, pymunk.ShapeFilter())
                    if q is None:
                        assert hit[i] == -1
                        assert ranges[i] == range_max
                    else:
                        expected = q.alpha * range_max
                        assert abs(ranges[i] - expected) < 1e-6, (i, ranges[i], expected)
                        assert geometry.owner_of(int(hit[i])) == shapes.index(q.shape)
                        hits_seen += 1
                    n_rays += 1
    assert n_rays >= 10_000
    # the rooms are small enough that nearly every ray hits something
    assert hits_seen > 0.9 * n_rays


def test_the_fan_and_the_general_path_agree_exactly():
    rng = np.random.default_rng(9)
    bearings = LidarConfig().bearings()
    for range_max in (8.0, 1.5):
        for _ in range(20):
            space, shapes, room = random_space(rng, n_objects=10)
            geometry = shape_geometry(shapes)
            ox, oy = free_origin(rng, space, room)
            heading = float(rng.uniform(-4.0, 4.0))
            order = rng.permutation(bearings.size)  # no longer a fan
            fan = cast_rays(
                ox, oy, heading, bearings, geometry.segments, geometry.circles, range_max
            )
            general = cast_rays(
                ox, oy, heading, bearings[order], geometry.segments, geometry.circles, range_max
            )
            assert np.array_equal(fan[0][order], general[0])
            assert np.array_equal(fan[1][order], general[1])


def test_cast_rays_agrees_with_plain_python_reference():
    rng = np.random.default_rng(7)
    for _ in range(10):
        space, shapes, room = random_space(rng, n_objects=8)
        geometry = shape_geometry(shapes)
        ox, oy = free_origin(rng, space, room)
        heading = float(rng.uniform(-math.pi, math.pi))
        bearings = LidarConfig().bearings()
        # short rays too, so that some beams hit nothing
        for range_max in (8.0, 1.0):
            got = cast_rays(
                ox, oy, heading, bearings, geometry.segments, geometry.circles, range_max
            )
            want = reference_cast(
                ox, oy, heading, bearings, geometry.segments, geometry.circles, range_max
            )
            np.testing.assert_allclose(got[0], want[0], rtol=0, atol=1e-9)
            np.testing.assert_array_equal(got[1], want[1])


def test_closed_form_hits_on_a_circle():
    cx, cy, r = 3.0, 1.0, 0.5
    geometry = Geometry(circles=[[cx, cy, r]], owners=[0], n_shapes=1)
    ox, oy = 1.0, 0.0
    d = math.hypot(cx - ox, cy - oy)
    toward = math.atan2(cy - oy, cx - ox)
    # off the centre line by phi, the entry distance is d cos(phi) - sqrt(r^2 - d^2 sin^2(phi))
    phis = np.array([0.0, 0.05, -0.1, 0.2, 0.3])
    assert np.all(np.abs(d * np.sin(phis[:4])) < r) and abs(d * math.sin(phis[4])) > r
    ranges, hit = cast_rays(ox, oy, toward, phis, geometry.segments, geometry.circles, 8.0)
    expected = d * np.cos(phis[:4]) - np.sqrt(r * r - (d * np.sin(phis[:4])) ** 2)
    np.testing.assert_allclose(ranges[:4], expected, rtol=0, atol=1e-12)
    assert list(hit) == [0, 0, 0, 0, -1]
    assert ranges[4] == 8.0


def test_closed_form_hits_on_a_rotated_box_and_the_right_hit_index():
    # a 1 x 2 box centred at (4, 0), turned by 90 degrees: it spans x in [3, 5], y in [-0.5, 0.5]
    space = pymunk.Space()
    body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    body.position = (4.0, 0.0)
    body.angle = math.pi / 2
    box = pymunk.Poly.create_box(body, (1.0, 2.0))
    ball_body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    ball_body.position = (0.0, 2.0)
    ball = pymunk.Circle(ball_body, 0.25)
    space.add(body, box, ball_body, ball)
    geometry = shape_geometry([ball, box])
    assert geometry.segments.shape == (4, 4) and geometry.circles.shape == (1, 3)
    lidar = Lidar(EXACT)
    scan, hit = lidar.scan(0.0, Pose(0.0, 0.0, 0.0), geometry, np.random.default_rng(0))
    bearings = lidar.bearings
    on_face = np.abs(3.0 * np.tan(bearings)) < 0.5 - 1e-9
    np.testing.assert_allclose(
        scan.ranges[on_face], 3.0 / np.cos(bearings[on_face]), rtol=0, atol=1e-5
    )  # float32 ranges
    assert set(geometry.owner_of(hit[on_face])) == {1}
    # straight left (beam 180) sees the ball, 2 - 0.25 m away
    assert geometry.owner_of(int(hit[180])) == 0
    assert scan.ranges[180] == pytest.approx(1.75, abs=1e-6)
    # everything else sees nothing
    others = ~on_face
    others[180] = False
    near_left = np.abs(bearings - math.pi / 2) < math.asin(0.25 / 2.0)
    others &= ~near_left
    assert np.all(hit[others] == -1) and np.all(scan.ranges[others] == 8.0)


def test_beam_order_right_to_left():
    # a 6 x 4 room, robot at (3, 2) facing +y: its right is +x
    sb = pymunk.Space().static_body
    corners = [(0, 0), (6, 0), (6, 4), (0, 4)]
    walls = [pymunk.Segment(sb, corners[i], corners[(i + 1) % 4], 0.0) for i in range(4)]
    lidar = Lidar(EXACT)
    scan, hit = lidar.scan(
        0.0, Pose(3.0, 2.0, math.pi / 2), shape_geometry(walls), np.random.default_rng(0)
    )
    assert scan.ranges[0] == pytest.approx(3.0)  # right: the wall x = 6
    assert scan.ranges[90] == pytest.approx(2.0)  # ahead: the wall y = 4
    assert scan.ranges[180] == pytest.approx(3.0)  # left: the wall x = 0
    assert (hit[0], hit[90], hit[180]) == (1, 2, 3)


def test_the_robot_never_sees_itself_when_its_shape_is_left_out():
    space = pymunk.Space()
    sb = space.static_body
    corners = [(0, 0), (6, 0), (6, 4), (0, 4)]
    walls = [pymunk.Segment(sb, corners[i], corners[(i + 1) % 4], 0.0) for i in range(4)]
    robot = pymunk.Body(20.0, 1.0)
    robot.position = (1.0, 2.0)
    disc = pymunk.Circle(robot, 0.2)
    space.add(*walls, robot, disc)
    lidar = Lidar(EXACT)
    scan, hit = lidar.scan(
        0.0, Pose(1.0, 2.0, 0.0), shape_geometry(walls), np.random.default_rng(0)
    )
    assert np.all(hit >= 0) and scan.ranges.min() == pytest.approx(2.0)
    assert scan.ranges[0] == pytest.approx(2.0) and scan.ranges[180] == pytest.approx(2.0)
    assert scan.ranges[90] == pytest.approx(5.0)
    # documented: from inside a circle, the circle is not seen at all
    with_disc = shape_geometry([disc, *walls])
    scan2, hit2 = lidar.scan(0.0, Pose(1.0, 2.0, 0.0), with_disc, np.random.default_rng(0))
    assert np.array_equal(scan2.ranges, scan.ranges)
    assert not np.any(with_disc.owner_of(hit2) == 0)


def test_surfaces_inside_range_min_give_no_return_and_block_the_beam():
    # a circle whose surface is 0.01 m ahead (it subtends +-65 degrees), a wall 1 m ahead
    geometry = Geometry(
        segments=[[1.0, -9.0, 1.0, 9.0]], circles=[[0.11, 0.0, 0.1]], owners=[0, 1], n_shapes=2
    )
    scan, hit = Lidar(EXACT).scan(0.0, Pose(0.0, 0.0, 0.0), geometry, np.random.default_rng(0))
    assert scan.ranges[90] == 8.0 and hit[90] == -1  # the wall behind the circle is not seen
    assert scan.ranges[20] == pytest.approx(1.0 / math.cos(math.radians(70)), abs=1e-6)
    assert hit[20] == 0


def test_noise_has_the_configured_spread_and_dropouts_their_rate():
    wall = Geometry(segments=[[3.0, -50.0, 3.0, 50.0]], owners=[0], n_shapes=1)
    true = 3.0 / np.cos(LidarConfig().bearings())
    seen = np.abs(3.0 * np.tan(LidarConfig().bearings())) < 7.0  # within 8 m, with margin
    lidar = Lidar(LidarConfig(noise_sigma=0.02, dropout_prob=0.05))
    rng = np.random.default_rng(3)
    errors, lost = [], 0
    n_scans = 300
    for k in range(n_scans):
        scan, hit = lidar.scan(k * 0.1, Pose(0.0, 0.0, 0.0), wall, rng)
        dropped = hit[seen] == -1
        assert np.all(scan.ranges[seen][dropped] == 8.0)
        lost += int(dropped.sum())
        errors.append(scan.ranges[seen][~dropped] - true[seen][~dropped])
    errors = np.concatenate(errors)
    n = seen.sum() * n_scans
    assert abs(errors.std() - 0.02) < 0.0005
    assert abs(errors.mean()) < 0.0005
    # binomial: 5 standard deviations either side
    assert abs(lost - 0.05 * n) < 5 * math.sqrt(n * 0.05 * 0.95)


def test_noisy_hits_beyond_range_max_read_no_return():
    wall = Geometry(segments=[[7.999, -1.0, 7.999, 1.0]], owners=[0], n_shapes=1)
    lidar = Lidar(LidarConfig(noise_sigma=0.05, dropout_prob=0.0))
    rng = np.random.default_rng(0)
    at_max = 0
    for _ in range(50):
        scan, hit = lidar.scan(0.0, Pose(0.0, 0.0, 0.0), wall, rng)
        assert scan.ranges.max() <= 8.0
        assert np.array_equal(hit == -1, scan.ranges == 8.0)
        at_max += int(hit[90] == -1)
    assert 10 < at_max < 40  # about half of the central beams


def test_same_seed_same_scan_bit_for_bit_and_another_seed_differs():
    rng = np.random.default_rng(11)
    space, shapes, room = random_space(rng)
    geometry = shape_geometry(shapes)
    pose = Pose(*free_origin(rng, space, room), 0.7)
    lidar = Lidar(LidarConfig(dropout_prob=0.05))
    a = [lidar.scan(0.0, pose, geometry, np.random.default_rng(5)) for _ in range(2)]
    b = lidar.scan(0.0, pose, geometry, np.random.default_rng(6))
    assert a[0][0] == a[1][0] and np.array_equal(a[0][1], a[1][1])
    assert a[0][0].ranges.tobytes() == a[1][0].ranges.tobytes()
    assert not np.array_equal(a[0][0].ranges, b[0].ranges)


def test_each_scan_draws_the_same_numbers_whatever_the_config():
    geometry = Geometry(segments=[[2.0, -9.0, 2.0, 9.0]], owners=[0], n_shapes=1)
    after = []
    for config in (EXACT, LidarConfig(), LidarConfig(noise_sigma=0.1, dropout_prob=0.5)):
        rng = np.random.default_rng(1)
        Lidar(config).scan(0.0, Pose(0.0, 0.0, 0.0), geometry, rng)
        after.append(rng.random())
    assert after[0] == after[1] == after[2]


def test_shape_geometry_places_shapes_at_their_bodies_poses():
    body = pymunk.Body(1.0, 1.0)
    body.position = (2.0, 1.0)
    body.angle = math.pi / 2
    box = pymunk.Poly.create_box(body, (2.0, 1.0))  # local corners (+-1, +-0.5)
    stick = pymunk.Segment(body, (0.0, 0.0), (1.0, 0.0), 0.3)
    ball = pymunk.Circle(body, 0.4, (1.0, 0.0))
    geometry = shape_geometry([box, stick, ball])
    corners = {(round(x, 9) + 0.0, round(y, 9) + 0.0) for x, y, _, _ in geometry.segments[:4]}
    assert corners == {(1.5, 0.0), (2.5, 0.0), (1.5, 2.0), (2.5, 2.0)}
    np.testing.assert_allclose(geometry.segments[4], [2.0, 1.0, 2.0, 2.0], atol=1e-12)
    np.testing.assert_allclose(geometry.circles[0], [2.0, 2.0, 0.4], atol=1e-12)
    assert list(geometry.owners) == [0, 0, 0, 0, 1, 2]
    # each polygon edge starts where the previous one ended: a closed outline
    segs = geometry.segments[:4]
    np.testing.assert_allclose(segs[:, 2:], np.roll(segs[:, :2], -1, axis=0))


def test_concat_numbers_hits_as_one_geometry_of_both_shape_lists():
    rng = np.random.default_rng(2)
    space, shapes, room = random_space(rng, n_objects=8)
    a, b = shapes[:6], shapes[6:]
    joined = Geometry.concat(shape_geometry(a), shape_geometry(b))
    whole = shape_geometry(shapes)
    assert np.array_equal(joined.segments, whole.segments)
    assert np.array_equal(joined.circles, whole.circles)
    assert np.array_equal(joined.owners, whole.owners)
    assert joined.n_shapes == len(shapes)
    assert Geometry.concat(Geometry(), whole).n_primitives == whole.n_primitives
    assert joined.owner_of(-1) == -1
    assert list(joined.owner_of(np.array([-1, 0]))) == [-1, whole.owners[0]]


def test_shape_geometry_refuses_other_kinds_and_shapes_without_a_body():
    with pytest.raises(ValueError, match=r"^shape 0 has no body"):
        shape_geometry([pymunk.Circle(None, 1.0)])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"n_beams": 0}, "n_beams must be a positive integer, actual value: 0"),
        (
            {"range_min": 1.0, "range_max": 0.5},
            "the laser needs range_max > range_min >= 0, actual values: range_min=1.0, "
            "range_max=0.5",
        ),
        ({"noise_sigma": -0.1}, "noise_sigma must be finite and >= 0, actual value: -0.1"),
        ({"dropout_prob": 1.0}, "dropout_prob must be in [0, 1), actual value: 1.0"),
        ({"angle_increment": 0.0}, "angle_increment must be positive, actual value: 0.0"),
    ],
)
def test_config_errors_name_the_rule_and_the_value(kwargs, message):
    with pytest.raises(ValueError) as info:
        LidarConfig(**kwargs)
    assert str(info.value) == message


def test_geometry_refuses_mismatched_owners():
    with pytest.raises(ValueError) as info:
        Geometry(segments=[[0, 0, 1, 1]], owners=[], n_shapes=1)
    assert str(info.value) == (
        "a geometry needs one owner per primitive, actual values: 0 owners for 1 segments and "
        "0 circles"
    )


def test_geometry_holds_its_arrays_so_a_world_can_move_them_in_place():
    segments = np.array([[2.0, -9.0, 2.0, 9.0]])
    geometry = Geometry(segments, owners=np.array([0]), n_shapes=1)
    lidar = Lidar(EXACT)
    assert lidar.scan(0.0, Pose(0, 0, 0), geometry, np.random.default_rng(0))[0].ranges[90] == 2.0
    segments[0, [0, 2]] = 3.0  # the wall moves
    assert segments.flags.writeable
    assert lidar.scan(0.0, Pose(0, 0, 0), geometry, np.random.default_rng(0))[0].ranges[90] == 3.0
