"""Going where an action's whole context holds: pose simulation, a reachable pose, then the back-out, standoff and dock skills.

The executor's part for a choice that asks for pose simulation (``planner.backchain``): simulate
poses around the object (``planner.pose_simulation``, percepts predicted with the map's scan
prediction), choose a reachable one (A* over the inflated free space, ``planner.navigate``), and
run the skills that take the robot there (``planner.skills``): back out from the object if
against it (or out of a pocket when no pose is reachable), drive to a standoff behind the pose,
and dock until the context's dist holds.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from kb.ontology import Point
from planner.backchain import Choice, aim_of
from planner.faces import push_heading
from planner.navigate import CLEARANCE, REVERSE_WITHIN, ROBOT_RADIUS, FreeSpace, Path, find_path
from planner.outcome import Outcome, Stop
from planner.pose_simulation import (
    Candidate,
    MapPredictor,
    Predictor,
    best_reachable,
    simulate_poses,
)
from planner.skills import BackOut, Dock, Standoff
from planner.skills.back_out import BACK_OFF, BACK_OFF_SHORT
from planner.skills.base import Actor
from planner.skills.standoff import STAGING_REACH, STANDOFF
from sim.sensors import Pose

ESCAPES = ((STANDOFF, CLEARANCE), (0.15, CLEARANCE), (0.15, 0.0), (0.05, 0.0))
"""(standoff, clearance) tried in turn when no pose is reachable: in a pocket between the object
and the walls, a shorter standoff and a free space grown by the robot's radius alone still fit."""
DETOUR_RINGS = (0.3, 0.45, 0.6)
"""m: how far from the object a detour's point is sought (``detour``)..."""
DETOUR_BEARINGS = 16
"""... at this many bearings on each ring."""
DETOUR_TRIES = 8
"""Detour points, the shortest ways, whose two pushes are simulated: of those where both find
poses, the one where the fewer of them is the most (the most room for both pushes)."""
FACE_LEAN = 0.0
"""deg: how far a push's heading leans from the goal's direction towards the pushed face's
normal (``planner.faces.push_heading``; negative: away from it), within the line
precondition's ``LINE_DEGREES / 2``. Measured on Table 1's push (20 trials, seed 0): 5 deg
towards the face, 72.2 s mean (median 71.9); 5 deg away, 61.6 s (62.0); none, 61.1 s (61.1),
so none: the face and its slant are only traced."""


@dataclass(frozen=True)
class Reach:
    """A simulated pose that can be reached: the path to its standoff, and the free space used."""

    candidate: Candidate
    path: Path
    standoff: float
    clearance: float
    space: FreeSpace


def reach(
    kept: Sequence[Candidate],
    start: Point,
    space_for: Callable[[float], FreeSpace],
    escapes: Sequence[tuple[float, float]] = ESCAPES,
    tries: int = 8,
) -> Reach | None:
    """The first of the best ``tries`` poses whose standoff an A* path reaches from ``start``,
    trying each (standoff, clearance) of ``escapes`` in turn; None when none is reachable.

    Args:
        kept: the simulated poses, best first (``Simulation.kept``).
        start: the robot's position, m.
        space_for: the free space for a clearance (the map's, the object avoided).
        escapes: (standoff behind the pose, clearance), m, the usual first.
        tries: how many of the best poses to try at each.
    """
    spaces: dict[float, FreeSpace] = {}
    for standoff, clearance in escapes:
        space = spaces.get(clearance) or spaces.setdefault(clearance, space_for(clearance))

        def reachable(
            c: Candidate, space: FreeSpace = space, standoff: float = standoff
        ) -> Path | None:
            behind = _behind(c.pose, standoff)
            if not space.is_free((behind.x, behind.y)):
                return None
            return find_path(space, start, (behind.x, behind.y))

        found = best_reachable(kept, reachable, tries)
        if found is not None:
            return Reach(found[0], found[1], standoff, clearance, space)  # type: ignore[arg-type]
    return None


class NoPushPose(Stop):
    """A push's reposition found no pose behind the object, on its line to the target, that
    fits (or none of them can be reached): the goal may still be met by a detour (``detour``)."""


class Repositioner(Actor, Protocol):
    """What repositioning sees of the executor beyond a skill's ``Actor``."""

    loop: Any
    """The closed loop (``grounding.loop.ClosedLoop``): its perception's map."""
    predictor: Predictor | None
    rng: np.random.Generator


def go_to_context(actor: Repositioner, leaf: Choice, parent: int) -> None:
    """Simulate poses for ``leaf``'s action, choose a reachable one and run the skills that take
    the robot there; raises ``Stop`` (unreachable, failed, timed out) when it cannot."""
    action, goal = leaf.action, leaf.goal
    assert action is not None and actor.laws is not None
    s = actor.now()
    if s.loc is None:
        raise Stop(
            Outcome.FAILED, f"loc(tau{s.tracker}) is unknown: no pose can be simulated", parent
        )
    target = goal.target if isinstance(goal.target, tuple) else None
    band = (leaf.aim or aim_of(goal)).band
    grid = actor.loop.perception.grid
    walls = FreeSpace.from_grid(grid)
    avoid = [(s.loc, s.size)]
    fits = fits_at(walls, s.loc, s.size)
    way, slant = (
        push_heading(s.loc, target, s.head, s.faces, math.radians(abs(FACE_LEAN)), FACE_LEAN < 0)
        if target is not None
        else (None, None)
    )
    for attempt in range(2):
        sim = simulate_poses(
            action,
            s.pose,
            s.loc,
            s.size,
            target=target,
            band=band,
            predictor=actor.predictor or map_predictor(actor),
            fits=fits,
            rng=actor.rng,
            heading=way,
        )
        node = actor.trace.add(
            "simulate", f"{sim.sampled} poses simulated, {len(sim.kept)} satisfy '{action.context}'", parent=parent,
            t_start=s.t, data={"sampled": sim.sampled, "kept": len(sim.kept), "loc": [round(v, 4) for v in s.loc], "size": round(s.size, 4),
                  **({"face_slant_deg": round(math.degrees(slant), 1)} if slant is not None else {})},
        )  # fmt: skip
        if not sim.kept:
            raise (NoPushPose if way is not None else Stop)(Outcome.UNREACHABLE, sim.reason, node)
        found = reach(
            sim.kept,
            (s.pose.x, s.pose.y),
            lambda clearance: FreeSpace.from_grid(grid, avoid=avoid, clearance=clearance),
        )
        if found is not None or attempt or not BackOut().run(actor, node).ran:
            break
        s = actor.now()  # backed up out of the pocket: simulate again from here
    if found is None:
        raise (NoPushPose if way is not None else Stop)(
            Outcome.UNREACHABLE,
            f"none of the best {min(8, len(sim.kept))} of {len(sim.kept)} poses where '{action.context}' would hold can be reached through free space"
            f" (standoffs down to {ESCAPES[-1][0]:g} m, clearance down to {ESCAPES[-1][1]:g} m, after backing up)",
            node,
        )
    chosen, path, standoff, space = found.candidate, found.path, found.standoff, found.space
    escape = (
        f" (escape: standoff {standoff:g} m, clearance {found.clearance:g} m)"
        if (standoff, found.clearance) != ESCAPES[0]
        else ""
    )
    actor.trace.add(
        "pose", f"chosen pose ({chosen.pose.x:.2f}, {chosen.pose.y:.2f}, {math.degrees(chosen.pose.theta):.0f} deg): "
        f"predicted angle {chosen.predicted['angle']:.1f}, dist {chosen.predicted['dist']:.2f}", parent=node,
        data={"pose": [round(v, 4) for v in chosen.pose], "predicted": {k: round(v, 4) for k, v in chosen.predicted.items()},
              "checks": [[c.what, c.value, c.holds] for c in chosen.checks]},
    )  # fmt: skip
    actor.trace.add("path", f"A* path of {len(path.waypoints)} waypoints, {path.length:.2f} m, to {standoff:g} m behind it{escape}", parent=node,
                    data={"waypoints": [[round(x, 3), round(y, 3)] for x, y in path.waypoints],
                          "standoff": standoff, "clearance": found.clearance})  # fmt: skip
    end = path.waypoints[-1]
    if way is not None:
        # A push's staging point on its line back through loc(tau) itself (the sampled
        # pose may lie a few centimetres off it), reached nearer than usual.
        back = math.dist((chosen.pose.x, chosen.pose.y), s.loc) + standoff
        on_line = (s.loc[0] - back * math.cos(way), s.loc[1] - back * math.sin(way))
        if space.is_free(on_line) and walls.line_free(on_line, (chosen.pose.x, chosen.pose.y)):
            end = on_line
    clear = ROBOT_RADIUS + 0.5 * s.size
    direct = _direct((s.pose.x, s.pose.y), end, s.loc, clear, walls)
    BackOut(until=BACK_OFF_SHORT if direct else BACK_OFF).run(actor, node)
    s = actor.now()
    start = (s.pose.x, s.pose.y)
    if direct and _direct(start, end, s.loc, clear, walls):
        # A short correction (the object drifted off the line): straight there, backwards
        # when it lies behind, not around the object's inflated circle.
        waypoints: Sequence[Point] = (start, end)
        actor.trace.add("path", f"direct: {math.dist(start, end):.2f} m straight to the standoff", parent=node,
                        data={"waypoints": [[round(x, 3), round(y, 3)] for x, y in waypoints]})  # fmt: skip
    else:
        found_path = find_path(space, start, end)
        waypoints = found_path.waypoints if found_path is not None else path.waypoints
    heading = chosen.pose.theta if way is None else way
    went = Standoff(waypoints, heading, None if way is None else STAGING_REACH).run(actor, node)
    if went.end != "done":
        late = actor.now().t - actor.t0 > actor.budget.seconds
        raise Stop(Outcome.TIMED_OUT if late else Outcome.UNREACHABLE, went.why, went.step)
    Dock(action, standoff, way).run(actor, node)


def fits_at(walls: FreeSpace, loc: Point, size: float) -> Callable[[Pose], bool]:
    """Whether the robot fits at a pose: free space of the map, and not inside the object of
    radius ``size`` at ``loc`` (its centre at least the robot's radius and half the object's away)."""

    def fits(pose: Pose) -> bool:
        return (
            walls.is_free((pose.x, pose.y))
            and math.dist((pose.x, pose.y), loc) >= ROBOT_RADIUS + 0.5 * size
        )

    return fits


def detour(actor: Repositioner, leaf: Choice) -> Point | None:
    """Where to push the object first when no pose behind it fits for its push to the target
    (``NoPushPose``): the point C of the shortest way loc -> C -> target, C on rings of
    ``DETOUR_RINGS`` round the object, such that the object fits at C and its straight way on
    from C is clear (the map grown by its radius and ``CLEARANCE``), and pose simulation finds
    poses where ``leaf``'s whole context holds for both pushes (the second with the object at
    C). Of the ``DETOUR_TRIES`` shortest such ways, the one whose push with the fewer poses
    has the most; None when there is no such C."""
    from planner.route import MIN_RADIUS

    action, goal = leaf.action, leaf.goal
    assert action is not None
    s = actor.now()
    if s.loc is None or not isinstance(goal.target, tuple):
        return None
    loc, target, size = s.loc, goal.target, s.size
    grid = actor.loop.perception.grid
    walls = FreeSpace.from_grid(grid)
    way_space = FreeSpace.from_grid(grid, robot_radius=max(size, MIN_RADIUS), clearance=CLEARANCE)
    points = []
    for r in DETOUR_RINGS:
        for k in range(DETOUR_BEARINGS):
            a = 2.0 * math.pi * k / DETOUR_BEARINGS
            c = (loc[0] + r * math.cos(a), loc[1] + r * math.sin(a))
            if way_space.is_free(c) and way_space.line_free(c, target):
                points.append((r + math.dist(c, target), c))
    points.sort()
    band = (leaf.aim or aim_of(goal)).band
    predictor = actor.predictor or map_predictor(actor)
    best, best_key = None, None
    for length, c in points[:DETOUR_TRIES]:
        first = simulate_poses(
            action, s.pose, loc, size, target=c, band=0.0, predictor=predictor,
            fits=fits_at(walls, loc, size), rng=actor.rng,
            heading=math.atan2(c[1] - loc[1], c[0] - loc[0]),
        )  # fmt: skip
        if not first.kept:
            continue
        then = simulate_poses(
            action, first.kept[0].pose, c, size, target=target, band=band, predictor=predictor,
            fits=fits_at(walls, c, size), rng=actor.rng,
            heading=math.atan2(target[1] - c[1], target[0] - c[0]),
        )  # fmt: skip
        if then.kept:  # the most room for both pushes first, then the shorter way
            key = (-min(len(first.kept), len(then.kept)), length)
            if best_key is None or key < best_key:
                best, best_key = c, key
    return best


def map_predictor(actor: Repositioner) -> MapPredictor:
    """Pose simulation's percepts predicted from the map with the last scan's bearings."""
    scan = actor.tick.frame.scan
    return MapPredictor(actor.loop.perception.grid, scan.bearings(), float(scan.range_max))


def _direct(a: Point, b: Point, loc: Point, clear: float, walls: FreeSpace) -> bool:
    """Whether the robot may go straight from ``a`` to ``b``: near (``REVERSE_WITHIN``), the
    segment never nearer the object's centre than ``clear`` and clear of the walls."""
    if math.dist(a, b) > REVERSE_WITHIN:
        return False
    ab = (b[0] - a[0], b[1] - a[1])
    n = ab[0] ** 2 + ab[1] ** 2
    t = (
        0.0
        if n == 0.0
        else max(0.0, min(1.0, ((loc[0] - a[0]) * ab[0] + (loc[1] - a[1]) * ab[1]) / n))
    )
    nearest = (a[0] + t * ab[0], a[1] + t * ab[1])
    return math.dist(nearest, loc) >= clear and walls.is_free(b) and walls.line_free(a, b)


def _behind(pose: Pose, distance: float) -> Pose:
    return pose.compose(Pose(-distance, 0.0, 0.0))
