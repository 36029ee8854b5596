"""Tests of localization: the matcher against plain Python, and the pose against the simulator's truth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.localization.localizer import Localizer, LocalizerConfig
from grounding.localization.matching import (
    GaussNewton,
    Prior,
    ScanPoints,
    field_match,
    surface_match,
)
from grounding.map.occupancy import OccupancyGrid
from grounding.map.static_map import FieldView
from kb.errors import PerceptionError
from sim.lidar import cast_rays
from sim.sensors import MotorCommand, Odometry, Pose

BEARINGS = -math.pi / 2 + math.pi / 180 * np.arange(181)
# a room with an alcove, so that every direction is pinned by some wall
ROOM = np.array(
    [[0, 0, 6, 0], [6, 0, 6, 4], [6, 4, 0, 4], [0, 4, 0, 0], [4, 3, 4.5, 3.5], [1, 0, 1, 0.6]],
    dtype=np.float64,
)
NO_CIRCLES = np.zeros((0, 3))


def scan_at(pose: Pose, rng, circles=NO_CIRCLES):
    ranges, hit = cast_rays(pose.x, pose.y, pose.theta, BEARINGS, ROOM, circles, 8.0)
    return np.where(ranges < 8.0, ranges + rng.normal(0.0, 0.01, ranges.size), 8.0), hit


def mapped_room(seed=0, n=60):
    """A map built from scans at known poses around the room."""
    rng = np.random.default_rng(seed)
    grid = OccupancyGrid(center=(3.0, 2.0))
    for _ in range(n):
        pose = Pose(1.5 + 3 * rng.random(), 1.0 + 2 * rng.random(), rng.uniform(-math.pi, math.pi))
        grid.update(pose, scan_at(pose, rng)[0], BEARINGS, 8.0)
    return grid


def pose_error(a: Pose, b: Pose) -> tuple[float, float]:
    dth = (a.theta - b.theta + math.pi) % (2 * math.pi) - math.pi
    return math.hypot(a.x - b.x, a.y - b.y), abs(math.degrees(dth))


def localize_once(grid, truth: Pose, guess: Pose, rng, circles=NO_CIRCLES, config=None):
    """One update whose odometry carries the robot from ``guess``'s frame by nothing."""
    loc = Localizer(guess, config)
    odo = Odometry(0.0, 0.0, 0.0, 0.0)
    ranges, _ = scan_at(truth, rng, circles)
    return loc, loc.update(odo, ranges, BEARINGS, 8.0, grid)


# ---------------------------------------------------------------------------------------------


def field_at_reference(field, xmin, ymin, res, dmax, qx, qy):
    u, v = (qx - xmin) / res - 0.5, (qy - ymin) / res - 0.5
    i, j = math.floor(u), math.floor(v)
    if i < 0 or j < 0 or i + 1 >= field.shape[0] or j + 1 >= field.shape[1]:
        return dmax
    fu, fv = u - i, v - j
    return (
        (1 - fu) * (1 - fv) * field[i, j]
        + fu * (1 - fv) * field[i + 1, j]
        + (1 - fu) * fv * field[i, j + 1]
        + fu * fv * field[i + 1, j + 1]
    )


def test_the_field_match_agrees_with_a_plain_python_gauss_newton():
    grid = mapped_room()
    field = grid.likelihood_field().astype(np.float64)
    xmin, ymin = grid.origin
    rng = np.random.default_rng(1)
    truth = Pose(2.2, 1.7, 0.3)
    ranges, _ = scan_at(truth, rng)
    ok = ranges < 8
    px, py = ranges[ok] * np.cos(BEARINGS[ok]), ranges[ok] * np.sin(BEARINGS[ok])
    pw = np.ones(px.size)
    start = np.array([2.25, 1.66, 0.33])
    got = field_match(
        FieldView(field, xmin, ymin, 0.05, 0.5),
        ScanPoints(px, py, pw, np.zeros(px.size), np.zeros(px.size)),
        Prior(*start, w_xy=100.0, w_theta=100.0),
        GaussNewton(scale=0.05, range_sigma=0.03, iterations=4, tolerance=0.0, gate=0.05),
    )

    # the same Gauss-Newton with numerical gradients of the plain-Python field
    def residuals(p):
        c, s = math.cos(p[2]), math.sin(p[2])
        return np.array(
            [
                field_at_reference(
                    field, xmin, ymin, 0.05, 0.5, p[0] + c * a - s * b, p[1] + s * a + c * b
                )
                for a, b in zip(px, py, strict=True)
            ]
        )

    p = start.copy()
    for _ in range(4):
        r0 = residuals(p)
        jac = np.empty((r0.size, 3))
        for k, h in enumerate((1e-6, 1e-6, 1e-7)):
            q = p.copy()
            q[k] += h
            jac[:, k] = (residuals(q) - r0) / h
        live = r0 < 0.5
        w = 1111.11 / (1 + (r0 / 0.05) ** 2) * live
        hess = (jac * w[:, None]).T @ jac + np.diag([100.0, 100.0, 100.0])
        grad = (jac * w[:, None]).T @ r0 + np.array([100.0, 100.0, 100.0]) * (p - start)
        p = p - np.linalg.solve(hess, grad)
    assert got[:3] == pytest.approx(tuple(p), abs=2e-4)
    assert pose_error(Pose(*got[:3]), truth)[0] < 0.02


def patch_reference(grid, i, j, planar=0.2):
    """A cell's surface patch from the endpoints of the occupied 3 x 3 around it, with numpy."""
    w, s1, s2 = 0.0, np.zeros(2), np.zeros((2, 2))
    for a in range(i - 1, i + 2):
        for b in range(j - 1, j + 2):
            m = grid.moments[a, b].astype(np.float64)
            if m[0] > 0 and grid.log_odds[a, b] > 0:
                o = np.array([(a - i) * 0.05, (b - j) * 0.05])
                w += m[0]
                s1 += m[1:3] + m[0] * o
                s2 += np.array([[m[3], m[4]], [m[4], m[5]]]) + np.outer(m[1:3], o)
                s2 += np.outer(o, m[1:3]) + m[0] * np.outer(o, o)
    if w == 0:
        return None
    mean = s1 / w
    evals, evecs = np.linalg.eigh(s2 / w - np.outer(mean, mean))
    line = w >= 3 and evals[1] > 1e-6 and evals[0] < planar * evals[1]
    corner = np.array(grid.origin) + np.array([i, j]) * 0.05
    return corner + mean, (evecs[:, 0] if line else None)


@pytest.mark.parametrize("push", [(0.0, 0.0), (math.cos(-0.4), math.sin(-0.4))])
def test_the_sub_cell_refinement_agrees_with_a_plain_python_step(push):
    grid = mapped_room()
    xmin, ymin = grid.origin
    rng = np.random.default_rng(6)
    truth = Pose(3.6, 1.4, -0.7)
    ranges, _ = scan_at(truth, rng)
    ok = ranges < 8
    px, py = ranges[ok] * np.cos(BEARINGS[ok]), ranges[ok] * np.sin(BEARINGS[ok])
    pw = np.where(ranges[ok] < 1.5, 0.3, 1.0)  # some readings near, so the push rule applies
    start = np.array([3.615, 1.39, -0.69])
    prior = start + (0.002, -0.001, 0.001)
    got = surface_match(
        grid.surface_view(),
        ScanPoints(px, py, pw, np.zeros(px.size), np.zeros(px.size)),
        *start,
        Prior(*prior, w_xy=100.0, w_theta=100.0, push_x=push[0], push_y=push[1]),
        GaussNewton(scale=0.02, range_sigma=0.03, iterations=1, tolerance=0.0, gate=0.1),
    )
    # one Gauss-Newton step, point-to-line (or point-to-point) on each reading's cell's patch
    c, s = math.cos(start[2]), math.sin(start[2])
    hess, grad, used = np.diag([100.0, 100.0, 100.0]), 100.0 * (start - prior), 0
    for a, b, w0 in zip(px, py, pw, strict=True):
        r = np.array([c * a - s * b, s * a + c * b])
        q = start[:2] + r
        i, j = np.floor((q - (xmin, ymin)) / 0.05).astype(int)
        patch = patch_reference(grid, i, j)
        if patch is None or np.linalg.norm(q - patch[0]) > 0.1:
            continue
        mean, normal = patch
        if normal is None:
            normal = (q - mean) / np.linalg.norm(q - mean)
        res = normal @ (q - mean)
        jac = np.array([normal[0], normal[1], -normal[0] * r[1] + normal[1] * r[0]])
        if w0 < 1:  # a near reading pins the pose only across the push
            jac[:2] -= (normal @ push) * np.array(push)
        w = w0 / 0.03**2 / (1 + (res / 0.02) ** 2)
        hess += w * np.outer(jac, jac)
        grad += w * jac * res
        used += 1
    expected = start - np.linalg.solve(hess, grad)
    assert got[3] == used > 150
    assert got[:3] == pytest.approx(tuple(expected), abs=1e-6)
    assert pose_error(Pose(*got[:3]), truth)[0] < 0.005


@pytest.mark.parametrize(
    "offset",
    [(0.04, -0.03, math.radians(2)), (-0.06, 0.05, math.radians(-4)), (0.0, 0.0, 0.0)],
)
def test_a_scan_is_matched_back_to_the_true_pose(offset):
    grid = mapped_room()
    rng = np.random.default_rng(2)
    truth = Pose(3.1, 2.4, 2.0)
    guess = Pose(truth.x + offset[0], truth.y + offset[1], truth.theta + offset[2])
    loc, pose = localize_once(grid, truth, guess, rng)
    err, herr = pose_error(pose, truth)
    assert loc.matched
    assert err < 0.005 and herr < 0.2


def test_an_object_that_is_not_in_the_map_does_not_pull_the_estimate():
    grid = mapped_room()
    rng = np.random.default_rng(3)
    truth = Pose(2.0, 2.0, 0.0)
    # a crate-sized post 0.8 m ahead covers about a fifth of the view
    post = np.array([[2.9, 2.0, 0.3]])
    _, hit = scan_at(truth, rng, post)
    assert (hit == len(ROOM)).sum() > 30
    _, pose = localize_once(grid, truth, Pose(2.03, 1.98, 0.03), rng, post)
    err, herr = pose_error(pose, truth)
    assert err < 0.01 and herr < 0.3


def _slipped(config=None):
    """A localizer matched at ``truth`` whose next odometry reads a 17-degree turn the robot
    never made (its wheels slipped), and that next update's estimate."""
    grid = mapped_room()
    rng = np.random.default_rng(4)
    truth = Pose(2.5, 1.5, 1.0)
    loc = Localizer(truth, config)
    loc.update(Odometry(0.0, 0.0, 0.0, 0.0), scan_at(truth, rng)[0], BEARINGS, 8.0, grid)
    ranges, _ = scan_at(truth, rng)
    pose = loc.update(Odometry(0.1, 0.0, 0.0, -0.3), ranges, BEARINGS, 8.0, grid)
    return loc, pose, truth


def test_the_correlative_search_recovers_from_a_large_slip():
    loc, pose, truth = _slipped()
    assert loc.searched and not loc.rejected  # a slip may undo all of odometry's turn
    err, herr = pose_error(pose, truth)
    assert err < 0.01 and herr < 0.2
    _, pose2, _ = _slipped(LocalizerConfig(search_steps=0))
    assert pose_error(pose2, truth)[1] > 1.0  # without it the slip is not undone


def test_a_match_beyond_what_the_odometry_prior_allows_is_refused():
    # the wheels read no motion, yet the scan fits best 11 degrees turned (a wrong optimum: in
    # a corner, what the robot pushes matched as walls). The odometry prior's spread is 0.1 rad
    # a tick: a gate of 1 deviation refuses the turn and keeps the prediction, 4
    # and none match it
    grid = mapped_room()
    start = Pose(2.5, 1.5, 1.0)
    turned = Pose(2.5, 1.5, 1.0 + 0.2)
    still = Odometry(0.0, 0.0, 0.0, 0.0)
    got = {}
    for gate in (1.0, 4.0, 0.0):
        rng = np.random.default_rng(8)
        loc = Localizer(start, LocalizerConfig(gate_sigmas=gate))
        loc.update(still, scan_at(start, rng)[0], BEARINGS, 8.0, grid)
        assert loc.matched and not loc.rejected
        pose = loc.update(still, scan_at(turned, rng)[0], BEARINGS, 8.0, grid)
        got[gate] = (loc, pose)
    loc, pose = got[1.0]
    assert loc.rejected and not loc.matched and loc.rejections == 1
    assert pose == loc.prediction and pose_error(pose, start)[1] < 0.1
    for gate in (4.0, 0.0):
        loc, pose = got[gate]
        assert loc.matched and not loc.rejected and pose_error(pose, turned)[1] < 0.3


def test_without_odometry_the_pipeline_turns_the_motion_gate_off():
    from grounding.pipeline import Perception, PerceptionConfig

    assert Perception(Pose(0.0, 0.0, 0.0)).localizer.gate
    cv = PerceptionConfig(motion_prior="constant-velocity")
    assert not Perception(Pose(0.0, 0.0, 0.0), cv).localizer.gate


def test_the_correlative_search_is_the_plain_search_over_every_pose():
    # the compiled search gives up poses early; a plain one scores every pose in full, in the
    # same order, the first least cost winning: the same pose, bit for bit
    from grounding.localization.matching import _cost, correlative_search, scan_points

    grid = mapped_room()
    rng = np.random.default_rng(6)
    fv = grid.field_view()
    for truth, guess in [
        (Pose(2.5, 1.5, 1.0), Pose(2.6, 1.4, 0.8)),
        (Pose(3.5, 2.5, -2.0), Pose(3.5, 2.5, -2.0)),
        (Pose(1.8, 1.2, 0.3), Pose(2.0, 1.1, 0.45)),
    ]:
        ranges, _ = scan_at(truth, rng)
        pts, _ = scan_points(ranges, BEARINGS, 8.0, 0.7, 0.1, 20)
        hxy, hth, steps, scale = 0.3, 0.3, 3, 0.05
        best, want = 1e300, (guess.x, guess.y, guess.theta)
        for a in range(-steps, steps + 1):
            th = guess.theta + hth * a / steps
            for b in range(-steps, steps + 1):
                x = guess.x + hxy * b / steps
                for e in range(-steps, steps + 1):
                    y = guess.y + hxy * e / steps
                    cost = _cost(fv, pts, x, y, th, scale)[0] + 1e-9 * (a * a + b * b + e * e)
                    if cost < best:
                        best, want = cost, (x, y, th)
        got = correlative_search(fv, pts, guess.x, guess.y, guess.theta, hxy, hth, steps, scale)
        assert got == want


def test_with_an_empty_map_the_prediction_is_kept():
    grid = OccupancyGrid(center=(3.0, 2.0))
    start = Pose(1.0, 2.0, 0.5)
    loc = Localizer(start)
    rng = np.random.default_rng(5)
    ranges, _ = scan_at(start, rng)
    pose = loc.update(Odometry(0.0, 10.0, -3.0, 1.0), ranges, BEARINGS, 8.0, grid)
    assert pose == start and not loc.matched
    # the odometry frame is arbitrary: only its change moves the estimate
    pose = loc.update(Odometry(0.1, 10.0, -2.9, 1.0), ranges, BEARINGS, 8.0, grid)
    expected = start.compose(Pose(10.0, -3.0, 1.0).relative(Pose(10.0, -2.9, 1.0)))
    assert pose == pytest.approx(expected)


def test_bad_configuration_is_a_clear_error():
    with pytest.raises(ValueError, match=r"^robust_scale must be positive, actual value: 0.0$"):
        LocalizerConfig(robust_scale=0.0)
    with pytest.raises(ValueError, match=r"^near_weight must be within \[0, 1\], actual value: 2$"):
        LocalizerConfig(near_weight=2)
    with pytest.raises(ValueError, match="iterations must be an integer >= 0, actual value: 1.5"):
        LocalizerConfig(iterations=1.5)
    with pytest.raises(ValueError, match=r"^gate_sigmas must be >= 0, actual value: -1.0$"):
        LocalizerConfig(gate_sigmas=-1.0)
    loc = Localizer(Pose(1.0, 2.0, 0.0))
    with pytest.raises(
        PerceptionError,
        match=r"^odometry must be finite, actual value: \(nan, 0.0, 0.0\) at t=0.5$",
    ):
        loc.update(Odometry(0.5, math.nan, 0.0, 0.0), np.ones(181), BEARINGS, 8.0, OccupancyGrid())


def test_the_same_seed_gives_the_same_estimates_bit_for_bit():
    from grounding.actions.babbling import Babbler

    runs = []
    for _ in range(2):
        babbler = Babbler(3)
        runs.append(run_world("recycle-bin", lambda w, k, f, b=babbler: b.at(f.t), 150, seed=3))
    for a, b in zip(*runs, strict=True):
        np.testing.assert_array_equal(a, b)


def test_scan_points_from_kept_trig_are_the_points_from_the_bearings():
    """The localizer keeps its bearings' cosines and sines (``beam_trig``): the same points,
    weights and normals, bit for bit, as computing them from the bearings, far readings (with
    their neighbours' line) and near ones alike."""
    from grounding.localization.matching import beam_trig, scan_points

    rng = np.random.default_rng(4)
    bearings = -math.pi / 2 + math.pi / 180 * np.arange(181)
    ranges = np.where(rng.random(181) < 0.1, 8.0, 3.5 / np.maximum(np.cos(bearings), 0.45))
    ranges[:20] = rng.uniform(0.3, 0.6, 20)  # near readings
    cos_b, sin_b = beam_trig(bearings)
    assert np.array_equal(cos_b, [math.cos(b) for b in bearings])
    assert np.array_equal(sin_b, [math.sin(b) for b in bearings])
    kept, nfar = scan_points(ranges, bearings, 8.0, 0.7, 0.1, 20, (cos_b, sin_b))
    fresh, nfar2 = scan_points(ranges, bearings, 8.0, 0.7, 0.1, 20)
    assert nfar == nfar2 > 100
    assert (kept.nx != 0).sum() > 50  # far readings on a line carry its normal
    for a, b in zip(kept, fresh, strict=True):
        assert np.array_equal(a, b)


def test_the_matches_through_plain_tuples_are_the_matches_bit_for_bit():
    """``match_surfaces``, ``match_field`` and the information pass their named tuples as plain
    ones to the same compiled code: the same poses, counts and matrices, drift and push too."""
    from grounding.localization.constraint import _information, scan_constraint
    from grounding.localization.matching import match_field, match_surfaces, scan_points

    grid = mapped_room()
    rng = np.random.default_rng(8)
    for k in range(6):
        truth = Pose(2.0 + 0.4 * k, 1.2 + 0.25 * k, -1.0 + 0.4 * k)
        pts, _ = scan_points(scan_at(truth, rng)[0], BEARINGS, 8.0, 0.7, 0.1, 20)
        push = (0.6, 0.8) if k % 2 else (0.0, 0.0)
        prior = Prior(truth.x + 0.03, truth.y - 0.02, truth.theta + 0.02, 400.0, 100.0, *push)
        gn = GaussNewton(0.02, 0.03, 5, 3e-4, 0.1)
        drift = (0.0, 1.0) if k % 3 == 0 else (0.0, 0.0)
        sv, fv = grid.surface_view(), grid.field_view()
        start = (prior.x, prior.y, prior.theta)
        assert match_surfaces(sv, pts, *start, prior, gn, *drift) == surface_match(
            sv, pts, *start, prior, gn, *drift
        )
        assert match_field(fv, pts, prior, gn) == field_match(fv, pts, prior, gn)
        h, spread = scan_constraint(sv, pts, *start, gn, True, drift if k % 3 == 0 else None)
        h2, spread2 = _information(sv, pts, *start, 0.02, 0.03, 0.1, True, *drift)
        assert np.array_equal(h, h2) and spread == spread2


# ---------------------------------------------------------------------------------------------
# Against the simulator's truth


def run_world(scenario, commands, ticks, seed=0):
    """Drive the pipeline in the simulator; returns estimate errors, odometry-only errors."""
    from grounding.pipeline import Perception
    from sim.world import World

    world = World(scenario, seed=seed)
    frame = world.reset(seed=seed)
    start = world.truth().robot
    perception = Perception(start)
    dead_reckoning, last = start, frame.odometry
    est, odo, head = [], [], []
    for k in range(ticks):
        pose = perception.update(frame).pose
        truth = world.truth().robot
        dead_reckoning = dead_reckoning.compose(last.pose.relative(frame.odometry.pose))
        last = frame.odometry
        e, h = pose_error(pose, truth)
        est.append(e)
        head.append(h)
        odo.append(pose_error(dead_reckoning, truth)[0])
        frame = world.step(commands(world, k, frame))
    return np.array(est), np.array(head), np.array(odo)


@pytest.mark.slow
def test_ten_minutes_of_babbling_in_recycle_bin_meet_the_goals():
    from grounding.actions.babbling import Babbler

    babbler = Babbler(0)
    est, head, odo = run_world("recycle-bin", lambda w, k, f: babbler.at(f.t), 6000)
    assert np.median(est) < 0.02
    assert np.median(head) < 0.5
    assert est.max() < 0.10
    assert np.median(odo) > 10 * np.median(est)  # the odometry alone drifts away


def test_blocked_against_a_wall_the_estimate_stays_while_odometry_runs_on():
    # full speed ahead: the far wall is reached after ~10 s, then the wheels spin for ~10 s
    est, _, odo = run_world("empty-room", lambda w, k, f: MotorCommand(0.5, 0.0), 200)
    assert odo[-1] > 3.0
    assert est.max() < 0.05


def test_blocked_by_the_heavy_crate_the_estimate_stays_while_odometry_runs_on():
    est, _, odo = run_world("clutter", lambda w, k, f: MotorCommand(0.3, 0.0), 200)
    assert odo[-1] > 1.5
    assert est.max() < 0.05


def test_pushing_the_bin_into_a_corner_the_estimate_beats_odometry_widely():
    def steer_to_bin(world, k, frame):
        # the test may read truth to script the drive; the pipeline never does
        truth = world.truth()
        robot, target = truth.robot, truth.objects["recycle-bin"].pose
        if k >= 60:
            return MotorCommand(0.2, 0.0)
        error = math.atan2(target.y - robot.y, target.x - robot.x) - robot.theta
        error = (error + math.pi) % (2 * math.pi) - math.pi
        return MotorCommand(0.2 if abs(error) < 0.2 else 0.0, max(-0.4, min(0.4, 2 * error)))

    est, _, odo = run_world("push", steer_to_bin, 300)
    assert odo[-1] > 1.0
    # the bin is out of view at the start and first seen about 4 s in, on floor already seen
    # clear: its readings are dynamic from then on and it never enters the map, so while it is
    # pushed they lie off the map and their Cauchy weights keep them from pulling (and near
    # readings pin the pose only across the push); worst error measured 0.033 m (0.029 m with
    # the push rule off: here the weights alone suffice)
    assert est.max() < 0.10
    assert est[-1] < odo[-1] / 10
