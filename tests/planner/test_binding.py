"""Binding by concept membership: a goal's label -> the tracker whose view matches the labelled shape, checked against the truth."""

from __future__ import annotations

import math
from functools import cache

import pytest

from grounding.shapes.shape import ShapeModel, consistent_shape
from kb.ontology import PerceptGoal
from ontogeny.experiments.synthetic_views import circle_views
from ontogeny.planning import run_goal
from planner import Budget, ConceptBinder, NearestInView
from planner.binding import centred
from sim.scenario import Scenario, scenario_from_dict
from sim.sensors import Pose

BIN = (1.4, 3.2)
CRATE = (3.9, 2.7)
FACE = PerceptGoal("recycle-bin", "label", "angle", "within", 90.0, 10.0)


@cache
def bin_shape() -> ShapeModel:
    """The recycle bin's prototype: a consistent shape of 20 views around it (cast, with pose noise)."""
    views = circle_views("recycle-bin", Pose(0.0, 0.0, 0.4), pose_noise=(0.005, 0.005), rng=3)
    return centred(consistent_shape(views))


def scene(objects: dict[str, tuple[str, tuple[float, float], float]]) -> Scenario:
    """The push room (Figure 7's start) with objects placed at t = 3 s."""
    data = {
        "description": "binding test",
        "room": {"width": 6.0, "height": 4.0},
        "robot": {"x": 3.5, "y": 1.2, "theta": math.pi / 2},
        "objects": [
            {"name": name, "kind": kind, "x": xy[0], "y": xy[1], "theta": th, "present": False}
            for name, (kind, xy, th) in objects.items()
        ],
        "events": [{"t": 3.0, "action": "place", "object": name} for name in objects],
    }
    return scenario_from_dict(data, "<binding test>", name="binding-test")


def binder() -> ConceptBinder:
    return ConceptBinder({4: bin_shape()}, {"recycle-bin": 4})


def test_the_bin_is_bound_not_the_nearer_crate_beside_it():
    both = scene({"recycle-bin": ("recycle-bin", BIN, 2.0), "crate": ("crate", CRATE, 0.3)})
    b = binder()
    run = run_goal(
        "face recycle-bin", scenario=both, seed=0, actions="paper", goals=[FACE], binder=b,
        budget=Budget(seconds=30.0),
    )  # fmt: skip
    result = run.last
    assert str(result.outcome) == "succeeded", result.reason
    # The robot faces the bin's true centre, not the crate's (truth: the simulator's poses).
    robot = Pose(*run.truth["robot_pose"])
    for name, xy, near in (("bin", BIN, True), ("crate", CRATE, False)):
        seen = robot.relative(Pose(*xy, 0.0))
        off = abs(math.degrees(math.atan2(seen.y, seen.x)))
        assert (off < 10.0) is near, (name, off)
    assert run.truth["object"] == "recycle-bin"
    # loc(tau) is Eq 14's (ObjectPoses followed the bound tracker): within 3 cm of the truth.
    assert math.dist(result.situation.loc, run.truth["object_xy"]) < 0.03
    bind = next(s for s in result.plan.steps if s.kind == "bind")
    assert "matches the labelled concept's shape" in bind.summary
    # The nearest tracker in view would have been the crate: the binder checked membership.
    assert len(bind.data["candidates"]) == 1
    assert b.last and len(b.last) == 2


def test_nearest_in_view_takes_the_crate_there():
    """The stand-in binds the nearer crate in the same scene (what the concept binder avoids)."""
    both = scene({"recycle-bin": ("recycle-bin", BIN, 2.0), "crate": ("crate", CRATE, 0.3)})
    run = run_goal(
        "face recycle-bin", scenario=both, seed=0, actions="paper", goals=[FACE],
        binder=NearestInView(), budget=Budget(seconds=30.0),
    )  # fmt: skip
    assert run.truth["object"] == "crate"


def test_an_unknown_label_ends_unbound_at_once_with_the_reason():
    both = scene({"recycle-bin": ("recycle-bin", BIN, 2.0)})
    chair = PerceptGoal("chair", "label", "angle", "within", 90.0, 10.0)
    run = run_goal(
        "face chair", scenario=both, seed=0, actions="paper", goals=[chair], binder=binder()
    )
    result = run.last
    assert str(result.outcome) == "unbound"
    assert "no concept is labelled 'chair'" in result.reason and "recycle-bin" in result.reason
    assert result.seconds < 0.5  # no looking around for what nothing can be


def test_a_label_whose_object_is_absent_ends_unbound_after_looking():
    crate_only = scene({"crate": ("crate", CRATE, 0.3)})
    run = run_goal(
        "face recycle-bin", scenario=crate_only, seed=0, actions="paper", goals=[FACE],
        binder=binder(), budget=Budget(seconds=30.0, look=6.0),
    )  # fmt: skip
    result = run.last
    assert str(result.outcome) == "unbound"
    assert "no tracker in view matches concept 4's shape" in result.reason
    # The search looks around here, then where a tracker was last seen, within the budget.
    assert "looked at" in result.reason and "here, turning in place" in result.reason
    assert result.seconds <= 31.0
    assert any(s.kind == "look" for s in result.plan.steps)


@pytest.mark.parametrize("heading", [0.0, 1.2])
def test_match_cost_separates_the_bin_from_the_crate(heading):
    """One live view each: the bin's costs under the bound, the crate's far above."""
    from grounding.loop import Hold
    from ontogeny.experience import Experience
    from sim.sensors import STOP

    both = scene({"recycle-bin": ("recycle-bin", BIN, heading), "crate": ("crate", CRATE, 0.3)})
    experience = Experience.in_world(both, seed=2, driver=Hold(STOP))
    b = binder()
    costs: dict[str, list[float]] = {"bin": [], "crate": []}
    for _frame, percepts in experience.loop.run(Hold(STOP), 50):
        if percepts.t < 4.0:
            continue
        centres = {s.tracker: s.center for s in percepts.snapshots}
        for tracker, per in b.matches(percepts).items():
            name = "bin" if math.dist(centres[tracker], BIN) < 0.3 else "crate"
            costs[name].append(per[4][0])
    assert costs["bin"] and costs["crate"]
    assert max(costs["bin"]) < b.bound < min(costs["crate"])


@pytest.mark.parametrize("kind", ["recycle-bin", "crate", "box-small"])
def test_match_cost_is_the_error_vectors_cross_mean(kind):
    """The compiled match cost equals the mean of the cross error vectors computed one by one
    (``match_cost_reference``), at Eq 14's argmin and off it, for views that match and do not."""
    from grounding.shapes.object_pose import view_shape
    from grounding.shapes.shape_search import shape_distance
    from planner.binding import match_cost, match_cost_reference

    shape = bin_shape()
    views = circle_views(kind, Pose(0.5, -0.3, 0.7), n_views=6, radius=1.5, rng=5)
    checked = 0
    for v in views:
        view = view_shape(v.support, v.ranges)
        argmin = shape_distance(shape, view).transform
        for dx, dth in ((0.0, 0.0), (0.04, 0.0), (-0.03, 0.3), (0.2, -1.0)):
            at = Pose(argmin.x + dx, argmin.y - dx, argmin.theta + dth)
            fast, slow = match_cost(shape, view, at), match_cost_reference(shape, view, at)
            assert fast == pytest.approx(slow, rel=1e-9, abs=1e-15)
            checked += slow > 0.0
    assert checked >= 12  # the offsets cost something: the comparison is not all zeros


def _costs(binder: ConceptBinder, tracker: int, per_view: list[dict[int, float]]) -> None:
    for view in per_view:
        for cid, cost in view.items():
            binder.history.setdefault(tracker, {}).setdefault(cid, []).append(cost)


def test_a_look_alike_within_the_margin_is_in_doubt_and_one_view_never_binds():
    binder = ConceptBinder({1: bin_shape(), 2: bin_shape()}, {"recycle-bin": 1, "trash-can": 2})
    # The case: the bin's cost 2.1e-6 against the can's 2.9e-6, the best, but within x1.5.
    _costs(binder, 7, [{1: 2.1e-6, 2: 2.9e-6}] * 5)
    verdict, said = binder.verdict(7, 1)
    assert verdict == "doubt" and "margin" in said, said
    # A clear match binds only after VIEWS views; the other concept's tracker is "no".
    _costs(binder, 8, [{1: 1.0e-6, 2: 6.0e-6}] * 2)
    assert binder.verdict(8, 1)[0] == "doubt"
    _costs(binder, 8, [{1: 1.2e-6, 2: 5.0e-6}])
    assert binder.verdict(8, 1)[0] == "yes"
    assert binder.verdict(8, 2)[0] == "no"
    # The accumulated cost is the views' median: one bad view does not unbind it.
    _costs(binder, 8, [{1: 9.0e-6, 2: 1.0e-6}])
    assert binder.verdict(8, 1)[0] == "yes"
    assert "2 trackers match 'recycle-bin'" in binder.chose(
        PerceptGoal("recycle-bin", "label", "angle", "within", 90.0, 10.0), (8, 7)
    )


class _Fed(ConceptBinder):
    """A binder fed each tick's match costs per tracker (no laser), seen where ``at`` says."""

    feed: dict[int, dict[int, float]] = {}
    at: dict[int, tuple[float, float]] = {}

    def matches(self, percepts, only=None):
        out = {}
        for tracker, per in self.feed.items():
            if only is not None and tracker != only:
                continue
            self.seen_at[tracker] = self.at[tracker]
            for cid, cost in per.items():
                self.history.setdefault(tracker, {}).setdefault(cid, []).append(cost)
            out[tracker] = {cid: (cost, None) for cid, cost in per.items()}
        return out


class _Tick:
    def __init__(self, x: float, y: float) -> None:
        self.pose = (x, y, 0.0)
        self.trackers = ()


def test_two_trackers_matching_one_name_wait_for_a_second_line_of_sight():
    small = PerceptGoal("box-small", "label", "angle", "within", 90.0, 10.0)
    binder = _Fed({1: bin_shape(), 2: bin_shape()}, {"box-small": 1, "recycle-bin": 2})
    # The test split's false success: the bin seen end-on (tau3) matches the small box better
    # than the small box itself (tau1) does.
    binder.at = {3: (3.6, 2.4), 1: (3.0, 0.7)}
    binder.feed = {3: {1: 2.5e-6, 2: 7.8e-5}, 1: {1: 5.3e-6, 2: 1.8e-4}}
    for _ in range(3):
        found = binder.candidates(small, _Tick(1.0, 1.0))
    assert found == () and binder.tied == (3, 1), binder.tied
    assert "second line of sight" in binder.why
    assert [t for t, _ in binder.unsure(small)][:2] == [3, 1]
    # Looked at from 60 degrees round it, the bin matches the bin: refuted, the small box is chosen.
    binder.forget(3)
    binder.feed = {3: {1: 9.0e-5, 2: 3.0e-6}, 1: {1: 5.0e-6, 2: 1.8e-4}}
    for _ in range(3):
        found = binder.candidates(small, _Tick(3.0, 3.4))
    assert found == (1,) and binder.tied == ()
    # Without the rule the first view commits to the look-alike.
    plain = _Fed({1: bin_shape(), 2: bin_shape()}, {"box-small": 1, "recycle-bin": 2})
    plain.two_views = False
    plain.at, plain.feed = dict(binder.at), {3: {1: 2.5e-6, 2: 7.8e-5}, 1: {1: 5.3e-6, 2: 1.8e-4}}
    for _ in range(3):
        found = plain.candidates(small, _Tick(1.0, 1.0))
    assert found[0] == 3


def test_the_best_of_a_tie_seen_along_two_lines_of_sight_is_chosen():
    small = PerceptGoal("box-small", "label", "angle", "within", 90.0, 10.0)
    binder = _Fed({1: bin_shape(), 2: bin_shape()}, {"box-small": 1, "recycle-bin": 2})
    binder.at = {3: (3.0, 1.0), 1: (3.0, 3.0)}
    binder.feed = {3: {1: 2.0e-6, 2: 8.0e-5}, 1: {1: 5.0e-6, 2: 1.8e-4}}
    for _ in range(3):
        assert binder.candidates(small, _Tick(1.0, 1.0)) == ()
    # From a second line of sight 45 degrees round it, still the best: chosen.
    assert (
        binder.candidates(small, _Tick(3.0 - 2.0 * math.cos(0.8), 1.0 + 2.0 * math.sin(0.8)))[0]
        == 3
    )


def test_the_first_line_of_sight_is_kept_through_a_long_drive_to_the_second():
    # The lab's face box-small: tau1 bound with the margin from the start, tied with tau3; on
    # the drive to another viewpoint it is bound on every tick (many more ticks than KEEP) along
    # lines creeping round it; once 30 degrees from the first it must be chosen, on the way.
    small = PerceptGoal("box-small", "label", "angle", "within", 90.0, 10.0)
    binder = _Fed({1: bin_shape(), 2: bin_shape()}, {"box-small": 1, "recycle-bin": 2})
    binder.at = {1: (3.0, 0.7), 3: (3.6, 2.4)}
    binder.feed = {1: {1: 2.4e-6, 2: 8.0e-5}, 3: {1: 6.6e-6, 2: 1.0e-4}}
    found = ()
    for _ in range(3):
        found = binder.candidates(small, _Tick(1.0, 1.0))
    assert found == () and binder.tied == (1, 3)
    start = math.atan2(1.0 - 0.7, 1.0 - 3.0)
    chosen_at = None
    for k in range(1, 200):  # 0.25 degrees a tick round the object, 2 m from it
        line = start - math.radians(0.25 * k)
        robot = (3.0 + 2.0 * math.cos(line), 0.7 + 2.0 * math.sin(line))
        found = binder.candidates(small, _Tick(*robot))
        if found:
            chosen_at = k
            break
    assert found[:1] == (1,), binder.why
    assert 0.25 * chosen_at == pytest.approx(30.0, abs=5.5)
    assert len(binder.lines[1]) <= 8


def test_a_view_partly_hidden_behind_a_nearer_object_is_not_matched():
    import numpy as np

    from planner.binding import occluded

    ranges = np.full(181, 6.0)
    ranges[80:95] = 2.4  # a can 2.4 m away ...
    ranges[95:102] = 1.4  # ... its right part behind a bucket 1.4 m away
    assert occluded(tuple(range(80, 95)), ranges)
    assert not occluded(tuple(range(95, 102)), ranges)  # the bucket itself is whole
    ranges[95:102] = 6.0
    assert not occluded(tuple(range(80, 95)), ranges)
    ranges[95] = math.inf  # no return beside it: clear, not hiding
    assert not occluded(tuple(range(80, 95)), ranges)
