"""Recognition by accumulated views: re-matching as more of an object is seen, and a concept switch's
frame change never read as a push."""

from __future__ import annotations

import math
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from grounding.actions.action_data import TickRecorder, steps_from_log
from grounding.shapes import recognition
from grounding.shapes.object_pose import ObjectPoses
from grounding.shapes.recognition import Recognizer
from grounding.shapes.shape import consistent_shape
from kb.ontology import Percept, Snapshot
from ontogeny.experiments.synthetic_views import circle_views
from planner.binding import centred
from sim.sensors import MotorCommand, Pose

TRUTH = Pose(0.0, 0.0, 0.0)


@pytest.fixture(scope="module")
def shapes():
    """The l-shape's and the long box's shapes from 16 views around each (object frames)."""
    return {
        kind: centred(
            consistent_shape(circle_views(kind, TRUTH, n_views=16, rng=0)).in_object_frame()
        )
        for kind in ("l-shape", "box-long")
    }


def _tick(view, t: float) -> SimpleNamespace:
    snapshot = Snapshot(t, view.support, (TRUTH.x, TRUTH.y), 0.4, tracker=1)
    return SimpleNamespace(
        t=t,
        pose=(view.loc[0], view.loc[1], view.head),
        ranges=np.array(view.ranges),
        snapshots=(snapshot,),
    )


def _one_search(shape, view, seed=None, good=None):
    """A view's match by the full search alone, with the settings it had before the
    line-of-sight seeds (which missed the L's fit to its own arm)."""
    from grounding.shapes.match import match_cost
    from grounding.shapes.shape import ShapeConfig
    from grounding.shapes.shape_search import shape_distance

    in_object = shape_distance(shape, view, ShapeConfig(nudge=0.1, nudged=6)).transform
    return match_cost(shape, view, in_object), in_object


def test_an_l_seen_arm_first_is_rematched_as_the_l_once_its_other_arm_is_seen(
    shapes, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(recognition, "MATCH_EVERY", 1)  # every tick is a view
    # a search that misses the L's fit to its arm: the re-match is what puts it right
    monkeypatch.setattr(recognition, "match_view", _one_search)
    recognizer = Recognizer(shapes, SimpleNamespace())
    # from below the L only its long arm's outer face shows: a long box explains it better
    arm = circle_views("l-shape", TRUTH, n_views=3, radius=0.9, rng=3, start=-1.05, sweep=0.5)
    t = 0.0
    for view in arm:
        recognizer.observe(_tick(view, t))
        t += 0.1
    assert recognizer.concept[1] == "box-long"
    assert not recognizer.switches
    # then the inside of the L: both arms, which no box explains
    inside = circle_views("l-shape", TRUTH, n_views=4, radius=0.9, rng=4, start=0.0, sweep=0.8)
    for view in inside:
        recognizer.observe(_tick(view, t))
        t += 0.1
    assert recognizer.concept[1] == "l-shape"
    assert [(s[2], s[3]) for s in recognizer.switches] == [("box-long", "l-shape")]
    followed = recognizer.objects.matched[1]
    assert recognizer.labels[followed.concept] == "l-shape" and followed.switched
    # the long box explains the arm's views and none of the inside's; the L every inside view
    evidence = recognizer.evidence[1]
    box, ell = recognizer.labels.index("box-long"), recognizer.labels.index("l-shape")
    assert evidence.explained[box] == len(arm)
    assert evidence.explained[ell] >= len(inside)
    assert evidence.cost(ell) + recognizer.bound < evidence.cost(box)


def test_the_l_is_found_on_its_own_arm_and_keyed_with_the_margin(shapes, monkeypatch) -> None:
    """With the line-of-sight seeds the L's own shape explains its arm's outer face better than
    the long box does (the full search alone missed it), and the views key the tracker to it."""
    monkeypatch.setattr(recognition, "MATCH_EVERY", 1)
    recognizer = Recognizer(shapes, SimpleNamespace())
    arm = circle_views("l-shape", TRUTH, n_views=3, radius=0.9, rng=3, start=-1.05, sweep=0.5)
    for k, view in enumerate(arm):
        recognizer.observe(_tick(view, 0.1 * k))
    assert recognizer.concept[1] == "l-shape"
    views = recognizer.evidence[1].views
    box, ell = recognizer.labels.index("box-long"), recognizer.labels.index("l-shape")
    assert all(c < recognizer.bound / 4 for c in views[ell])
    assert all(v > 3 * c for v, c in zip(views[box], views[ell], strict=True))
    verdict = recognizer.verdict([1])
    assert verdict.concept == "l-shape" and verdict.views == 3


def _face_on(kind: str, gap: float, turn: float, rng: np.random.Generator):
    """One close view of ``kind`` (at the origin, turned ``turn``) from a robot on the -x axis
    facing it, its outline ``gap`` m from the robot's disc: (support, ranges)."""
    from ontogeny.experiments.synthetic_views import kind_primitives
    from sim.lidar import LidarConfig, cast_rays

    segments, circles = kind_primitives(kind, Pose(0.0, 0.0, turn))
    config = LidarConfig()
    for x in np.linspace(-2.5, -0.05, 500):
        ranges, hit = cast_rays(x, 0.0, 0.0, config.bearings(), segments, circles, 8.0)
        if ranges[hit >= 0].min() <= 0.2 + gap:
            break
    ranges = np.where(hit >= 0, ranges + 0.01 * rng.standard_normal(ranges.size), 8.0)
    return tuple(int(i) for i in np.flatnonzero(hit >= 0)), ranges


@pytest.fixture(scope="module")
def three():
    return {
        kind: centred(
            consistent_shape(circle_views(kind, TRUTH, n_views=16, rng=0)).in_object_frame()
        )
        for kind in ("recycle-bin", "crate", "trash-can")
    }


@pytest.mark.parametrize(("kind", "turn"), [("crate", 0.0), ("recycle-bin", math.pi / 2)])
def test_a_flat_face_against_the_robot_is_fit_by_its_own_shape(three, kind, turn) -> None:
    """A crate's 0.55 m face and a bin's 0.38 m face 2 cm from the robot's disc: the full search
    alone (the old settings) fits neither to its own shape within the bound; ``match_view`` does,
    better than either other kind."""
    from grounding.shapes.object_pose import view_shape

    view = view_shape(*_face_on(kind, 0.02, turn, np.random.default_rng(0)))
    assert _one_search(three[kind], view)[0] > recognition.MATCH_BOUND
    costs = {k: recognition.match_view(shape, view)[0] for k, shape in three.items()}
    assert costs[kind] < recognition.GOOD
    assert min(c for k, c in costs.items() if k != kind) > 3 * costs[kind]


def test_keying_takes_every_view_not_the_first_and_is_undecided_within_the_margin() -> None:
    """A first view that fits the wrong concept best (the tracker born on part of the object) does
    not key it: the median over its views does; with two concepts explaining the views alike, or
    too few views, the key is undecided (None), not a guess."""
    from grounding.shapes.recognition import decide

    first_wrong = {"bin": [9e-5, 2e-6, 3e-6, 1e-6], "crate": [2e-6, 8e-5, 9e-5, 7e-5]}
    assert min(first_wrong, key=lambda c: first_wrong[c][0]) == "crate"
    assert decide(first_wrong).concept == "bin"
    alike = {"bin": [4e-6, 5e-6, 6e-6], "crate": [5e-6, 6e-6, 7e-6], "can": [3e-4] * 3}
    verdict = decide(alike)
    assert verdict.concept is None and "margin" in verdict.why
    assert decide({"bin": [2e-6], "crate": [9e-5]}).concept is None  # one view
    assert decide({"bin": [3e-4, 4e-4], "crate": [5e-4, 6e-4]}).concept is None  # none explains
    # a loose fit (a face sliding along a longer one's) within the bound a view is followed by,
    # not within the key's
    loose = decide({"bin": [4e-5, 5e-5, 6e-5], "crate": [3e-4] * 3})
    assert loose.concept is None and "within the bound" in loose.why
    assert recognition.KEY_BOUND < 5e-5 < recognition.MATCH_BOUND


def test_the_recognizers_verdict_is_over_every_view_of_the_object(shapes, monkeypatch) -> None:
    """Through ``observe``: the first view fits the long box best, so the tracker is first
    followed as the box; the views after it are the L's, and the verdict over all of them (two
    trackers of one object pooled) is the L. With the two concepts fitting alike it is
    undecided, though a concept is followed all the same."""
    monkeypatch.setattr(recognition, "MATCH_EVERY", 1)
    script = iter([(2e-6, 9e-5)] + [(8e-5, 1e-6)] * 3 + [(4e-6, 5e-6)] * 3)
    costs: dict = {}

    def scripted(shape, view, seed=None, good=None):
        if shape is recognizer.shapes[0]:  # a view's costs are drawn once, the box's first
            costs["now"] = next(script)
            return costs["now"][0], Pose(0.0, 0.0, 0.0)
        return costs["now"][1], Pose(0.0, 0.0, 0.0)

    monkeypatch.setattr(recognition, "match_view", scripted)
    recognizer = Recognizer(shapes, SimpleNamespace())
    assert recognizer.labels == ["box-long", "l-shape"]
    view = circle_views("l-shape", TRUTH, n_views=1, radius=0.9, rng=0)[0]
    recognizer.observe(_tick(view, 0.0))
    assert recognizer.concept[1] == "box-long"  # what a key from the first view would say
    for k in range(3):
        tick = _tick(view, 0.1 * (k + 1))
        if k == 2:  # the object's second tracker (born where the first was)
            tick.snapshots = (replace(tick.snapshots[0], tracker=2),)
        recognizer.observe(tick)
    verdict = recognizer.verdict([1, 2])
    assert verdict.concept == "l-shape" and verdict.views == 4
    other = Recognizer(shapes, SimpleNamespace())
    for k in range(3):
        other.observe(_tick(view, 0.1 * k))
    assert other.concept[1] in ("box-long", "l-shape")
    assert other.verdict([1]).concept is None and "margin" in other.verdict([1]).why


def test_trackers_of_one_object_pool_their_views_and_a_pruned_concept_drops_out() -> None:
    from grounding.shapes.recognition import Evidence, decide, pooled

    a = Evidence(views={0: [2e-6], 1: [8e-5]})
    b = Evidence(views={0: [3e-6, 1e-6], 1: [9e-5, 7e-5], 2: [1e-6, 1e-6]}, pruned={2})
    views = pooled([a, b])
    assert sorted(views) == [0, 1] and views[0] == [2e-6, 3e-6, 1e-6]
    assert decide(views).concept == 0
    assert decide(pooled([a])).concept is None  # one view alone


def test_a_concept_switch_gives_no_loc_delta_sample(tmp_path) -> None:
    """Re-matched to a concept whose frame is 10 cm off the old one, a static object's loc(tau)
    jumps 10 cm: no babble step's delta may span the jump (it would read as a push), live or
    from the run stored in the knowledge base."""
    from grounding.actions.action_data import tick_log_from_kb
    from kb.ontology import FrameRecord, Run, Tracker
    from kb.store import KnowledgeBase

    shape = consistent_shape(circle_views("box-long", TRUTH, n_views=16, rng=0))
    poses = shape.poses.copy()
    poses[:, 0] -= 0.1  # the same outline, its frame's origin 10 cm along its x axis
    shifted = replace(
        shape.with_poses(poses), origin=shape.origin.compose(Pose(0.1, 0.0, 0.0)), _thin={}
    )
    view = circle_views("box-long", TRUTH, n_views=1, radius=1.2, rng=5, start=0.4)[0]
    robot = Pose(view.loc[0], view.loc[1], view.head)
    objects = ObjectPoses(period=1.0)
    objects.match(4, 1, shape, shape.origin)
    recorder = TickRecorder(centre_fallback=False)
    drive = MotorCommand(0.2, 0.0)
    locs = {}
    stream: dict[str, list] = {"snapshots": [], "percepts": [], "frames": []}
    for k in range(41):
        t = round(0.1 * k, 9)
        if k == 15:  # more of it seen: re-matched to the other concept
            objects.match(4, 2, shifted, shifted.origin)
        snapshot = Snapshot(t, view.support, (TRUTH.x, TRUTH.y), 0.4, tracker=4)
        percepts = [Percept(4, t, "angle", 90.0), Percept(4, t, "dist", 1.0)]
        percepts += objects.update(t, robot, (snapshot,), np.array(view.ranges))
        for p in percepts:
            if p.name == "loc":
                locs[t] = p.value
        tick = SimpleNamespace(pose=robot, snapshots=(snapshot,), percepts=tuple(percepts))
        command = drive if k else MotorCommand()
        recorder.add(t, command, tick)
        stream["snapshots"].append(snapshot)
        stream["percepts"] += percepts
        stream["frames"].append(
            FrameRecord(t, tuple(robot), tuple(robot), command.drive, command.turn, b"")
        )
    # loc(tau) at 0 and 1 s in the old frame, none at 2 s (the switch), at 3 and 4 s in the new
    assert sorted(locs) == [0.0, 1.0, 3.0, 4.0]
    assert math.dist(locs[1.0], locs[3.0]) == pytest.approx(0.1, abs=0.01)
    with KnowledgeBase.open(f"sqlite:///{tmp_path / 'kb.db'}") as kb:
        run = kb.begin_run(Run("test"))
        kb.record_batch(run, trackers=[Tracker(4, 0.0)], **stream)
        stored = tick_log_from_kb(kb, run)
    for log in (recorder.log(), stored):
        steps = steps_from_log(log)
        delta = steps.delta("loc")
        perceived = np.isfinite(delta).all(axis=1)
        assert steps.t0[perceived].tolist() == [0.0, 3.0]  # 1 -> 2 and 2 -> 3 s: no samples
        assert np.hypot(*delta[perceived].T).max() < 0.01


def test_a_view_moved_off_the_shapes_outline_is_no_fit(three) -> None:
    """A match puts the view's readings on the shape's; moved 0.6 m off (where no view of the
    shape saw anything) it is no fit, whatever the match cost says."""
    from grounding.shapes.object_pose import view_shape

    view = view_shape(*_face_on("crate", 0.3, 0.3, np.random.default_rng(1)))
    cost, in_object = recognition.match_view(three["crate"], view)
    assert recognition.on_surface(three["crate"], view, in_object)
    away = Pose(in_object.x + 0.6, in_object.y, in_object.theta)
    assert not recognition.on_surface(three["crate"], view, away)
