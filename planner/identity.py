"""Identity: the bound object is the goal's, by its shape over several views, before binding,
rebinding and reporting success.

A binder with ``pending`` and ``check`` (``planner.binding.ConceptBinder``) accumulates each
tracker's match costs over its views and binds only with a margin over the next concept; these
helpers give it the views: ``gather`` stands still while trackers in view are in doubt,
``same_shape`` vets a tracker seen where the lost object was (after contact a neighbour may be
there), and ``doubt`` says why the bound object's identity is in doubt before a success is
reported. A binder without them (the nearest-tracker stand-in) is taken at its word.
"""

from __future__ import annotations

from typing import Any, Protocol

from kb.ontology import PerceptGoal
from planner.binding import gather  # noqa: F401  (re-exported)
from planner.situation import Situation


class _Actor(Protocol):
    binder: object
    tick: object

    def step(self) -> Situation: ...


def same_shape(actor: _Actor, goal: PerceptGoal, tracker: int) -> bool:
    """Whether a tracker seen where the object was last may be it by shape: not when its view
    matches another concept better (``no``); a view that cannot be matched yet does not refute it."""
    check = getattr(actor.binder, "check", None)
    if check is None:
        return True
    verdict, _ = check(goal, tracker, actor.tick.percepts)  # type: ignore[attr-defined]
    return verdict != "no"


def split_heirs(percepts: object, tracker: int | None) -> tuple[int, ...]:
    """The trackers born this tick from ``tracker``'s split (it ended this tick with
    ``EndReason.SPLIT``: several snapshots claimed it), or () when it did not split.

    A tracker ends when its readings part (the paper's "no clear successor"): a static face
    never seen before, revealed beside a pushed object, joins the object's readings for a tick
    and then parts from them, and the object goes on under one of the trackers born then."""
    from kb.ontology import EndReason

    t = percepts.t  # type: ignore[attr-defined]
    if tracker is None or not any(
        e.id == tracker and e.end_reason == EndReason.SPLIT
        for e in percepts.ended  # type: ignore[attr-defined]
    ):
        return ()
    return tuple(
        tr.id
        for tr in percepts.trackers  # type: ignore[attr-defined]
        if abs(tr.started - t) < 1e-9
    )


def doubt(actor: _Actor, goal: PerceptGoal, tracker: int | None) -> str:
    """Why the bound object may not be the goal's ('' when its accumulated views say it is): its
    views this confirmation matched with the margin, or not."""
    check = getattr(actor.binder, "check", None)
    if check is None or tracker is None:
        return ""
    verdict, said = check(goal, tracker, actor.tick.percepts)  # type: ignore[attr-defined]
    return (
        "" if verdict == "yes" else f"the bound object's identity is in doubt ({verdict}): {said}"
    )


def reacquire(self: Any, goal: PerceptGoal) -> None:
    """The bound tracker is out of view: wait a moment, then rebind near where it was."""
    from planner.outcome import Outcome, Stop
    from planner.skills.base import LOST
    from planner.skills.search import Search
    from planner.trace import fmt
    from sim.sensors import TICK

    s = self.now()
    lost_at = s.t
    for _ in range(int(LOST / TICK)):
        s = self.step()
        if s.in_view:
            return
    last = self.observer.loc
    found = gather(self, goal)
    searched = None
    if not found:
        searched = Search(goal, last=last).run(self, self.root)
        found = searched.found
    if not found:
        raise Stop(
            Outcome.UNBOUND,
            f"lost sight of tau{s.tracker} at t = {lost_at:.1f} s and found no tracker to rebind to"
            + (f": {searched.why}" if searched is not None else ""),
            searched.step if searched is not None else None,
        )
    old_size, old_loc = self.observer.size, last
    self._bound(goal, found[0])
    self.observer.bind(found[0])
    self.observer.size = old_size  # the same object under a new tracker
    s = self.step()
    self.trace.add(
        "bind",
        f"rebind: tau{found[0]} (tau{s.tracker} was last at {fmt(old_loc)})",
        parent=self.root,
        t_start=s.t,
    )
