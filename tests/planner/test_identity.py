"""Identity across a tracker's split: the part born where the bound object was is the object."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from kb.ontology import EndReason, Percept, PerceptGoal, Snapshot, Tracker
from planner.ablation import ENV
from planner.binding import ConceptBinder
from planner.execute import Executor
from planner.identity import split_heirs
from planner.situation import Observer


@dataclass
class _Percepts:
    t: float
    snapshots: tuple[Snapshot, ...]
    trackers: tuple[Tracker, ...]
    ended: tuple[Tracker, ...] = ()
    percepts: tuple[Percept, ...] = ()
    pose: tuple[float, float, float] = (3.86, 3.03, 0.0)

    def of(self, tracker):
        return {p.name: p.value for p in self.percepts if p.subject == tracker}


def _snap(t, tracker, centre, radius=0.14):
    return Snapshot(t=t, support=(10, 11, 12), center=centre, radius=radius, tracker=tracker)


def _split(t=67.8, how=EndReason.SPLIT):
    """Tracker 1 (the bound bin) ended this tick; 3 (a pillar's corner, 0.48 m off) and 4 (the
    bin, 0.12 m off) were born from it."""
    return _Percepts(
        t,
        (_snap(t, 3, (3.76, 2.53)), _snap(t, 4, (4.05, 2.95))),
        (Tracker(2, 1.0), Tracker(3, t), Tracker(4, t)),
        (Tracker(1, 5.0, t - 0.1, how),),
    )


def test_the_heirs_of_a_split_are_the_trackers_born_that_tick():
    assert split_heirs(_split(), 1) == (3, 4)
    assert split_heirs(_split(), 2) == ()  # it did not end
    assert split_heirs(_split(how=EndReason.NO_SUCCESSOR), 1) == ()
    assert split_heirs(_split(), None) == ()


@dataclass
class _Binder:
    """A binder whose shape check refutes every tracker (a view from contact range)."""

    inherited: list[tuple[int, int]] = field(default_factory=list)

    def check(self, goal, tracker, percepts):
        return "no", f"tau{tracker}: another concept matches better"

    def inherit(self, old, new):
        self.inherited.append((old, new))


def _executor(percepts):
    ex = object.__new__(Executor)
    ex.binder = _Binder()
    ex.observer = Observer(1)
    ex.observer.loc, ex.observer.size = (3.93, 2.98), 0.2
    ex.goal = PerceptGoal("recycle-bin", "label", "loc", "within", (4.7, 2.5), 0.25)
    ex.tick = type("Tick", (), {"percepts": percepts})()
    ex._bound = lambda goal, tracker: None
    return ex


def test_a_split_bound_tracker_is_rebound_to_its_heir_nearest_the_object(monkeypatch):
    monkeypatch.delenv(ENV, raising=False)
    percepts = _split()
    ex = _executor(percepts)
    s = ex._rebind_near(ex.tick, ex.observer.observe(percepts, percepts.snapshots))
    assert s.tracker == 4 and ex.binder.inherited == [(1, 4)]
    # A tracker that did not split is rebound only to a part its shape vets (none here).
    lost = _split(how=EndReason.NO_SUCCESSOR)
    ex = _executor(lost)
    assert ex._rebind_near(ex.tick, ex.observer.observe(lost, lost.snapshots)).tracker == 1
    # Switched off, the heir is vetted by shape as any other tracker.
    monkeypatch.setenv(ENV, "split-heir")
    ex = _executor(percepts)
    assert ex._rebind_near(ex.tick, ex.observer.observe(percepts, percepts.snapshots)).tracker == 1


def test_an_heir_takes_over_the_views_seen_before_the_split():
    binder = ConceptBinder(shapes={}, labels={})
    binder.history[1] = {8: [1e-5, 2e-5]}
    binder.lines[1] = [0.5]
    binder.seen_at[1] = (3.9, 2.9)
    binder.rivals[8] = {1, 6}
    binder.inherit(1, 4)
    assert binder.history == {4: {8: [1e-5, 2e-5]}} and binder.lines == {4: [0.5]}
    assert binder.seen_at == {4: (3.9, 2.9)} and binder.rivals[8] == {4, 6}
    assert binder.accumulated(4) == ({8: pytest.approx(1.5e-5)}, 2)
