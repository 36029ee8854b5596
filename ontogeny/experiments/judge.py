"""Success as stated: a compiled percept goal judged against the simulator's truth (evaluation only).

The goal's own bound, with no slack unless one is named and passed:

- approach (``dist(tau) <= D``): the true distance from the robot's centre (where the laser sits)
  to the object's outline is at most D;
- face (``angle(tau) within B of 90``): the true bearing of the object's centre, in the percept's
  degrees (90 ahead), lies within B of 90;
- place (``loc(tau) within T of P``): the object's true centre lies within T of P.

Bounds are inclusive, as ``kb.ontology.PerceptGoal.satisfied`` reads them. ``slack`` widens every
bound by its value in the goal's own unit (m, or degrees for face); it is 0 by default, and a caller
that passes another value should print it.

>>> from kb.ontology import PerceptGoal
>>> from sim.objects import CATALOGUE
>>> goal = PerceptGoal("recycle-bin", "label", "dist", "<=", 1.0)
>>> judge(goal, Pose(0.0, 0.0, 0.0), CATALOGUE["recycle-bin"], Pose(1.2, 0.0, 0.0)).holds
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kb.errors import OntogenyError
from kb.ontology import PerceptGoal
from sim.objects import ObjectKind
from sim.sensors import Pose

__all__ = ["JudgeError", "Verdict", "judge", "outline_distance", "true_bearing"]


class JudgeError(OntogenyError, ValueError):
    """Raised when a goal cannot be judged: a percept the judge does not know, a negative slack."""


@dataclass(frozen=True)
class Verdict:
    """What the truth says of one percept goal.

    Args:
        holds: the truth meets the goal's bound (widened by ``slack``).
        value: the true value of the goal's percept (m, degrees, or the centre's distance from
            the target for place, m).
        bound: the bound ``value`` was compared with (the goal's, plus ``slack``).
        slack: the slack used (0 unless named).
    """

    holds: bool
    value: float
    bound: float
    slack: float = 0.0

    def as_dict(self) -> dict[str, float | bool]:
        return {
            "holds": self.holds,
            "value": round(self.value, 5),
            "bound": self.bound,
            "slack": self.slack,
        }


def outline_distance(kind: ObjectKind, pose: Pose, point: tuple[float, float]) -> float:
    """The distance from ``point`` to the outline of ``kind`` at ``pose`` (0 inside it), m."""
    local = pose.to_local(np.array([point], dtype=np.float64))[0]
    best = math.inf
    for polygon in kind.polygons:
        pts = np.asarray(polygon, dtype=np.float64)
        inside = True
        for a, b in zip(pts, np.roll(pts, -1, axis=0), strict=True):
            ab, ap = b - a, local - a
            s = min(1.0, max(0.0, float(ap @ ab) / float(ab @ ab)))
            best = min(best, float(np.hypot(*(ap - s * ab))))
            inside &= float(ab[0] * ap[1] - ab[1] * ap[0]) >= 0.0  # counter-clockwise: left of all
        if inside:
            return 0.0
    for cx, cy, r in kind.circles:
        best = min(best, max(0.0, math.hypot(local[0] - cx, local[1] - cy) - r))
    return best


def true_bearing(robot: Pose, centre: tuple[float, float]) -> float:
    """The bearing of ``centre`` from the robot, in the percept's degrees (90 straight ahead,
    larger to the left), in (-90, 270]."""
    x, y, _ = robot.relative(Pose(centre[0], centre[1], 0.0))
    return 90.0 + math.degrees(math.atan2(y, x))


def judge(
    goal: PerceptGoal, robot: Pose, kind: ObjectKind, pose: Pose, *, slack: float = 0.0
) -> Verdict:
    """Does the truth (the robot's and the goal's object's true poses) meet ``goal``?

    Args:
        goal: a compiled percept goal (dist ``<=``, angle ``within``, loc ``within``).
        robot: the robot's true pose.
        kind: the goal's object's kind (its outline, for dist).
        pose: the object's true pose (its centroid and heading).
        slack: added to the bound, in the goal's unit; 0 by default (success as stated).

    Raises:
        JudgeError: a negative or non-finite slack, or a goal on another percept or relation.
    """
    if not (math.isfinite(slack) and slack >= 0.0):
        raise JudgeError(f"slack must be finite and >= 0, actual value: {slack}")
    if goal.percept == "dist" and goal.relation == "<=":
        value = outline_distance(kind, pose, (robot.x, robot.y))
        bound = float(goal.target) + slack  # type: ignore[arg-type]
        return Verdict(value <= bound, value, bound, slack)
    if goal.percept == "angle" and goal.relation == "within" and not isinstance(goal.target, tuple):
        value = true_bearing(robot, (pose.x, pose.y))
        bound = goal.tolerance + slack
        return Verdict(abs(value - float(goal.target)) <= bound, value, bound, slack)
    if goal.percept == "loc" and goal.relation == "within" and isinstance(goal.target, tuple):
        value = math.dist((pose.x, pose.y), goal.target)
        bound = goal.tolerance + slack
        return Verdict(value <= bound, value, bound, slack)
    raise JudgeError(
        "the judge knows dist <=, angle within and loc within goals, actual value: "
        f"{goal.percept} {goal.relation} ({goal})"
    )
