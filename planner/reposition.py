"""Going where an action's whole context holds: pose simulation, an A* path, navigation, docking.

The executor's part for a choice that asks for pose simulation (``planner.backchain``): simulate
poses around the object (``planner.pose_simulation``, percepts predicted with the map's scan
prediction), choose a reachable one (A* over the inflated free space, ``planner.navigate``), back
away from the object if against it, follow the path to a standoff behind the pose with the turn
and drive laws, and dock: drive forward, the object straight ahead, until the context's dist holds.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from kb.ontology import Action, Point
from planner.backchain import Choice, aim_of
from planner.faces import push_heading
from planner.navigate import (
    CLEARANCE,
    REVERSE_WITHIN,
    ROBOT_RADIUS,
    FreeSpace,
    Path,
    PathFollower,
    _s,
    find_path,
)
from planner.outcome import Outcome, Stop
from planner.pose_simulation import Candidate, MapPredictor, best_reachable, simulate_poses
from planner.situation import Situation, centring_error
from sim.sensors import MotorCommand, Pose

STANDOFF = 0.3
"""m behind a simulated pose that navigation goes to; the robot docks from there."""
ESCAPES = ((STANDOFF, CLEARANCE), (0.15, CLEARANCE), (0.15, 0.0), (0.05, 0.0))
"""(standoff, clearance) tried in turn when no pose is reachable: in a pocket between the object
and the walls, a shorter standoff and a free space grown by the robot's radius alone still fit."""
ARRIVE = 0.05
"""m: the standoff is a staging point (the robot docks from it): Eq 21 scales the drive into it
over this, not over the drive action's epsilon (at 0.2 m/s a tick's latency is 0.02 m)."""
BACK_OFF = 0.35
"""m of dist the robot backs away to before navigating around the object."""
BACK_OFF_SHORT = 0.25
"""m of dist it backs away to before a short, straight correction (turning in place, a disc
sweeps nothing; this only frees the bumper)."""
STAGING_REACH = 0.02
"""m: a push's staging point is reached this near (the usual 4 cm, across the line, would
leave the push a few degrees off it)."""
FACE_LEAN = 0.0
"""deg: how far a push's heading leans from the goal's direction towards the pushed face's
normal (``planner.faces.push_heading``; negative: away from it), within the line
precondition's ``LINE_DEGREES / 2``. Measured on Table 1's push (20 trials, seed 0): 5 deg
towards the face, 72.2 s mean (median 71.9); 5 deg away, 61.6 s (62.0); none, 61.1 s (61.1),
so none: the face and its slant are only traced."""
TURN_ARRIVE = 0.05
"""rad: Eq 21's epsilon on the final turn at a push's staging point (docking steers onto the
line from there, so the turn need not creep into its band at the turn action's 12 degrees)."""
DOCK_LOOKAHEAD = 0.2
"""m: docking for a push steers back onto the goal's line over about this distance."""
DOCK_STEER = math.radians(30.0)
"""rad: the most docking turns off the line's direction to regain it."""
BACK_UP = 1.0
"""s of the backward law when no pose is reachable even so; then the poses are simulated again."""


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


class Repositioning:
    """The executor's moves to a simulated pose (a mixin of ``planner.execute.Executor``)."""

    # --- pose simulation and navigation -----------------------------------------------------

    def _simulate_and_go(self, leaf: Choice, parent: int) -> None:
        action, goal = leaf.action, leaf.goal
        assert action is not None and self.laws is not None
        s = self._now()
        if s.loc is None:
            raise Stop(
                Outcome.FAILED, f"loc(tau{s.tracker}) is unknown: no pose can be simulated", parent
            )
        target = goal.target if isinstance(goal.target, tuple) else None
        band = (leaf.aim or aim_of(goal)).band
        grid = self.loop.perception.grid
        walls = FreeSpace.from_grid(grid)
        avoid = [(s.loc, s.size)]

        def fits(pose: Pose) -> bool:
            return (
                walls.is_free((pose.x, pose.y))
                and math.dist((pose.x, pose.y), s.loc) >= ROBOT_RADIUS + 0.5 * s.size
            )

        way, slant = (
            push_heading(
                s.loc, target, s.head, s.faces, math.radians(abs(FACE_LEAN)), FACE_LEAN < 0
            )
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
                predictor=self.predictor or self._map_predictor(),
                fits=fits,
                rng=self.rng,
                heading=way,
            )
            node = self.trace.add(
                "simulate", f"{sim.sampled} poses simulated, {len(sim.kept)} satisfy '{action.context}'", parent=parent,
                t_start=s.t, data={"sampled": sim.sampled, "kept": len(sim.kept), "loc": [round(v, 4) for v in s.loc], "size": round(s.size, 4),
                      **({"face_slant_deg": round(math.degrees(slant), 1)} if slant is not None else {})},
            )  # fmt: skip
            if not sim.kept:
                raise Stop(Outcome.UNREACHABLE, sim.reason, node)
            found = reach(
                sim.kept,
                (s.pose.x, s.pose.y),
                lambda clearance: FreeSpace.from_grid(grid, avoid=avoid, clearance=clearance),
            )
            if found is not None or attempt or not self._back_up(s, node):
                break
            s = self._now()  # backed up out of the pocket: simulate again from here
        if found is None:
            raise Stop(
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
        self.trace.add(
            "pose", f"chosen pose ({chosen.pose.x:.2f}, {chosen.pose.y:.2f}, {math.degrees(chosen.pose.theta):.0f} deg): "
            f"predicted angle {chosen.predicted['angle']:.1f}, dist {chosen.predicted['dist']:.2f}", parent=node,
            data={"pose": [round(v, 4) for v in chosen.pose], "predicted": {k: round(v, 4) for k, v in chosen.predicted.items()},
                  "checks": [[c.what, c.value, c.holds] for c in chosen.checks]},
        )  # fmt: skip
        self.trace.add("path", f"A* path of {len(path.waypoints)} waypoints, {path.length:.2f} m, to {standoff:g} m behind it{escape}", parent=node,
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
        self._back_off(s, node, BACK_OFF_SHORT if direct else BACK_OFF)
        s = self._now()
        start = (s.pose.x, s.pose.y)
        if direct and _direct(start, end, s.loc, clear, walls):
            # A short correction (the object drifted off the line): straight there, backwards
            # when it lies behind, not around the object's inflated circle.
            waypoints: Sequence[Point] = (start, end)
            self.trace.add("path", f"direct: {math.dist(start, end):.2f} m straight to the standoff", parent=node,
                           data={"waypoints": [[round(x, 3), round(y, 3)] for x, y in waypoints]})  # fmt: skip
        else:
            found_path = find_path(space, start, end)
            waypoints = found_path.waypoints if found_path is not None else path.waypoints
        heading = chosen.pose.theta if way is None else way
        self._navigate(waypoints, heading, node, reach=None if way is None else STAGING_REACH)
        self._dock(action, chosen, target, band, node, standoff, way)

    def _map_predictor(self) -> MapPredictor:
        scan = self.tick.frame.scan  # type: ignore[union-attr]
        return MapPredictor(self.loop.perception.grid, scan.bearings(), float(scan.range_max))

    def _back_off(self, s: Situation, parent: int, until: float = 0.35) -> None:
        """Against the object, back away before turning (turning would drag it along), until
        dist reads ``until``."""
        dist = s.percepts.get("dist")
        if dist is None or dist >= until - 0.02 or self.laws is None or self.laws.back >= 0.0:
            return
        start = s.t
        step = self.trace.add("segment", "back away from the object", parent=parent, t_start=s.t)
        while (s.percepts.get("dist", 1.0) < until) and s.t - start < 3.0:
            s = self.step(MotorCommand(self.laws.back, 0.0))
        self.trace.update(step, t_end=s.t, after=self._percepts(s))

    def _navigate(
        self, waypoints: Sequence[Point], heading: float, parent: int, reach: float | None = None
    ) -> None:
        assert self.laws is not None
        s = self._now()
        follower = PathFollower(waypoints, heading, self.laws, arrive=ARRIVE)
        if reach is not None:
            follower.reach = reach
            follower.turn_arrive = TURN_ARRIVE
        start = s.t
        before = self._percepts(s)
        step = self.trace.add(
            "segment", "navigate with the turn and drive laws", parent=parent, t_start=s.t
        )
        while not follower.done and s.t - start < self.budget.segment:
            if s.t - self.t0 > self.budget.seconds:
                break
            s = self.step(follower.command(s.pose))
        self.trace.update(
            step,
            t_end=s.t,
            end="done" if follower.done else "timeout",
            before=before,
            after=self._percepts(s),
        )
        if not follower.done:
            raise Stop(Outcome.TIMED_OUT if s.t - self.t0 > self.budget.seconds else Outcome.UNREACHABLE,
                        f"navigation to ({waypoints[-1][0]:.2f}, {waypoints[-1][1]:.2f}) did not arrive in {s.t - start:.0f} s", step)  # fmt: skip

    def _back_up(self, s: Situation, parent: int) -> bool:
        """No simulated pose is reachable from here (a pocket between the object and the walls):
        drive backwards with the learned ``dist up`` law for ``BACK_UP`` s; False without one."""
        if self.laws is None or self.laws.back >= 0.0:
            return False
        start = s.t
        step = self.trace.add(
            "segment", "back up with 'dist up': no simulated pose is reachable from here",
            parent=parent, t_start=s.t, data={"before": self._percepts(s)},
        )  # fmt: skip
        while s.t - start < BACK_UP:
            s = self.step(MotorCommand(self.laws.back, 0.0))
        self.trace.update(step, t_end=s.t, after=self._percepts(s))
        return True

    def _dock(
        self,
        action: Action,
        chosen: Candidate,
        target: Point | None,
        band: float,
        parent: int,
        standoff: float = STANDOFF,
        way: float | None = None,
    ) -> None:
        """Drive forward from the standoff, keeping the object straight ahead (angle 90), until the
        context's bounds on dist hold; the planner then checks the whole context again."""
        assert self.laws is not None
        s = self._now()
        start, origin = s.t, (s.pose.x, s.pose.y)
        before = self._percepts(s)
        step = self.trace.add(
            "segment", "dock: drive until the context's dist holds", parent=parent, t_start=s.t
        )
        dist_bounds = [c for c in action.context.constraints if c.percept == "dist"]
        end = "timeout"
        while s.t - start < 10.0:
            dist = s.percepts.get("dist")
            if dist is not None and all(c.holds(dist) for c in dist_bounds):
                end = "holds"
                break
            if math.dist(origin, (s.pose.x, s.pose.y)) > standoff + 0.25:
                end = "too far"
                break
            error = dock_error(s, way)
            turn = (
                math.copysign(self.laws.turn * _s(error, self.laws.turn_epsilon), error)
                if abs(error) > 0.02
                else 0.0
            )
            goal_dist = min((c.value for c in dist_bounds if c.op == "<="), default=0.2)
            drive = self.laws.drive * _s(
                max((dist if dist is not None else STANDOFF) - goal_dist + 0.03, 0.0),
                self.laws.drive_epsilon,
            )
            s = self.step(MotorCommand(drive, turn))
        self.trace.update(
            step,
            summary=f"dock: drive until the context's dist holds: {end}",
            t_end=s.t,
            end=end,
            before=before,
            after=self._percepts(s),
        )


def dock_error(s: Situation, way: float | None) -> float:
    """rad: the heading error docking steers by (positive: turn left).

    For a push (``way``: the push's heading, rad) the robot follows the line along it through
    loc(tau), so that it meets the object on that line, heading along it: a
    Stanley law, the line's direction less atan(lateral offset / ``DOCK_LOOKAHEAD``). Arriving at
    the standoff within the follower's few centimetres would otherwise leave the push a few
    degrees off the line, which misses the goal by far * sin of that. Otherwise (and when loc(tau)
    is not known): the object's centre straight ahead (``centring_error``)."""
    if way is None or s.loc is None or not s.in_view:
        return centring_error(s) or 0.0
    offset = -(s.pose.x - s.loc[0]) * math.sin(way) + (s.pose.y - s.loc[1]) * math.cos(way)
    wanted = way - max(-DOCK_STEER, min(DOCK_STEER, math.atan2(offset, DOCK_LOOKAHEAD)))
    return math.remainder(wanted - s.pose.theta, 2 * math.pi)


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
