"""How well a scan constrains the pose: its match's information, weak directions and covariance.

The surface match (``grounding.localization.matching``) pins the pose across each surface a reading lies on.
Summed over the readings, the Gauss-Newton information ``H = sum w J^T J`` says which directions
the scan constrains: in a long corridor the side walls pin the robot across the corridor and in
heading, and nothing along it (there, what the match seems to say comes from where the map's
earlier endpoints happen to lie, and pulls the estimate back towards the pose they were seen
from). ``scan_information`` computes ``H`` at a pose; ``weak_direction`` finds the position
direction whose information is below ``min_information``, where the estimate should keep the
odometry's prediction; ``covariance`` is ``(H + prior)^-1``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from grounding.localization.borrowed import borrowed_surfaces
from grounding.localization.matching import (
    GaussNewton,
    ScanPoints,
    borrowed_points,
    least_spread,
    point_to_line_patch,
)
from grounding.map.static_map import SurfaceView
from grounding.map.surfaces import patch_spread

__all__ = ["covariance", "scan_constraint", "scan_information", "weak_direction"]


@numba.njit(cache=True, inline="always")
def _scan_line(pts, m, gap, tol):
    """The unit normal (robot frame) of the line through scan point ``m``'s neighbours in the
    point set, when both lie within ``gap`` of it and it lies within ``tol`` of their chord;
    (0, 0) otherwise (an edge, a corner, a thin object, the scan's ends)."""
    n = pts.x.shape[0]
    if m <= 0 or m >= n - 1:
        return 0.0, 0.0
    px = pts.x[m]
    py = pts.y[m]
    ax = pts.x[m - 1]
    ay = pts.y[m - 1]
    bx = pts.x[m + 1]
    by = pts.y[m + 1]
    if math.hypot(ax - px, ay - py) > gap or math.hypot(bx - px, by - py) > gap:
        return 0.0, 0.0
    tx = bx - ax
    ty = by - ay
    tn = math.hypot(tx, ty)
    if tn <= 0.0 or abs((px - ax) * ty - (py - ay) * tx) / tn > tol:
        return 0.0, 0.0
    return -ty / tn, tx / tn


LINE_GAP = 1.5
"""m: a scan point's neighbours farther than this do not make a line with it."""
LINE_TOLERANCE = 0.03
"""m: a scan point off its neighbours' chord by more than this does not lie on a line."""
AGREEMENT_RANGE = 1.5
"""m: readings from this range on are checked against the scan's own line (nearer, the map's
patches pool many beams and the scan's neighbours lie too close together to say better: a
corner's patches would be dropped)."""
MIN_AGREEMENT = math.cos(math.radians(15.0))
"""The least |cos| between a map patch's normal and the scan's own line's normal for the
reading to count towards the information."""


@numba.njit(cache=True)
def _information(sv, pts, x, y, th, scale, range_sigma, gate, lines_only, ux, uy):
    sv = borrowed_surfaces(sv)
    pts = borrowed_points(pts)
    c = math.cos(th)
    s = math.sin(th)
    k2 = scale * scale
    inv_r2 = 1.0 / (range_sigma * range_sigma)
    gate2 = gate * gate
    h = np.zeros((3, 3))
    along = 0.0  # the information along (ux, uy)
    spread = 0.0  # ... times the matched patch's spread
    qx = qy = 0.0
    floor = least_spread(sv, pts, x, y, th, gate2, ux, uy)
    for m in range(pts.x.shape[0]):
        ok, w, nx_, ny_, j2, _, pnx, pny = point_to_line_patch(
            sv, pts, m, x, y, c, s, gate2, inv_r2, k2, floor
        )
        if not ok:
            continue
        qx = x + c * pts.x[m] - s * pts.y[m]
        qy = y + s * pts.x[m] + c * pts.y[m]
        if lines_only:
            # the patch's own normal (the one point_to_line_patch looked up for this reading)
            if pnx == 0.0 and pny == 0.0 and pts.nx[m] == 0.0 and pts.ny[m] == 0.0:
                # a point-like patch without the scan's own line: the match takes the
                # direction from the patch to the point as the normal, which says only where
                # the map's earlier endpoints fell, not a surface
                continue
            # the scan's own line through this reading, where there is one, must agree with
            # the normal matched: a patch of a wall seen at a grazing angle from one place pools
            # a beam or two's noisy endpoints, and its fitted line follows the beams
            lx, ly = 0.0, 0.0
            if pts.x[m] * pts.x[m] + pts.y[m] * pts.y[m] >= AGREEMENT_RANGE * AGREEMENT_RANGE:
                lx, ly = _scan_line(pts, m, LINE_GAP, LINE_TOLERANCE)
            agree = abs((c * lx - s * ly) * nx_ + (s * lx + c * ly) * ny_)
            if (lx != 0.0 or ly != 0.0) and agree < MIN_AGREEMENT:
                continue
        j = (nx_, ny_, j2)
        for a in range(3):
            for b in range(3):
                h[a, b] += w * j[a] * j[b]
        if ux != 0.0 or uy != 0.0:
            wu = w * (nx_ * ux + ny_ * uy) ** 2
            along += wu
            spread += wu * patch_spread(sv, qx, qy)
    return h, (spread / along if along > 0.0 else 0.0)


@numba.njit(cache=True)
def _information_tuples(
    sv, pts, x, y, th, scale, range_sigma, gate, lines_only, ux, uy
):  # pragma: no cover - compiled
    """``_information`` with its named tuples as plain ones (``grounding.localization.matching``'s
    ``match_surfaces`` says why)."""
    return _information(
        SurfaceView(*sv), ScanPoints(*pts), x, y, th, scale, range_sigma, gate, lines_only, ux, uy
    )


def scan_information(
    sv: SurfaceView,
    pts: ScanPoints,
    x: float,
    y: float,
    theta: float,
    gn: GaussNewton,
    lines_only: bool = True,
) -> np.ndarray:
    """The surface match's information matrix at the pose (x, y, theta): float64 (3, 3), in the
    map frame's x, y (per m^2) and heading (per rad^2).

    With ``lines_only`` (the default), a reading counts only where it lies on a line: the map's
    patch has a normal, or the scan's own neighbours give one. A point-like patch of one or two
    endpoints (a wall seen at a grazing angle from afar, a fresh map) gives the match a normal
    from the patch to the point, which pins the pose to where the earlier endpoints happened to
    fall; counted, it would make a corridor look constrained along its length. Where the scan's
    neighbours around a reading make a line, the normal matched must also agree with it
    (``MIN_AGREEMENT``): a patch fitted to a beam or two's endpoints seen at a grazing angle from
    one place follows the beams, and its tilted normal would pin the robot along the wall.
    """
    return scan_constraint(sv, pts, x, y, theta, gn, lines_only)[0]


def scan_constraint(
    sv: SurfaceView,
    pts: ScanPoints,
    x: float,
    y: float,
    theta: float,
    gn: GaussNewton,
    lines_only: bool = True,
    along: tuple[float, float] | None = None,
) -> tuple[np.ndarray, float]:
    """``scan_information`` and, along the unit direction ``along`` (map frame), how well the
    map knows the surfaces that constrain it: the information-weighted mean of the matched
    patches' spread (``grounding.map.surfaces.patch_spread``, m^2; 0 without ``along``). Matched to
    surfaces mapped from a pose that had drifted along ``along`` by a variance V, the pose is
    known along it no better than V: the surfaces were put where the drifted pose saw them.
    """
    ux, uy = (0.0, 0.0) if along is None else (float(along[0]), float(along[1]))
    h, spread = _information_tuples(
        tuple(sv), tuple(pts), float(x), float(y), float(theta), gn.scale, gn.range_sigma,
        gn.gate, lines_only, ux, uy,
    )  # fmt: skip
    return h, float(spread)


def weak_direction(information: np.ndarray, min_information: float) -> np.ndarray | None:
    """The unit direction (map frame, x and y) along which the scan's position information is
    below ``min_information`` (per m^2), or None when it constrains both.

    The heading's coupling is taken out first (the Schur complement): what the scan says of the
    position once the heading is whatever fits best.
    """
    h = np.asarray(information, dtype=np.float64)
    if _surely_constrained(h, min_information):
        return None
    hxy = h[:2, :2]
    if h[2, 2] > 1e-12:
        hxy = hxy - np.outer(h[:2, 2], h[2, :2]) / h[2, 2]
    values, vectors = np.linalg.eigh(hxy)
    if values[0] >= min_information:
        return None
    return vectors[:, 0]


SURE_MARGIN = 1e-9
"""The share of the larger eigenvalue by which the closed form's smaller one must clear
``min_information`` for ``weak_direction`` to skip ``numpy.linalg.eigh`` (its rounding is some
1e-16 of the larger one: LAPACK's value clears the bound too, so the answer is the same)."""


def _surely_constrained(h: np.ndarray, min_information: float) -> bool:
    """Whether the position information's smaller eigenvalue (heading's coupling out, as in
    ``weak_direction``) is at least ``min_information`` by more than rounding could move it: the
    2 x 2 closed form in plain floats, which costs a small share of ``numpy.linalg.eigh``."""
    a, off, c = float(h[0, 0]), float(h[1, 0]), float(h[1, 1])  # eigh reads the lower triangle
    hh = float(h[2, 2])
    if hh > 1e-12:
        a -= float(h[0, 2]) * float(h[2, 0]) / hh
        off -= float(h[1, 2]) * float(h[2, 0]) / hh
        c -= float(h[1, 2]) * float(h[2, 1]) / hh
    mean = 0.5 * (a + c)
    spread = math.hypot(0.5 * (a - c), off)
    if not (math.isfinite(mean) and math.isfinite(spread)):
        return False
    return mean - spread >= min_information + SURE_MARGIN * (abs(mean) + spread)


def covariance(information: np.ndarray, w_xy: float, w_theta: float) -> np.ndarray:
    """The estimate's covariance, ``(H + prior)^-1``: float64 (3, 3), m^2 and rad^2.

    By the symmetric 3 x 3 adjugate over the determinant, compiled (``_inverse3``): LAPACK's
    inverse through ``numpy.linalg.inv`` cost 50-75 us a tick with its code cold in the cache,
    this under 10. The two agree to rounding (a few units in the last place; the matrix is
    positive definite and well conditioned, the prior's weights on its diagonal), not bit for bit.
    """
    return _inverse3(np.asarray(information, dtype=np.float64), float(w_xy), float(w_theta))


@numba.njit(cache=True)
def _inverse3(h, w_xy, w_theta):  # pragma: no cover - compiled
    """(H + diag(w_xy, w_xy, w_theta))^-1 from H's upper triangle (H is symmetric)."""
    a, b, c = h[0, 0] + w_xy, h[0, 1], h[0, 2]
    d, e, f = h[1, 1] + w_xy, h[1, 2], h[2, 2] + w_theta
    m00 = d * f - e * e
    m01 = c * e - b * f
    m02 = b * e - c * d
    det = a * m00 + b * m01 + c * m02
    out = np.empty((3, 3))
    out[0, 0] = m00 / det
    out[0, 1] = out[1, 0] = m01 / det
    out[0, 2] = out[2, 0] = m02 / det
    out[1, 1] = (a * f - c * c) / det
    out[1, 2] = out[2, 1] = (b * c - a * e) / det
    out[2, 2] = (a * d - b * b) / det
    return out
