"""Search: look around in place, then go where the object may be (where it was last seen, the map's frontiers) and look again, until it is found or the room is covered.

A look is a turn in place with the learned turn law, at most a full turn, ended as soon as a
tracker that can be the goal's subject (the binder's candidates) is in view. When the first look
finds nothing, the places to look from are, in turn: where the object was last seen (the
observer's loc(tau), and the perception's trackers gone out of view, nearest first), then the
map's frontiers (``planner.navigate.frontiers``: seen free floor beside floor never observed,
largest first), then round where it was last seen (``ROUND``), each reached by A* over the free space (``planner.navigate.find_path``) and
driven with the path follower, the candidates checked at every tick on the way; at each the robot
looks around again. The room is covered when no frontier of that size is left and every place
has been looked from (or cannot be reached). The trace step (``look``) lists where it looked
(``looked``: x, y and why) and how it ended (``found``, ``covered`` or ``bound``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

from kb.ontology import PerceptGoal, Point
from planner.ablation import off
from planner.navigate import FreeSpace, PathFollower, find_path, frontiers
from planner.skills.base import Actor, Segment, begin
from sim.sensors import TICK, MotorCommand

VISITED = 0.6
"""m: a place this near one already looked from is not looked from again."""
PLACES = 12
"""The most places a search goes to before it calls the room covered."""
LEG = 30.0
"""s: the longest the drive to one place may take."""
LOOK_AGAIN = 1.0
"""m from a tracker in doubt to the place it is looked at from again..."""
OBJECT_CLEAR = 0.3
"""m kept between that place and any object seen (beyond the robot's radius)."""
SIDE = math.radians(60.0)
"""... that far round it from the line of sight it was seen along (another face in view)."""
AGAIN = "another view of"
"""How the trace names a place chosen to look at a tracker in doubt from another side. There
the robot stands facing it while its new views come in (``planner.binding.gather``) rather than
turning a full look round: the room round it was looked at already."""
ROUND = (1, -1, 2, -2, 3)
"""Where the object was last seen is looked at from round it, these many ``SIDE``s from the
robot's side, ``LOOK_AGAIN`` away, when nothing else is left to look from."""


@dataclass(frozen=True)
class Search:
    """Looks for the goal's subject: a look around, then the places it may be (module doc).

    Args:
        goal: the goal whose subject is looked for.
        last: where the object was last seen (m), looked at first; None when never seen.
        explore: go to other places when the look around finds nothing (False: look only).
    """

    goal: PerceptGoal
    last: Point | None = None
    explore: bool = True
    name: ClassVar[str] = "search"

    def run(self, actor: Actor, parent: int) -> Segment:
        """Traced as a ``look`` step; ``found`` is the candidates when it ends ``found``."""
        s = actor.now()
        assert actor.laws is not None
        step = begin(
            actor, self.name, "look around for the object, then where it may be", parent, s.t,
            kind="look",
        )  # fmt: skip
        looked: list[dict[str, Any]] = []
        unsure = getattr(actor.binder, "unsure", None)
        # A tracker in view in doubt is looked at from elsewhere first; else look around here.
        found = (
            ()
            if unsure and unsure(self.goal)
            else self._look(actor, looked, "here, turning in place")
        )
        skipped: list[Point] = []
        again: set[int] = set()
        while not found and self.explore and len(looked) <= PLACES and self._time_left(actor):
            before = len(again)
            place = self._next_place(actor, looked, skipped, again)
            if place is None:
                break
            facing = len(again) > before  # a tracker in doubt, looked at from another side
            (x, y), heading, why = place
            found = self._go(actor, (x, y), heading)
            if found:
                looked.append(
                    {"x": round(x, 2), "y": round(y, 2), "why": why + " (found on the way)"}
                )
                break
            if not found and math.dist((actor.now().pose.x, actor.now().pose.y), (x, y)) > VISITED:
                skipped.append((x, y))
                continue
            if facing and not off("dwell"):
                # Facing the tracker in doubt from its other side: its new views decide it;
                # the rest of the room was looked round already.
                looked.append({"x": round(x, 2), "y": round(y, 2), "why": why})
                found = self._found(actor)
            else:
                found = self._look(actor, looked, why)
        s = actor.now()
        covered = not found and self._time_left(actor) and len(looked) <= PLACES
        end = "found" if found else "not found"
        where = "; ".join(f"({p['x']:.2f}, {p['y']:.2f}) {p['why']}" for p in looked)
        actor.trace.update(
            step,
            summary=f"looked for the object at {len(looked)} place(s): {end}" + (", the room covered" if covered else ""),
            t_end=s.t, found=list(found), looked=looked, covered=covered,
            unreachable=[[round(x, 2), round(y, 2)] for x, y in skipped],
        )  # fmt: skip
        why = (
            ""
            if found
            else f"looked at {len(looked)} place(s) ({where})"
            + (", the room covered" if covered else ", the time bound reached")
        )
        return Segment(self.name, end, step, why, found=tuple(found))

    # --- the parts ----------------------------------------------------------------------

    def _time_left(self, actor: Actor) -> bool:
        return actor.now().t - actor.t0 < actor.budget.seconds

    def _found(self, actor: Actor) -> tuple[int, ...]:
        from planner.binding import gather

        return gather(actor, self.goal)

    def _look(self, actor: Actor, looked: list[dict[str, Any]], why: str) -> tuple[int, ...]:
        """Turn in place at most a full turn (and ``Budget.look``), until a candidate is in view."""
        s = actor.now()
        looked.append({"x": round(s.pose.x, 2), "y": round(s.pose.y, 2), "why": why})
        found = self._found(actor)
        start, turned = s.t, 0.0
        laws = actor.laws
        assert laws is not None
        while not found and turned < 2 * math.pi + 0.3 and s.t - start < actor.budget.look:
            if not self._time_left(actor):
                break
            s = actor.step(MotorCommand(0.0, laws.turn))
            turned += laws.turn * TICK
            found = self._found(actor)
        return found

    def _go(self, actor: Actor, xy: Point, heading: float) -> tuple[int, ...]:
        """Drive the A* path to ``xy``, ending facing ``heading``; the candidates found on the way."""
        s = actor.now()
        grid = actor.loop.perception.grid  # type: ignore[attr-defined]
        # Round every object seen (the map holds only what never moved): driving through a
        # bucket to look at a can pushes both.
        avoid = [(at, OBJECT_CLEAR) for at in _objects_seen(actor)]
        path = find_path(FreeSpace.from_grid(grid, avoid=avoid), (s.pose.x, s.pose.y), xy)
        if path is None:
            return ()
        laws = actor.laws
        assert laws is not None
        follower = PathFollower(path.waypoints, heading, laws)
        start = s.t
        while not follower.done and s.t - start < LEG and self._time_left(actor):
            s = actor.step(follower.command(s.pose))
            found = self._found(actor)
            if found:
                return found
        return ()

    def _next_place(
        self,
        actor: Actor,
        looked: list[dict[str, Any]],
        skipped: list[Point],
        again: set[int] | None = None,
    ) -> tuple[Point, float, str] | None:
        """The next place to look from (module doc), None when the room is covered.

        ``again`` holds the trackers in doubt already looked at from another side (added to
        here): every tracker in doubt gets a second viewpoint before any gets a third."""
        again = set() if again is None else again
        s = actor.now()
        here = (s.pose.x, s.pose.y)
        done = [(p["x"], p["y"]) for p in looked] + skipped

        def fresh(xy: Point) -> bool:
            return all(math.dist(xy, d) > VISITED for d in done)

        unsure = getattr(actor.binder, "unsure", None)
        doubtful = unsure(self.goal) if unsure else []
        if doubtful:  # the viewpoint clear of every object seen, not beside a neighbour
            clear = FreeSpace.from_grid(
                actor.loop.perception.grid,  # type: ignore[attr-defined]
                avoid=[(xy, OBJECT_CLEAR) for xy in _objects_seen(actor)],
            )
        if not off("breadth-first"):  # (a stable sort: the most like the concept first still)
            doubtful = sorted(doubtful, key=lambda d: d[0] in again)
        for tracker, xy in doubtful:
            # Another viewpoint of a tracker that may be it: beside the line of sight, LOOK_AGAIN away.
            away = math.atan2(here[1] - xy[1], here[0] - xy[0])
            for turn in (SIDE, -SIDE):
                at = (
                    xy[0] + LOOK_AGAIN * math.cos(away + turn),
                    xy[1] + LOOK_AGAIN * math.sin(away + turn),
                )
                if fresh(at) and clear.is_free(at):
                    actor.binder.forget(tracker)  # type: ignore[attr-defined]
                    again.add(tracker)
                    return (
                        at,
                        math.atan2(xy[1] - at[1], xy[0] - at[0]),
                        f"{AGAIN} tau{tracker}, in doubt",
                    )
        seen: list[tuple[float, Point, str]] = []
        if self.last is not None:
            seen.append((0.0, self.last, "where the object was last seen"))
        perception = actor.loop.perception  # type: ignore[attr-defined]
        for snapshot, _size in perception.trackers.out_of_view_snapshots():
            seen.append((math.dist(here, snapshot.center), snapshot.center,
                         f"where tau{snapshot.tracker} was last seen"))  # fmt: skip
        for _, xy, why in sorted(seen, key=lambda p: p[0]):
            # Look from a little short of it, facing it: the object itself fills the spot.
            d = math.dist(here, xy)
            back = min(d, 0.8)
            at = (xy[0] - back * (xy[0] - here[0]) / max(d, 1e-9),
                  xy[1] - back * (xy[1] - here[1]) / max(d, 1e-9))  # fmt: skip
            if fresh(at):
                return at, math.atan2(xy[1] - at[1], xy[0] - at[0]), why
        space = FreeSpace.from_grid(perception.grid)
        for frontier in frontiers(perception.grid):
            cell = space.snap(frontier.centre, within=1.0)
            if cell is None:
                continue
            at = space.centre(cell)
            if fresh(at):
                return at, frontier.towards, f"a frontier of {frontier.cells} cells"
        if self.last is not None and not off("look-round"):
            # Lost beside the robot (against a pillar, behind what it was pushed into): the
            # place it was last seen is looked at from its other sides before the room counts
            # as covered.
            clear = FreeSpace.from_grid(
                perception.grid, avoid=[(xy, OBJECT_CLEAR) for xy in _objects_seen(actor)]
            )
            last = self.last
            away = math.atan2(here[1] - last[1], here[0] - last[0])
            for k in ROUND:
                at = (
                    last[0] + LOOK_AGAIN * math.cos(away + k * SIDE),
                    last[1] + LOOK_AGAIN * math.sin(away + k * SIDE),
                )
                if fresh(at) and clear.is_free(at):
                    return (
                        at,
                        math.atan2(last[1] - at[1], last[0] - at[0]),
                        "round where the object was last seen",
                    )
        return None


def _objects_seen(actor: Actor) -> list[Point]:
    """Where the objects seen are (m): the binder's record of every tracker it matched or saw
    partly hidden, and this tick's snapshots."""
    binder = actor.binder
    seen = [*getattr(binder, "seen_at", {}).values(), *getattr(binder, "hidden", {}).values()]
    tick = getattr(actor, "tick", None)
    if tick is not None:
        seen += [
            (float(snap.center[0]), float(snap.center[1]))
            for snap in getattr(tick.percepts, "snapshots", ())
        ]
    return seen
