"""Shape distance (Eq 12-13): d(A, B) = min over rigid transforms T of mu(A u T(B)), compiled.

The search is the one ``grounding.shapes.shape`` has always described: ``ShapeConfig.starts`` headings
gamma evenly spaced over a turn, lambda of each seeded so that the readings' centres coincide,
lambda nudged by ``ShapeConfig.nudge`` around the ``ShapeConfig.nudged`` best headings, the starts
ranked on ``ShapeConfig.start_points`` readings per view and the ``ShapeConfig.refine`` best
refined over (lambda, gamma) on ``ShapeConfig.distance_points`` readings per view. Since the speed
work of issue 9 it all runs in one numba call (``_search``):

- **Ranking with early exit.** A start's cost is a sum of squares, so once its partial sum passes
  the cost of the current ``max(refine, nudged)``-th best start it cannot be among the best: it
  is dropped there. The starts kept are exactly those the full ranking keeps. The readings are
  visited a view's first reading first, then each view's second, ... (A's and T(B)'s in turn) so
  that a partial sum looks at every view early.
- **Levenberg-Marquardt with an analytic Jacobian.** Each error vector is a smooth function of
  the reading's position q in b's sensor frame on each piece of the rule (onto a bounding ray,
  radially out along b's beam, sideways onto a neighbouring beam, zero), and q is a smooth
  function of T; the kernel ``_local`` gives de/dq on the piece q lies on, and
  ``_cost_jacobian`` chains it with dq/dT and sums the 3 x 3 normal equations, so an iteration
  costs one pass over the reading-view pairs (a finite-difference Jacobian costs four).

The previous optimiser (the same ranking in full, then ``scipy.optimize.least_squares`` by
finite differences from each of the best starts) is kept as ``shape_distance_baseline``: the tests
check that the compiled search finds the same minimum, and ``bench/bench_shapes.py`` times both.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np
from scipy.optimize import least_squares

from grounding.localization.borrowed import borrowed
from grounding.shapes.shape import ESCAPE_BEAMS, ShapeConfig, ShapeModel, _errors, _subset
from sim.sensors import Pose, wrap_angle

_IDENTITY = np.zeros(3)
_DEFAULT_CONFIG = ShapeConfig()
"""The settings when none are given (frozen: one instance serves every call; building one costs
7 us, which refining a matched object on every tick paid twice)."""
_NFEV = 12
"""Residual evaluations per least-squares refinement of the baselines (``shape_distance_baseline``,
``refine_match_baseline``)."""
LM_ITERATIONS = 8
"""Iterations (accepted or not) of the compiled Levenberg-Marquardt per refined start, on
``start_points`` readings per view."""
POLISH_ITERATIONS = 4
"""Iterations of the compiled LM on ``distance_points`` readings per view, from the best coarse
optima."""
LM_FTOL = 1e-4
"""The compiled LM stops when an accepted step lowers the cost by less than this share."""
LM_XTOL = 1e-5
"""m and rad: the compiled LM stops when an accepted step is shorter than this."""


@dataclass(frozen=True)
class Match:
    """The result of a shape distance: d (Eq 13) and the rigid transform T of B that attains it.

    ``transform`` maps B's frame into A's: a view pose p of B becomes ``transform.compose(p)``.
    """

    distance: float
    transform: Pose
    exact: bool = True
    """False when the search gave up on a far pair (``shape_distance``'s ``beyond``):
    ``distance`` is then an estimate of d from its best start (``FAR_RATIO`` of that start's
    cross cost), above ``beyond``, as d is."""


# --- the compiled search ----------------------------------------------------------------------


@numba.njit(cache=True, inline="always")
def _local(
    qx: float,
    qy: float,
    geometry: np.ndarray,
    j: int,
    ranges: np.ndarray,
    angle_min: float,
    increment: float,
    jacobian: bool,
) -> tuple[float, float, float, float, float, float]:
    """``_pair``'s error vector of a reading at q (view j's sensor frame) and, when
    ``jacobian``, its derivative de/dq (else zeros).

    ``geometry[j]`` holds view j's bounding rays as unit vectors (right, left), the unit vector
    halfway between them and the cosine of the half-angle, so that a reading outside the wedge
    costs no trigonometry (``_pair`` tests the same wedge by angles), and the farthest range a
    beam inside the wedge can reach (``_geometry``): a reading inside the wedge at least that
    far is behind the view's readings whatever its beam, and costs no ``atan2``. Returns
    (ex, ey, de_x/dq_x, de_x/dq_y, de_y/dq_x, de_y/dq_y); the derivative is that of the piece
    of the rule q lies on (the pieces' seams are not smoothed).
    """
    rq = math.sqrt(qx * qx + qy * qy)
    mx, my = geometry[j, 4], geometry[j, 5]
    if qx * mx + qy * my < rq * geometry[j, 6]:
        if mx * qy - my * qx > 0.0:
            ux, uy = geometry[j, 2], geometry[j, 3]
        else:
            ux, uy = geometry[j, 0], geometry[j, 1]
        along = qx * ux + qy * uy
        if along > 0.0:
            # e = (u u^T - I) q
            return along * ux - qx, along * uy - qy, ux * ux - 1.0, ux * uy, uy * ux, uy * uy - 1.0
        return -qx, -qy, -1.0, 0.0, 0.0, -1.0
    if rq >= geometry[j, 7]:  # behind every reach its beam can have: as ``rq >= reach`` below
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    phi = math.atan2(qy, qx)
    n = ranges.shape[1]
    beam = int(math.floor((phi - angle_min) / increment + 0.5))
    reach = np.inf
    for i in range(max(0, beam - 1), min(n, beam + 2)):
        if ranges[j, i] < reach:
            reach = ranges[j, i]
    if rq >= reach:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    out = reach - rq
    sideways = np.inf
    side = 0.0
    towards = 0.0
    for d in range(2, ESCAPE_BEAMS + 1):
        for sign in (-1, 1):
            i = beam + sign * d
            if 0 <= i < n and ranges[j, i] <= rq:
                bearing = angle_min + increment * i
                lateral = rq * max(0.0, abs(phi - bearing) - increment)
                if lateral < sideways:
                    sideways = lateral
                    side = sign
                    towards = bearing
        if sideways < np.inf:
            break
    c, s = math.cos(phi), math.sin(phi)
    if sideways < out:
        # e = side * lateral * n(phi), lateral = rq * g, g = |phi - bearing| - increment.
        ex, ey = -side * sideways * s, side * sideways * c
        g = sideways / rq
        if not jacobian or g <= 0.0:
            return ex, ey, 0.0, 0.0, 0.0, 0.0
        si = 1.0 if phi > towards else -1.0
        nx, ny = -s, c
        lx, ly = g * c + si * nx, g * s + si * ny  # d lateral / dq
        return (
            ex,
            ey,
            side * (nx * lx - g * c * nx),
            side * (nx * ly - g * c * ny),
            side * (ny * lx - g * s * nx),
            side * (ny * ly - g * s * ny),
        )
    if not jacobian:
        return out * c, out * s, 0.0, 0.0, 0.0, 0.0
    # e = reach q / |q| - q
    k = reach / rq
    return (
        out * c,
        out * s,
        k * (1.0 - c * c) - 1.0,
        -k * c * s,
        -k * c * s,
        k * (1.0 - s * s) - 1.0,
    )


@numba.njit(cache=True, inline="always")
def _moved_views(poses: np.ndarray, t: np.ndarray, out: np.ndarray) -> None:
    """(x, y, cos, sin) of each view pose after T = (x, y, theta): rows of ``out`` (V, 4)."""
    c, s = math.cos(t[2]), math.sin(t[2])
    for j in range(poses.shape[0]):
        out[j, 0] = t[0] + c * poses[j, 0] - s * poses[j, 1]
        out[j, 1] = t[1] + s * poses[j, 0] + c * poses[j, 1]
        out[j, 2] = math.cos(t[2] + poses[j, 2])
        out[j, 3] = math.sin(t[2] + poses[j, 2])


@numba.njit(cache=True, inline="always")
def _borrowed_shape(w, v, geometry, ranges):  # pragma: no cover - compiled
    """A shape's readings, views, wedges and scans borrowed (``grounding.localization.borrowed``)."""
    return borrowed(w), borrowed(v), borrowed(geometry), borrowed(ranges)


@numba.njit(cache=True)
def _cost(
    wa: np.ndarray,
    va: np.ndarray,
    geometry_a: np.ndarray,
    ranges_a: np.ndarray,
    wb: np.ndarray,
    pb: np.ndarray,
    geometry_b: np.ndarray,
    ranges_b: np.ndarray,
    t: np.ndarray,
    angle_min: float,
    increment: float,
    limit: float,
    vb: np.ndarray,
) -> float:
    """The cross sum of squares of A and T(B), or a partial sum above ``limit`` once it is.

    Args:
        wa: (Pa, 2) A's readings in A's frame; ``va`` (Va, 4) A's views as (x, y, cos, sin);
            ``geometry_a`` their wedges (``_geometry``), ``ranges_a`` their scans.
        wb: (Pb, 2) B's readings in B's frame; ``pb`` (Vb, 3) B's view poses in B's frame.
        t: T = (x, y, theta), B's frame into A's.
        vb: (Vb, 4) scratch for T(B)'s views.
    """
    wa, va, geometry_a, ranges_a = _borrowed_shape(wa, va, geometry_a, ranges_a)
    wb, pb, geometry_b, ranges_b = _borrowed_shape(wb, pb, geometry_b, ranges_b)
    t, vb = borrowed(t), borrowed(vb)
    _moved_views(pb, t, vb)
    c, s = math.cos(t[2]), math.sin(t[2])
    na, nb = wa.shape[0], wb.shape[0]
    total = 0.0
    for k in range(max(na, nb)):
        if k < na:
            for j in range(pb.shape[0]):
                bc, bs = vb[j, 2], vb[j, 3]
                dx, dy = wa[k, 0] - vb[j, 0], wa[k, 1] - vb[j, 1]
                ex, ey, _, _, _, _ = _local(
                    bc * dx + bs * dy, -bs * dx + bc * dy, geometry_b, j, ranges_b, angle_min,
                    increment, False,
                )  # fmt: skip
                total += ex * ex + ey * ey
        if k < nb:
            wx = t[0] + c * wb[k, 0] - s * wb[k, 1]
            wy = t[1] + s * wb[k, 0] + c * wb[k, 1]
            for j in range(va.shape[0]):
                ac, as_ = va[j, 2], va[j, 3]
                dx, dy = wx - va[j, 0], wy - va[j, 1]
                ex, ey, _, _, _, _ = _local(
                    ac * dx + as_ * dy, -as_ * dx + ac * dy, geometry_a, j, ranges_a, angle_min,
                    increment, False,
                )  # fmt: skip
                total += ex * ex + ey * ey
        if total > limit:
            return total
    return total


@numba.njit(cache=True, inline="always")
def _accumulate(
    ex: float,
    ey: float,
    f00: float,
    f01: float,
    f10: float,
    f11: float,
    q00: float,
    q01: float,
    q02: float,
    q10: float,
    q11: float,
    q12: float,
    hess: np.ndarray,
    grad: np.ndarray,
) -> None:
    """Add D^T D and D^T e to the normal equations, D = (de/dq) (dq/dT) (2 x 3)."""
    d0 = (f00 * q00 + f01 * q10, f00 * q01 + f01 * q11, f00 * q02 + f01 * q12)
    d1 = (f10 * q00 + f11 * q10, f10 * q01 + f11 * q11, f10 * q02 + f11 * q12)
    for r in range(3):
        grad[r] += d0[r] * ex + d1[r] * ey
        for c in range(3):
            hess[r, c] += d0[r] * d0[c] + d1[r] * d1[c]


@numba.njit(cache=True)
def _cost_jacobian(
    wa: np.ndarray,
    va: np.ndarray,
    geometry_a: np.ndarray,
    ranges_a: np.ndarray,
    wb: np.ndarray,
    pb: np.ndarray,
    geometry_b: np.ndarray,
    ranges_b: np.ndarray,
    t: np.ndarray,
    angle_min: float,
    increment: float,
    vb: np.ndarray,
    hess: np.ndarray,
    grad: np.ndarray,
) -> float:
    """``_cost`` in full, with the Gauss-Newton normal equations J^T J (``hess``) and J^T e
    (``grad``) of the error vectors with respect to T, overwritten."""
    wa, va, geometry_a, ranges_a = _borrowed_shape(wa, va, geometry_a, ranges_a)
    wb, pb, geometry_b, ranges_b = _borrowed_shape(wb, pb, geometry_b, ranges_b)
    t, vb, hess, grad = borrowed(t), borrowed(vb), borrowed(hess), borrowed(grad)
    _moved_views(pb, t, vb)
    c, s = math.cos(t[2]), math.sin(t[2])
    hess[:, :] = 0.0
    grad[:] = 0.0
    total = 0.0
    # A's readings against T(B)'s views: q = R(-theta_b) (w - b), b and theta_b move with T;
    # dq/dt = -R(-theta_b), dq/dgamma = -J R(-theta_b) (w - t).
    for k in range(wa.shape[0]):
        wx, wy = wa[k, 0], wa[k, 1]
        for j in range(pb.shape[0]):
            bc, bs = vb[j, 2], vb[j, 3]
            dx, dy = wx - vb[j, 0], wy - vb[j, 1]
            ex, ey, f00, f01, f10, f11 = _local(
                bc * dx + bs * dy, -bs * dx + bc * dy, geometry_b, j, ranges_b, angle_min,
                increment, True,
            )  # fmt: skip
            if ex == 0.0 and ey == 0.0 and f00 == 0.0 and f11 == 0.0 and f01 == 0.0:
                continue
            total += ex * ex + ey * ey
            rx = bc * (wx - t[0]) + bs * (wy - t[1])
            ry = -bs * (wx - t[0]) + bc * (wy - t[1])
            _accumulate(ex, ey, f00, f01, f10, f11, -bc, -bs, ry, bs, -bc, -rx, hess, grad)
    # T(B)'s readings against A's views: w = t + R(gamma) w0; dq/dt = R(-theta_a),
    # dq/dgamma = R(-theta_a) J (w - t).
    for k in range(wb.shape[0]):
        ox = c * wb[k, 0] - s * wb[k, 1]
        oy = s * wb[k, 0] + c * wb[k, 1]
        wx, wy = t[0] + ox, t[1] + oy
        for j in range(va.shape[0]):
            ac, as_ = va[j, 2], va[j, 3]
            dx, dy = wx - va[j, 0], wy - va[j, 1]
            ex, ey, f00, f01, f10, f11 = _local(
                ac * dx + as_ * dy, -as_ * dx + ac * dy, geometry_a, j, ranges_a, angle_min,
                increment, True,
            )  # fmt: skip
            if ex == 0.0 and ey == 0.0 and f00 == 0.0 and f11 == 0.0 and f01 == 0.0:
                continue
            total += ex * ex + ey * ey
            gx = ac * -oy + as_ * ox
            gy = -as_ * -oy + ac * ox
            _accumulate(ex, ey, f00, f01, f10, f11, ac, as_, gx, -as_, ac, gy, hess, grad)
    return total


@numba.njit(cache=True, inline="always")
def _solve3(m: np.ndarray, b: np.ndarray, out: np.ndarray) -> bool:
    """Solve the 3 x 3 system m x = b into ``out`` by Cramer's rule; False when singular."""
    det = (
        m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1])
        - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0])
        + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0])
    )
    if not abs(det) > 1e-300:
        return False
    for col in range(3):
        a = m.copy()
        for r in range(3):
            a[r, col] = b[r]
        out[col] = (
            a[0, 0] * (a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1])
            - a[0, 1] * (a[1, 0] * a[2, 2] - a[1, 2] * a[2, 0])
            + a[0, 2] * (a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0])
        ) / det
    return True


@numba.njit(cache=True)
def _levenberg_marquardt(
    t0, wa, va, geometry_a, ranges_a, wb, pb, geometry_b, ranges_b, angle_min, increment,
    iterations, ftol, xtol,
):  # fmt: skip  # pragma: no cover - compiled
    """Levenberg-Marquardt (Marquardt's diagonal scaling) over T from ``t0``; (cost, T) with
    cost the cross sum of squares at the best T met."""
    vb = np.empty((pb.shape[0], 4))
    hess, grad = np.empty((3, 3)), np.empty(3)
    hess_new, grad_new = np.empty((3, 3)), np.empty(3)
    t = t0.copy()
    cost = _cost_jacobian(
        wa, va, geometry_a, ranges_a, wb, pb, geometry_b, ranges_b, t, angle_min, increment, vb,
        hess, grad,
    )  # fmt: skip
    damping = 1e-3
    step = np.empty(3)
    system = np.empty((3, 3))
    rhs = np.empty(3)
    for _ in range(iterations):
        if cost <= 0.0:
            break
        for r in range(3):
            rhs[r] = -grad[r]
            for c in range(3):
                system[r, c] = hess[r, c]
            system[r, r] += damping * max(hess[r, r], 1e-12)
        if not _solve3(system, rhs, step):
            damping *= 10.0
            continue
        trial = t + step
        trial_cost = _cost_jacobian(
            wa, va, geometry_a, ranges_a, wb, pb, geometry_b, ranges_b, trial, angle_min,
            increment, vb, hess_new, grad_new,
        )  # fmt: skip
        if trial_cost < cost:
            small = (cost - trial_cost) <= ftol * cost or math.sqrt(
                step[0] ** 2 + step[1] ** 2 + step[2] ** 2
            ) <= xtol
            t = trial
            cost = trial_cost
            hess, hess_new = hess_new, hess
            grad, grad_new = grad_new, grad
            damping = max(damping * 0.1, 1e-9)
            if small:
                break
        else:
            damping *= 10.0
            if damping > 1e8:
                break
    return cost, t


@numba.njit(cache=True, inline="always")
def _insert(best_cost, best_t, cost, t):  # pragma: no cover - compiled
    """Put (cost, t) into the ascending list ``best_cost`` (ties: the earlier stays first)."""
    at = best_cost.shape[0] - 1
    while at > 0 and best_cost[at - 1] > cost:
        best_cost[at] = best_cost[at - 1]
        best_t[at] = best_t[at - 1]
        at -= 1
    best_cost[at] = cost
    best_t[at] = t


@numba.njit(cache=True)
def _search(
    rough_a, rough_va, rough_ga, rough_ra, rough_b, rough_pb, rough_gb, rough_rb,
    coarse_a, coarse_b, wa, va, geometry_a, ranges_a, wb, pb, geometry_b, ranges_b, ca, cb,
    n_starts, rough, nudged, nudge, refine, polish, angle_min, increment, iterations,
    polish_iterations, ftol, xtol, give_up_rough, give_up_coarse,
):  # fmt: skip  # pragma: no cover - compiled
    """The whole multi-start search (module doc): (best cross sum of squares, T, the stage it
    ended at, the best rough and the best coarse sum of squares).

    ``rough_*``: every other view with its ``coarse`` readings; ``coarse_*``: every view with
    ``start_points`` readings; ``wa``, ``wb``: every view with ``distance_points`` readings.
    The search gives up (stage 1 or 2; 0 when it went the whole way) as soon as the best rough
    sum of squares exceeds ``give_up_rough``, or the best coarse one ``give_up_coarse``
    (``shape_distance``'s ``beyond``); it then returns that stage's best.
    """
    vb = np.empty((pb.shape[0], 4))
    t = np.empty(3)
    # 1. The headings on the rough set; the ``rough`` best go on.
    n_rough = max(1, min(rough, n_starts))
    rough_cost = np.full(n_rough, np.inf)
    rough_t = np.zeros((n_rough, 3))
    for k in range(n_starts):
        gamma = 2.0 * math.pi * k / n_starts
        cg, sg = math.cos(gamma), math.sin(gamma)
        t[0] = ca[0] - (cg * cb[0] - sg * cb[1])
        t[1] = ca[1] - (sg * cb[0] + cg * cb[1])
        t[2] = gamma
        if n_rough == n_starts:  # no rough pass: every heading is ranked on every view
            rough_cost[k] = 0.0
            rough_t[k] = t
            continue
        limit = rough_cost[n_rough - 1]
        cost = _cost(
            rough_a, rough_va, rough_ga, rough_ra, rough_b, rough_pb, rough_gb, rough_rb, t,
            angle_min, increment, limit, vb,
        )  # fmt: skip
        if cost < limit:
            _insert(rough_cost, rough_t, cost, t)
    if n_rough < n_starts and rough_cost[0] > give_up_rough:
        return rough_cost[0], rough_t[0].copy(), 1, rough_cost[0], np.inf
    # 2. Those again on every view, then lambda nudged around the ``nudged`` best.
    keep = max(refine, nudged, 1)
    best_cost = np.full(keep, np.inf)
    best_t = np.zeros((keep, 3))
    for k in range(n_rough):
        if not rough_cost[k] < np.inf:
            break
        limit = best_cost[keep - 1]
        cost = _cost(
            coarse_a, va, geometry_a, ranges_a, coarse_b, pb, geometry_b, ranges_b, rough_t[k],
            angle_min, increment, limit, vb,
        )  # fmt: skip
        if cost < limit:
            _insert(best_cost, best_t, cost, rough_t[k])
    centres = best_t[: min(nudged, keep)].copy()
    for k in range(8 * centres.shape[0]):
        m = k % 8
        m = m if m < 4 else m + 1  # the 3 x 3 grid of nudges without its centre
        t[0] = centres[k // 8, 0] + nudge * (m // 3 - 1)
        t[1] = centres[k // 8, 1] + nudge * (m % 3 - 1)
        t[2] = centres[k // 8, 2]
        limit = best_cost[keep - 1]
        cost = _cost(
            coarse_a, va, geometry_a, ranges_a, coarse_b, pb, geometry_b, ranges_b, t,
            angle_min, increment, limit, vb,
        )  # fmt: skip
        if cost < limit:
            _insert(best_cost, best_t, cost, t)
    first = rough_cost[0] if n_rough < n_starts else np.inf
    if best_cost[0] > give_up_coarse:
        return best_cost[0], best_t[0].copy(), 2, first, best_cost[0]
    # 3. The ``refine`` best refined on the coarse readings, the ``polish`` best of those on
    # the fine ones.
    n_refine = min(max(1, refine), keep)
    n_polish = max(1, min(polish, n_refine))
    found_cost = np.full(n_polish, np.inf)
    found_t = np.zeros((n_polish, 3))
    for k in range(n_refine):
        if not best_cost[k] < np.inf:
            break
        cost, found = _levenberg_marquardt(
            best_t[k], coarse_a, va, geometry_a, ranges_a, coarse_b, pb, geometry_b, ranges_b,
            angle_min, increment, iterations, ftol, xtol,
        )  # fmt: skip
        if cost < found_cost[n_polish - 1]:
            _insert(found_cost, found_t, cost, found)
    final_cost, final_t = np.inf, found_t[0].copy()
    for k in range(n_polish):
        if not found_cost[k] < np.inf:
            break
        cost, found = _levenberg_marquardt(
            found_t[k], wa, va, geometry_a, ranges_a, wb, pb, geometry_b, ranges_b, angle_min,
            increment, polish_iterations, ftol, xtol,
        )  # fmt: skip
        if cost < final_cost:
            final_cost, final_t = cost, found
    return final_cost, final_t, 0, first, best_cost[0]


# --- the Python side --------------------------------------------------------------------------


def _packed(model: ShapeModel) -> tuple[np.ndarray, np.ndarray]:
    """The model's readings in its frame, a view's first reading first, then each view's second,
    ...; and its views as (x, y, cos, sin). Kept on the model, which is computed once."""
    key = "packed"
    if key not in model._thin:
        world = model.world_points()
        rank = np.zeros(model.owner.shape[0], dtype=np.int64)
        for v in range(model.n_views):
            rows = np.flatnonzero(model.owner == v)
            rank[rows] = np.arange(rows.size)
        order = np.lexsort((model.owner, rank))
        views = np.column_stack(
            (
                model.poses[:, 0],
                model.poses[:, 1],
                np.cos(model.poses[:, 2]),
                np.sin(model.poses[:, 2]),
            )
        )
        model._thin[key] = (
            np.ascontiguousarray(world[order]),
            np.ascontiguousarray(views),
            _geometry(model.bounds, model.ranges, model.angle_min, model.angle_increment),
        )
    return model._thin[key]


def _geometry(
    bounds: np.ndarray, ranges: np.ndarray, angle_min: float, increment: float
) -> np.ndarray:
    """Each view's wedge for ``_local``: its bounding rays (right, left) as unit vectors, the
    unit vector halfway between them, the cosine of the half-angle, and its far range: (V, 8).

    The far range bounds ``_local``'s reach (the least range of a reading's beam and its two
    neighbours) for every reading inside the wedge. Such a reading's bearing lies between the
    bounding rays (to far less than half a beam), so its beam b is between the rays' beams lo and
    hi, and b's neighbourhood holds the beam of lo + 1 .. hi - 1 nearest b: the reach is at most
    their largest range (infinite, no bound, when one is NaN or no beam is strictly inside).
    """
    right, left = bounds[:, 0], bounds[:, 1]
    mid, half = (left + right) / 2, (left - right) / 2
    far = np.full(bounds.shape[0], np.inf)
    n = ranges.shape[1]
    for j in range(bounds.shape[0]):
        lo = math.floor((right[j] - angle_min) / increment + 0.5 - 1e-6)
        hi = math.floor((left[j] - angle_min) / increment + 0.5 + 1e-6)
        inside = ranges[j, max(lo + 1, 0) : hi]
        if lo + 1 >= 0 and hi - 1 <= n - 1 and inside.size and not np.isnan(inside).any():
            far[j] = inside.max()
    return np.ascontiguousarray(
        np.column_stack(
            (
                np.cos(right),
                np.sin(right),
                np.cos(left),
                np.sin(left),
                np.cos(mid),
                np.sin(mid),
                np.cos(half),
                far,
            )
        )
    )


def _every_other_view(model: ShapeModel) -> ShapeModel:
    """The model with its views 0, 2, 4, ... (all of them when it has fewer than 4); kept."""
    key = "every other view"
    if key not in model._thin:
        keep = range(0, model.n_views, 2) if model.n_views >= 4 else range(model.n_views)
        model._thin[key] = _subset(model, list(keep))
    return model._thin[key]


def _pairs(a: ShapeModel, b: ShapeModel) -> int:
    """The denominator of mu(A u T(B)): both shapes' own pairs and the cross pairs."""
    return a.pairs + b.pairs + a.points.shape[0] * b.n_views + b.points.shape[0] * a.n_views


FAR_RATIO = 0.2
"""The least a pair's refined cross cost per reading-view pair may be, as a share of its best
start's before refinement (rough or coarse, ``_search``'s stages 1 and 2). On the fixtures
``bench/bench_shapes.py`` measures it on (the catalogue's kinds and their near neighbours, 20
views, 1 cm noise, every pair) the least share was 0.31 (1 % of pairs below 0.38, the median
0.79; ``near_ratio_min`` in its output): 0.2 leaves a margin. ``shape_distance``'s ``beyond``
gives up on a pair once even this share of its best start's cost puts d above ``beyond``."""


POOR_TIMES_MU = 3.0
"""A d searched the whole way that is more than this many times the larger of the two shapes'
own inconsistency mu is searched again, thoroughly (``THOROUGH``); one object seen on two
occasions gives d about its mu."""
THOROUGH = 8
"""The thorough search refines this many of the best starts and polishes every one of them on
``distance_points`` readings (the default polishes the best ``ShapeConfig.polish`` by their
cost on ``start_points`` readings). Case: a chair, four thin legs. The cost of two chair shapes
rises from 1.5e-5 to 4.6e-3 m^2 a reading 1 cm or 1 degree from their alignment (a beam that
passed between two legs now meets one), and on two readings per view a wrong alignment can cost
less than the right one: of the 5 occasions' 10 pairs on each split, 3 (dev) and 1 (test) ended
at 3e-3 to 5e-3 where polishing 8 starts finds 1e-5, as most of the chair's pairs have."""


ALIKE = 0.1
"""Two shapes whose readings' smallest enclosing circles differ in radius by at most this share
of the larger may be one kind: ``thorough`` searches such a pair the whole way even when the
first pass gave up on it. The give-up assumes a pair's refined cost is at least ``FAR_RATIO`` of
its best start's; for thin parts it can be far less (a chair's pairs: 1e-5 after starts at 1e-2,
where no start lands within a centimetre of the alignment)."""


def _reach(model: ShapeModel) -> float:
    """The radius of the smallest circle enclosing the model's readings, m; kept."""
    key = "reach"
    if key not in model._thin:
        from grounding.objects.snapshots import min_enclosing_circle

        model._thin[key] = float(min_enclosing_circle(model.world_points())[2])
    return model._thin[key]


def _alike(a: ShapeModel, b: ShapeModel) -> bool:
    """Whether the two shapes' sizes are within ``ALIKE`` of each other (``_reach``)."""
    ra, rb = _reach(a), _reach(b)
    return abs(ra - rb) <= ALIKE * max(ra, rb)


@dataclass(frozen=True)
class SearchStages:
    """What ``_search`` found at each stage, per reading-view pair (m^2), for calibrating
    ``FAR_RATIO``: the best rough start's, the best coarse start's and the refined cross cost;
    and the stage it ended at (0: the whole way)."""

    rough: float
    coarse: float
    refined: float
    stage: int


def _run_search(
    a: ShapeModel,
    b: ShapeModel,
    config: ShapeConfig,
    beyond: float | None,
    ratio: float = FAR_RATIO,
    thorough: bool = False,
) -> tuple[Match, SearchStages]:
    a = a.thinned(config.distance_points)
    b = b.thinned(config.distance_points)
    a0, b0 = a.thinned(config.start_points), b.thinned(config.start_points)
    coarse_a = _packed(a0)[0]
    coarse_b = _packed(b0)[0]
    ra, rb = _every_other_view(a0), _every_other_view(b0)
    rough_a, rough_va, rough_ga = _packed(ra)
    rough_b, _, rough_gb = _packed(rb)
    wa, va, ga = _packed(a)
    wb, _, gb = _packed(b)
    pairs = _pairs(a, b)
    own = a.sum_sq + b.sum_sq
    cross_pairs = pairs - a.pairs - b.pairs
    rough_pairs = rough_a.shape[0] * rb.n_views + rough_b.shape[0] * ra.n_views
    coarse_pairs = coarse_a.shape[0] * b.n_views + coarse_b.shape[0] * a.n_views
    give_up_rough = give_up_coarse = np.inf
    if beyond is not None:
        # d >= (own + ratio * (stage cost per pair) * cross_pairs) / pairs > beyond
        per_pair = max(0.0, beyond * pairs - own) / (ratio * cross_pairs)
        give_up_rough, give_up_coarse = per_pair * rough_pairs, per_pair * coarse_pairs

    def search(
        refine: int, polish: int, give_up: bool = True
    ) -> tuple[float, np.ndarray, int, float, float]:
        up_rough, up_coarse = (give_up_rough, give_up_coarse) if give_up else (np.inf, np.inf)
        return _search(
            rough_a, rough_va, rough_ga, ra.ranges, rough_b, rb.poses, rough_gb, rb.ranges,
            coarse_a, coarse_b, wa, va, ga, a.ranges, wb, b.poses, gb, b.ranges,
            a.centroid, b.centroid, config.starts, config.rough, config.nudged,
            float(config.nudge), refine, polish, a.angle_min, a.angle_increment, LM_ITERATIONS,
            POLISH_ITERATIONS, LM_FTOL, LM_XTOL, up_rough, up_coarse,
        )  # fmt: skip

    total, t, stage, rough, coarse = search(config.refine, config.polish)
    poor = POOR_TIMES_MU * max(a.mu, b.mu) * pairs - own  # the cross sum of squares of a poor d
    if thorough and (total > poor if stage == 0 else _alike(a, b)):
        again, t_again, done, *_ = search(
            max(config.refine, THOROUGH), max(config.polish, THOROUGH), give_up=False
        )
        if done == 0 and (stage != 0 or again < total):
            total, t, stage = again, t_again, 0
    stages = SearchStages(
        float(rough / rough_pairs),
        float(coarse / coarse_pairs),
        float(total / cross_pairs) if stage == 0 else math.nan,
        int(stage),
    )
    transform = Pose(float(t[0]), float(t[1]), wrap_angle(float(t[2])))
    if stage == 0:
        return Match((own + total) / pairs, transform), stages
    per_pair = stages.rough if stage == 1 else stages.coarse
    bound = (own + ratio * per_pair * cross_pairs) / pairs
    return Match(bound, transform, exact=False), stages


def shape_distance(
    a: ShapeModel,
    b: ShapeModel,
    config: ShapeConfig | None = None,
    *,
    beyond: float | None = None,
    thorough: bool = False,
) -> Match:
    """d(A, B) = min over rigid transforms T of mu(A u T(B)) (Eq 13), normalised as mu is.

    Multi-start over the heading gamma (``config.starts`` evenly spaced), the offset lambda of
    each seeded so that the readings' centres (``grounding.shapes.shape._seed_centre``) coincide, and
    around the ``config.nudged`` best of them lambda nudged by ``config.nudge``; the starts are
    ranked on ``config.start_points`` readings per view (dropping a start as soon as it cannot be
    among the best) and the ``config.refine`` best refined by the compiled Levenberg-Marquardt
    over (lambda, gamma) (module doc).

    ``beyond`` (m^2): a cheaper first pass for pairs that are surely far. Once the best start's
    cost (after the rough ranking, or after the coarse one) puts d above ``beyond`` even at
    ``FAR_RATIO`` of it, the search stops there and returns that estimate (``Match.exact``
    False, ``distance`` > ``beyond``); every pair it does not give up on is searched exactly as
    without ``beyond``, to the same d and T.

    ``thorough``: a pair searched the whole way whose d is poor (above ``POOR_TIMES_MU`` times
    the larger mu) is searched again refining and polishing ``THOROUGH`` starts, and the lower
    d kept: for d between two shapes (concepts, classification), where a missed alignment
    makes one kind look like two; not for a view matched tick by tick.
    """
    return _run_search(a, b, config or _DEFAULT_CONFIG, beyond, thorough=thorough)[0]


def prepare(shape: ShapeModel, config: ShapeConfig | None = None) -> ShapeModel:
    """``shape`` with what d's search reads of it computed and kept on it: its readings thinned to
    ``config.distance_points`` and ``config.start_points`` per view, their packings and the rough
    stage's every other view. d between one shape and many others then computes them once, not
    once per pair, and a prepared shape sent to another process carries them. d is unchanged
    (the search would compute the same). Returns ``shape`` itself."""
    config = config or _DEFAULT_CONFIG
    a = shape.thinned(config.distance_points)
    a0 = a.thinned(config.start_points)
    _packed(a)
    _packed(a0)
    _packed(_every_other_view(a0))
    return shape


def search_stages(a: ShapeModel, b: ShapeModel, config: ShapeConfig | None = None) -> SearchStages:
    """The costs per reading-view pair at each stage of the whole search (``SearchStages``)."""
    return _run_search(a, b, config or _DEFAULT_CONFIG, None)[1]


def cross_terms(a: ShapeModel, b: ShapeModel, transform: Pose) -> tuple[float, int]:
    """The cross terms of mu(A u T(B)) at one transform T (no search), by the compiled cost:
    the sum of squared error vectors of A's readings against T(B)'s views and T(B)'s readings
    against A's views, and the number of those reading-view pairs; A and B as given."""
    wa, va, ga = _packed(a)
    wb, _, gb = _packed(b)
    vb = np.empty((b.n_views, 4))
    t = np.array(transform, dtype=np.float64)
    total = _cost(
        wa, va, ga, a.ranges, wb, b.poses, gb, b.ranges, t, a.angle_min,
        a.angle_increment, np.inf, vb,
    )  # fmt: skip
    return float(total), a.points.shape[0] * b.n_views + b.points.shape[0] * a.n_views


def cross_cost(a: ShapeModel, b: ShapeModel, transform: Pose) -> float:
    """mu(A u T(B)) at one transform T (no search), by the compiled cost; A and B as given."""
    total, _ = cross_terms(a, b, transform)
    return (a.sum_sq + b.sum_sq + total) / _pairs(a, b)


# --- the baseline: the previous optimiser (scipy, finite differences) --------------------------


def _cross(a: ShapeModel, b: ShapeModel, t: np.ndarray, oa: np.ndarray, ob: np.ndarray) -> float:
    sab = _errors(
        a.poses, a.points, a.owner, b.poses, b.bounds, b.ranges, _IDENTITY, t,
        a.angle_min, a.angle_increment, False, oa,
    )  # fmt: skip
    sba = _errors(
        b.poses, b.points, b.owner, a.poses, a.bounds, a.ranges, t, _IDENTITY,
        a.angle_min, a.angle_increment, False, ob,
    )  # fmt: skip
    return sab + sba


@numba.njit(cache=True)
def _rank_starts(
    pa, qa, oa_owner, ba, ra, pb, qb, ob_owner, bb, rb, starts, angle_min, increment, oa, ob
):  # pragma: no cover - compiled
    """The cross sum of squares of A and T(B) at each start T (rows of ``starts``), in one call."""
    costs = np.empty(starts.shape[0])
    identity = np.zeros(3)
    for k in range(starts.shape[0]):
        t = starts[k]
        costs[k] = _errors(
            pa, qa, oa_owner, pb, bb, rb, identity, t, angle_min, increment, False, oa
        )
        costs[k] += _errors(
            pb, qb, ob_owner, pa, ba, ra, t, identity, angle_min, increment, False, ob
        )
    return costs


def shape_distance_baseline(
    a: ShapeModel, b: ShapeModel, config: ShapeConfig | None = None
) -> Match:
    """``shape_distance`` as it was before the compiled search: every start ranked in full, the
    best refined by ``scipy.optimize.least_squares`` (LM, finite differences). Kept as the
    baseline the fast path is tested and benchmarked against."""
    config = config or _DEFAULT_CONFIG
    a = a.thinned(config.distance_points)
    b = b.thinned(config.distance_points)
    pa, pb = a.points.shape[0], b.points.shape[0]
    va, vb = a.n_views, b.n_views
    pairs = a.pairs + b.pairs + pa * vb + pb * va
    base = a.sum_sq + b.sum_sq
    oa = np.empty((pa, vb, 2))
    ob = np.empty((pb, va, 2))
    scale = 1.0 / math.sqrt(pairs)
    ca, cb = a.centroid, b.centroid
    # The starts are ranked on fewer readings per view (a coarse look is enough to rank them).
    a0, b0 = a.thinned(config.start_points), b.thinned(config.start_points)
    oa0 = np.empty((a0.points.shape[0], vb, 2))
    ob0 = np.empty((b0.points.shape[0], va, 2))
    starts = np.empty((config.starts, 3))
    for k in range(config.starts):
        gamma = 2 * math.pi * k / config.starts
        moved = Pose(0.0, 0.0, gamma).to_world(cb[None, :])[0]
        starts[k] = (ca[0] - moved[0], ca[1] - moved[1], gamma)
    costs = _rank_starts(
        a0.poses, a0.points, a0.owner, a0.bounds, a0.ranges,
        b0.poses, b0.points, b0.owner, b0.bounds, b0.ranges,
        starts, a.angle_min, a.angle_increment, oa0, ob0,
    )  # fmt: skip
    # Around the best headings, lambda a little off the centres too: a chair's legs leave a
    # basin of a few cm, and two shapes' centres differ by about that much.
    best_k = np.argsort(costs, kind="stable")[: config.nudged]
    step = config.nudge
    nudges = np.array(
        [(dx, dy) for dx in (-step, 0.0, step) for dy in (-step, 0.0, step) if dx or dy]
    )
    more = np.concatenate([starts[k] + np.column_stack((nudges, np.zeros(8))) for k in best_k])
    more_costs = _rank_starts(
        a0.poses, a0.points, a0.owner, a0.bounds, a0.ranges,
        b0.poses, b0.points, b0.owner, b0.bounds, b0.ranges,
        more, a.angle_min, a.angle_increment, oa0, ob0,
    )  # fmt: skip
    starts = np.concatenate((starts, more))
    costs = np.concatenate((costs, more_costs))
    seeds = [(float(costs[k]), starts[k]) for k in np.argsort(costs, kind="stable")]

    def residuals(t: np.ndarray) -> np.ndarray:
        _cross(a, b, t, oa, ob)
        return np.concatenate((oa.ravel(), ob.ravel())) * scale

    best = (math.inf, seeds[0][1])
    for _, t0 in seeds[: max(1, config.refine)]:
        cost, t = _refine(residuals, t0, pairs)
        if cost < best[0]:
            best = (cost, t)
    total, t = best
    return Match((base + total) / pairs, Pose(float(t[0]), float(t[1]), wrap_angle(float(t[2]))))


def _refine(
    residuals: Callable[[np.ndarray], np.ndarray], t0: np.ndarray, pairs: int
) -> tuple[float, np.ndarray]:
    fit = least_squares(
        residuals, t0, method="lm", diff_step=1e-3, ftol=1e-4, xtol=1e-4, max_nfev=_NFEV
    )
    return float(2.0 * fit.cost) * pairs, fit.x  # back to a sum of squares


def refine_match(
    a: ShapeModel, b: ShapeModel, seed: Pose, config: ShapeConfig | None = None
) -> Match:
    """The argmin of mu(A u T(B)) over T by the compiled Levenberg-Marquardt from ``seed`` alone
    (no multi-start), A on ``config.distance_points`` readings per view, B as given: for
    following a matched object tick by tick (Eq 14), seeded by the last tick's T. The same
    minimum as ``refine_match_baseline`` (scipy, finite differences) at a tenth of its time."""
    config = config or _DEFAULT_CONFIG
    a = a.thinned(config.distance_points)
    wa, va, ga = _packed(a)
    wb, _, gb = _packed(b)
    cost, t = _levenberg_marquardt(
        np.array(seed, dtype=np.float64), wa, va, ga, a.ranges, wb, b.poses, gb, b.ranges,
        a.angle_min, a.angle_increment, LM_ITERATIONS, LM_FTOL, LM_XTOL,
    )  # fmt: skip
    return Match(
        (a.sum_sq + b.sum_sq + cost) / _pairs(a, b),
        Pose(float(t[0]), float(t[1]), wrap_angle(float(t[2]))),
    )


def refine_match_baseline(
    a: ShapeModel, b: ShapeModel, seed: Pose, config: ShapeConfig | None = None
) -> Match:
    """``refine_match`` by ``scipy.optimize.least_squares`` with a finite-difference Jacobian
    (the optimiser it replaced; kept to check it against)."""
    config = config or _DEFAULT_CONFIG
    a = a.thinned(config.distance_points)
    pa, pb = a.points.shape[0], b.points.shape[0]
    pairs = a.pairs + b.pairs + pa * b.n_views + pb * a.n_views
    oa = np.empty((pa, b.n_views, 2))
    ob = np.empty((pb, a.n_views, 2))
    scale = 1.0 / math.sqrt(pairs)

    def residuals(t: np.ndarray) -> np.ndarray:
        _cross(a, b, t, oa, ob)
        return np.concatenate((oa.ravel(), ob.ravel())) * scale

    cost, t = _refine(residuals, np.array(seed, dtype=np.float64), pairs)
    return Match(
        (a.sum_sq + b.sum_sq + cost) / pairs,
        Pose(float(t[0]), float(t[1]), wrap_angle(float(t[2]))),
    )


def distance(a: ShapeModel, b: ShapeModel, config: ShapeConfig | None = None) -> float:
    """d(A, B) (Eq 13) between two shapes: ``shape_distance(a, b, thorough=True).distance``."""
    return shape_distance(a, b, config, thorough=True).distance
