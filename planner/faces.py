"""Push faces: an object's face normals from its concept's shape, and the push heading a face suggests.

A disc bumper pushing a box on a face at a slant meets it along the face's normal, so the box
slides off the heading, towards that normal, and the push law turns after it: the push drifts
off its line and the robot repositions. The faces of a concept's shape (object frame) are the sides
of its readings' minimum-area enclosing rectangle (rotating calipers over the convex hull:
``scipy.spatial.ConvexHull``); head(tau) (Eq 14) turns them into the map. ``push_heading`` then
leans the push heading from the direction to the goal towards the nearest face's normal, by at
most ``within``: the line precondition still holds, and the slant, so the drift, is smaller.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from kb.ontology import Point


def face_normals(points: np.ndarray) -> tuple[float, ...]:
    """The outward normals (rad, the points' frame) of the four sides of the points'
    minimum-area enclosing rectangle; () when the points span no area.

    >>> square = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    >>> [round(math.degrees(a)) for a in face_normals(square)]
    [0, 90, 180, -90]
    """
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 3:
        return ()
    try:
        hull = pts[ConvexHull(pts).vertices]
    except QhullError:
        return ()
    edges = np.roll(hull, -1, axis=0) - hull
    best, best_area = 0.0, math.inf
    for angle in np.arctan2(edges[:, 1], edges[:, 0]) % (math.pi / 2):
        c, s = math.cos(angle), math.sin(angle)
        u = hull @ np.array([c, s])
        v = hull @ np.array([-s, c])
        area = float((u.max() - u.min()) * (v.max() - v.min()))
        if area < best_area:
            best, best_area = float(angle), area
    return tuple(math.remainder(best + k * math.pi / 2, 2 * math.pi) for k in range(4))


def push_heading(
    loc: Point,
    target: Point,
    head: float | None,
    normals: Sequence[float],
    within: float,
    away: bool = False,
) -> tuple[float, float | None]:
    """(the heading to push with, the slant: the chosen face's push direction off the direction
    to the goal, rad; None without faces).

    Pushing on the face whose outward normal is n moves the object along -n; the face chosen is
    the one whose push direction is nearest the direction from ``loc`` to ``target``, and the
    heading leans from that direction towards it by at most ``within`` rad.

    Args:
        loc: loc(tau), m.
        target: where the object must go, m.
        head: head(tau), rad (Eq 14), None when unknown.
        normals: the faces' outward normals in the object's frame, rad (``face_normals``).
        within: rad: how far the heading may lean off the direction to the goal.
    """
    way = math.atan2(target[1] - loc[1], target[0] - loc[0])
    if head is None or not normals:
        return way, None
    slants = [math.remainder(head + n + math.pi - way, 2 * math.pi) for n in normals]
    slant = min(slants, key=abs)
    lean = max(-within, min(within, slant))
    return way - lean if away else way + lean, slant
