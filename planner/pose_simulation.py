"""Pose simulation: sample robot poses, predict the percepts there, keep those where a whole context holds.

When several preconditions of an action fail at once, the paper's robot "simulates observations
from multiple poses to find a pose from which the perceptual preconditions are satisfied". For
each candidate pose the object's percepts are predicted (``Predictor``); a pose is kept when the
action's whole context holds there, its heading precondition too (``dir[head(rho)]``: the line
from the object along its way, the line from the robot's centre through it, which is head(rho)
once the push law holds it straight ahead, passes the goal), and the robot fits there (``fits``). The
kept poses are ranked by how well they satisfy the context, then by how far the robot is.

``MapPredictor`` predicts them with the map's scan prediction, the object's shape cast in (a disc
of its size until shapes are learned online); ``DiscPredictor`` geometrically, without the map
(for tests on hand-made situations).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from kb.ontology import Action, Behaviour, Point
from planner.backchain import LINE_DEGREES, Check, line_holds
from sim.sensors import Pose, wrap_angle

SAMPLES = 600
"""Candidate poses per simulation."""
REACH = 3.0
"""m: the farthest from the object a generic candidate pose is sampled."""


class Predictor(Protocol):
    """Predicts the object's percepts seen from a pose: {"angle", "dist"}, or None when out of view."""

    def predict(self, pose: Pose, loc: Point, size: float) -> dict[str, float] | None: ...


@dataclass(frozen=True)
class DiscPredictor:
    """The object as a disc of radius ``size`` at ``loc``, seen by a laser at the robot's centre.

    angle is 90 plus the bearing of the centre in degrees (beam-index units); dist the range to
    the disc's nearest point. Out of view: behind the laser's half-plane (|bearing| > ``fov``/2).

    >>> DiscPredictor().predict(Pose(0.0, 0.0, 0.0), (1.0, 1.0), 0.2)
    {'angle': 135.0, 'dist': 1.214...}
    """

    fov: float = math.pi

    def predict(self, pose: Pose, loc: Point, size: float) -> dict[str, float] | None:
        seen = pose.relative(Pose(loc[0], loc[1], 0.0))
        bearing = math.atan2(seen.y, seen.x)
        if abs(bearing) > self.fov / 2:
            return None
        return {
            "angle": 90.0 + math.degrees(bearing),
            "dist": max(math.hypot(seen.x, seen.y) - size, 0.0),
        }


@dataclass(frozen=True)
class MapPredictor:
    """The map's scan prediction (``grounding.map.scan_prediction.predict_scan``) with the object cast in.

    The scan a pose would read on the map is predicted twice, without and with the object's
    shape at loc(tau); the beams the object cuts shorter are its support, and angle and dist
    follow as Eq 6 and 7 define them. Out of view (hidden by the map, beyond the laser's field):
    None. The object's shape is a disc of its size until shapes are learned online (issue 9).

    Args:
        static_map: the map (``grounding.map.occupancy.OccupancyGrid``).
        bearings: the laser's beam bearings about the heading, rad (``LaserScan.bearings()``).
        range_max: the laser's no-return reading, m.
    """

    static_map: object
    bearings: np.ndarray
    range_max: float

    def predict(self, pose: Pose, loc: Point, size: float) -> dict[str, float] | None:
        from grounding.map.scan_prediction import Shapes, predict_scan

        ranges = predict_scan(self.static_map, pose, self.bearings, self.range_max)  # type: ignore[arg-type]
        disc = Shapes.of(circles=np.array([[loc[0], loc[1], max(size, 0.01)]]))
        with_object = predict_scan(self.static_map, pose, self.bearings, self.range_max, disc)  # type: ignore[arg-type]
        support = np.nonzero(with_object < ranges - 1e-6)[0]
        if not len(support):
            return None
        return {"angle": float(support.mean()), "dist": float(with_object[support].min())}


@dataclass(frozen=True)
class Candidate:
    """A simulated pose and what the robot would perceive there.

    Args:
        pose: the robot's pose, map frame.
        predicted: the object's predicted percepts there (angle, dist).
        checks: the action's preconditions as predicted there.
        slack: the least margin by which the context's constraints hold (in their units, scaled
            by each constraint's percept: degrees / 100, m), larger is safer.
        travel: straight-line distance from the robot now, m.
    """

    pose: Pose
    predicted: dict[str, float]
    checks: tuple[Check, ...]
    slack: float
    travel: float


@dataclass(frozen=True)
class Simulation:
    """The outcome of one pose simulation: how many poses were sampled, those kept, best first."""

    sampled: int
    kept: tuple[Candidate, ...]
    reason: str = ""


def _scale(percept: str) -> float:
    return 100.0 if percept == "angle" else 1.0


def simulate_poses(
    action: Action,
    robot: Pose,
    loc: Point,
    size: float,
    *,
    target: Point | None = None,
    band: float = 0.0,
    predictor: Predictor | None = None,
    fits: Callable[[Pose], bool] | None = None,
    rng: np.random.Generator | int | None = 0,
    samples: int = SAMPLES,
    bias: float = 0.0,
    heading: float | None = None,
) -> Simulation:
    """Find poses from which ``action``'s whole context would hold.

    Args:
        action: the action whose preconditions must all hold.
        robot: the robot's pose now.
        loc: loc(tau), the object's estimated centre, m.
        size: its estimated radius, m.
        target: for ``dir[head]``, where the object must go; its way must point there.
        band: the goal's done band, m (the way must be within ``LINE_DEGREES / 2`` of the
            direction to the goal, or the line within the band).
        predictor: predicts the percepts from a pose (default ``DiscPredictor``).
        fits: whether the robot fits at a pose (free space); None: anywhere.
        rng: a generator or a seed.
        samples: how many poses to sample.
        bias: rad: how far off the heading a push moves the object (seen in earlier pushes;
            the executor no longer passes it, the line precondition being the object's way);
            the pose's heading aims that much the other way.
        heading: rad: the heading of the poses sampled behind the object for a push (default:
            the direction from ``loc`` to ``target``; ``planner.faces.push_heading`` leans it
            towards a face's normal).
    """
    predictor = predictor or DiscPredictor()
    rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    directed = action.description.behaviour is Behaviour.DIR and target is not None
    poses = _sample(rng, robot, loc, size, target if directed else None, samples, bias, heading)
    cosine_floor = 1.0 - (action.description.epsilon_prime or 0.0)
    kept = []
    for pose in poses:
        if fits is not None and not fits(pose):
            continue
        predicted = predictor.predict(pose, loc, size)
        if predicted is None:
            continue
        checks = []
        slack = math.inf
        for c in action.context.constraints:
            value = predicted.get(c.percept)
            if c.percept == "head":
                value = pose.theta
            holds = value is not None and c.holds(value)
            checks.append(Check(str(c), value, holds, c))
            if value is not None:
                slack = min(
                    slack,
                    (c.value - value if c.op == "<=" else value - c.value) / _scale(c.percept),
                )
        if directed:
            moves = (pose.x, pose.y, math.atan2(loc[1] - pose.y, loc[0] - pose.x))
            off, holds = line_holds(moves, loc, target, band, cosine_floor, LINE_DEGREES / 2)  # type: ignore[arg-type]
            checks.append(Check("head(rho) points from loc(tau) to the goal", off, holds))
        if all(c.holds for c in checks):
            travel = math.hypot(pose.x - robot.x, pose.y - robot.y)
            kept.append(Candidate(pose, predicted, tuple(checks), slack, travel))
    # The safest first (coarsely, so nearer poses win among the equally safe), then the nearest.
    kept.sort(key=lambda c: (-round(min(c.slack, 0.05), 2), c.travel))
    reason = "" if kept else (
        f"none of {len(poses)} simulated poses satisfies the whole context ({action.context})"
        + (" with the heading pointing at the goal" if directed else "")
    )  # fmt: skip
    return Simulation(len(poses), tuple(kept), reason)


def _sample(
    rng: np.random.Generator,
    robot: Pose,
    loc: Point,
    size: float,
    target: Point | None,
    n: int,
    bias: float = 0.0,
    push: float | None = None,
) -> list[Pose]:
    """Candidate poses: around the object facing it (any action), and for a push half of them
    behind the object on the line from the goal through it, facing the goal."""
    out: list[Pose] = []
    generic = n if target is None else n // 2
    phi = rng.uniform(-math.pi, math.pi, generic)
    r = size + rng.uniform(0.0, REACH, generic)
    off = rng.uniform(-0.7, 0.7, generic)
    for a, rr, o in zip(phi, r, off, strict=True):
        x, y = loc[0] + rr * math.cos(a), loc[1] + rr * math.sin(a)
        out.append(Pose(x, y, wrap_angle(a + math.pi + o)))
    if target is not None:
        dx, dy = target[0] - loc[0], target[1] - loc[1]
        heading = math.atan2(dy, dx) - bias if push is None else push
        m = n - generic
        back = size + rng.uniform(0.1, 0.5, m)
        side = rng.normal(0.0, 0.03, m)
        turn = rng.normal(0.0, 0.02, m)
        c, s = math.cos(heading), math.sin(heading)
        for b, sd, tn in zip(back, side, turn, strict=True):
            x = loc[0] - b * c - sd * s
            y = loc[1] - b * s + sd * c
            out.append(Pose(x, y, wrap_angle(heading + tn)))
    return out


def best_reachable(
    kept: Sequence[Candidate], reachable: Callable[[Candidate], object | None], tries: int = 8
) -> tuple[Candidate, object] | None:
    """The first of the best ``tries`` candidates that ``reachable`` finds a way to (its result beside)."""
    for candidate in kept[:tries]:
        way = reachable(candidate)
        if way is not None:
            return candidate, way
    return None
