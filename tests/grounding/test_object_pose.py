"""Object pose (Eq 14): the object's frame in the map from one view and a known shape."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.shapes.object_pose import ObjectPoses, object_pose
from grounding.shapes.shape import consistent_shape
from kb.ontology import Snapshot
from ontogeny.experiments.synthetic_views import circle_views
from sim.sensors import Pose


@pytest.fixture(scope="module")
def box():
    truth = Pose(2.0, 1.0, 0.7)
    return truth, consistent_shape(circle_views("box-long", truth, n_views=16, rng=0))


def test_one_view_gives_the_object_frame(box) -> None:
    truth, shape = box
    # The model's frame lies at shape.origin in the map; a view from elsewhere finds it again.
    for view in circle_views("box-long", truth, n_views=5, radius=1.6, rng=5, start=0.3):
        robot = Pose(view.loc[0], view.loc[1], view.head)
        seed = shape.origin.compose(Pose(0.01, -0.01, 0.02))
        pose, in_object, d = object_pose(shape, robot, view.support, np.array(view.ranges), seed)
        assert math.dist(pose[:2], shape.origin[:2]) < 0.02
        turn = (pose.theta - shape.origin.theta) % math.pi  # a box: up to a half turn
        assert min(turn, math.pi - turn) < math.radians(4)
        assert d < 1e-4
        assert robot.compose(in_object.inverse()) == pytest.approx(pose)


def test_object_poses_are_percepts_of_the_tracker_and_follow_a_new_tracker(box) -> None:
    truth, shape = box
    poses = ObjectPoses()
    poses.match(4, 1, shape, shape.origin)
    views = circle_views("box-long", truth, n_views=3, radius=1.5, rng=7, start=0.1, sweep=0.3)
    names = []
    for k, view in enumerate(views):
        tracker = 4 if k < 2 else 5  # tracker 4 ends; tracker 5 is born on the same object
        snapshot = Snapshot(view.t, view.support, (truth.x, truth.y), 0.4, tracker=tracker)
        robot = Pose(view.loc[0], view.loc[1], view.head)
        percepts = poses.update(view.t, robot, (snapshot,), np.array(view.ranges))
        names += [(p.subject, p.name) for p in percepts]
        loc = next(p.value for p in percepts if p.name == "loc")
        assert math.dist(loc, shape.origin[:2]) < 0.02
    assert names == [(4, "loc"), (4, "head"), (4, "loc"), (4, "head"), (5, "loc"), (5, "head")]


def test_object_percepts_go_into_the_kb(box, tmp_path) -> None:
    from kb.ontology import Run, Tracker
    from kb.store import KnowledgeBase

    truth, shape = box
    poses = ObjectPoses()
    poses.match(2, 1, shape, shape.origin)
    view = circle_views("box-long", truth, n_views=1, radius=1.5, rng=9)[0]
    snapshot = Snapshot(view.t, view.support, (truth.x, truth.y), 0.4, tracker=2)
    percepts = poses.update(view.t, Pose(*view.loc, view.head), (snapshot,), np.array(view.ranges))
    with KnowledgeBase.open(f"sqlite:///{tmp_path / 'kb.db'}") as kb:
        run = kb.begin_run(Run("test"))
        kb.record_batch(run, trackers=[Tracker(2, 0.0)], percepts=percepts)
        _, rows = kb.query("SELECT tracker, name, x, y, value FROM v_percepts ORDER BY name")
    assert [(r[0], r[1]) for r in rows] == [(2, "head"), (2, "loc")]
    assert math.dist(rows[1][2:4], shape.origin[:2]) < 0.02


def test_view_shape_is_packs_one_view_shape(box) -> None:
    from grounding.shapes.object_pose import view_shape, view_shape_packed

    truth, _ = box
    for view in circle_views("box-long", truth, n_views=3, radius=1.2, rng=3):
        fast = view_shape(view.support, np.array(view.ranges))
        slow = view_shape_packed(view.support, np.array(view.ranges))
        for name in ("times", "poses", "points", "owner", "bounds", "ranges", "centroid"):
            assert np.allclose(getattr(fast, name), getattr(slow, name)), name
        assert (fast.supports, fast.sum_sq, fast.pairs) == (slow.supports, slow.sum_sq, slow.pairs)


def test_the_compiled_refinement_finds_the_object_at_least_as_well_as_the_baseline(box) -> None:
    """From a seed 5 cm and 3 degrees off, the compiled Levenberg-Marquardt reaches the object's
    frame within 2 cm; the scipy baseline (12 evaluations) stops short of it at times."""
    from grounding.shapes.object_pose import view_shape
    from grounding.shapes.shape_search import refine_match, refine_match_baseline

    truth, shape = box
    for view in circle_views("box-long", truth, n_views=4, radius=1.5, rng=9, start=0.2):
        robot = Pose(view.loc[0], view.loc[1], view.head)
        seed = shape.origin.compose(Pose(0.04, -0.03, 0.05)).relative(robot)
        b = view_shape(view.support, np.array(view.ranges))
        fast, slow = refine_match(shape, b, seed), refine_match_baseline(shape, b, seed)
        assert fast.distance <= slow.distance * 1.05 + 1e-7
        where = robot.compose(fast.transform.inverse())
        assert math.dist(where[:2], shape.origin[:2]) < 0.02


def test_with_a_period_poses_are_found_only_on_its_ticks(box) -> None:
    truth, shape = box
    poses = ObjectPoses(period=1.0)
    poses.match(4, 1, shape, shape.origin)
    view = circle_views("box-long", truth, n_views=1, radius=1.5, rng=7)[0]
    snapshot = Snapshot(view.t, view.support, (truth.x, truth.y), 0.4, tracker=4)
    robot = Pose(view.loc[0], view.loc[1], view.head)
    found = [
        t
        for t in (2.0, 2.1, 2.5, 2.9, 3.0, 3.0000000001)
        if poses.update(t, robot, (snapshot,), np.array(view.ranges))
    ]
    assert found == [2.0, 3.0, 3.0000000001]


def test_the_warm_start_finds_the_full_searchs_pose(box) -> None:
    """A tick of ``ObjectPoses`` starts from the last tick's pose (no multi-start search): over
    ticks 1 s apart, the robot 0.3 m and 11 degrees of its circle further each time, the warm
    start's d is within 20 % of the full search's over every start, its loc within 2 cm of the
    full search's (one side of a long box leaves a shallow basin along it: both lie within
    2 cm of the object's frame, the warm start no farther than the full search plus 5 mm;
    the headings within 2 degrees)."""
    truth, shape = box
    poses = ObjectPoses(period=1.0)
    poses.match(4, 1, shape, shape.origin)
    views = circle_views("box-long", truth, n_views=6, radius=1.5, rng=11, sweep=1.2)
    for k, view in enumerate(views):
        robot = Pose(view.loc[0], view.loc[1], view.head)
        ranges = np.array(view.ranges)
        snapshot = Snapshot(float(k), view.support, (truth.x, truth.y), 0.4, tracker=4)
        warm = poses.update(float(k), robot, (snapshot,), ranges)
        full, _, d = object_pose(shape, robot, view.support, ranges)
        loc = next(p.value for p in warm if p.name == "loc")
        head = next(p.value for p in warm if p.name == "head")
        assert poses.distances[4] <= 1.2 * d
        assert math.dist(loc, full[:2]) < 0.02
        origin = shape.origin[:2]
        assert math.dist(loc, origin) < min(0.02, math.dist(full[:2], origin) + 0.005)
        turn = (head - full.theta) % math.pi  # a box: up to a half turn
        assert min(turn, math.pi - turn) < math.radians(2)


@pytest.mark.parametrize("kind", ["box-medium", "l-shape"])
def test_an_object_pushed_along_with_the_robot_is_followed(kind) -> None:
    truth = Pose(2.0, 1.0, 0.3)
    shape = consistent_shape(circle_views(kind, truth, n_views=16, rng=0))
    # the robot against the object; then both 0.2 m on along the robot's heading, so the second
    # view is the first's (the same relative pose) from a robot 0.2 m ahead
    (view,) = circle_views(kind, truth, n_views=1, radius=0.45, rng=3, start=2.5)
    robot = Pose(view.loc[0], view.loc[1], view.head)
    ahead = robot.compose(Pose(0.2, 0.0, 0.0))
    ranges = np.array(view.ranges)
    snapshot = Snapshot(view.t, view.support, (truth.x, truth.y), 0.4, tracker=1)
    moved = {}
    for share in (0.5, 0.0):  # 0: the carried start never wins (the match before it)
        poses = ObjectPoses(carried_share=share)
        poses.match(1, 1, shape, shape.origin)
        first = poses.update(0.0, robot, (snapshot,), ranges)[0].value
        second = poses.update(0.1, ahead, (snapshot,), ranges)[0].value
        moved[share] = math.dist(first, second)
    assert moved[0.5] == pytest.approx(0.2, abs=0.02)
    # from where it was alone the match stays near the old frame (d about 1e-4, too small to
    # search again): the object seemed to move a quarter or half as far as it did
    assert moved[0.0] < 0.1


def _with_a_face_beside(view, beams: int = 12):
    """The view with ``beams`` more readings past its support's last end: a static face beside
    the object, continuing from its last reading at that reading's range, in one snapshot."""
    ranges = np.array(view.ranges)
    last = view.support[-1]
    extra = tuple(range(last + 1, last + 1 + beams))
    ranges[list(extra)] = ranges[last] + 0.02 * np.arange(1, beams + 1)
    return tuple(view.support) + extra, ranges


def test_a_face_beside_the_object_is_trimmed_off_its_support(box) -> None:
    from grounding.shapes.object_pose import trim_support

    truth, shape = box
    view = circle_views("box-long", truth, n_views=1, radius=1.2, rng=11)[0]
    robot = Pose(view.loc[0], view.loc[1], view.head)
    support, ranges = _with_a_face_beside(view)
    outline = shape.world_points()
    kept = trim_support(outline, (shape.origin,), robot, support, ranges, 0.08)
    assert kept[0] == view.support[0]
    assert view.support[-1] <= kept[-1] <= view.support[-1] + 3  # a reading or two by the corner
    # An object that is not where it was: the support kept whole.
    away = shape.origin.compose(Pose(1.0, 0.0, 0.0))
    assert trim_support(outline, (away,), robot, support, ranges, 0.08) == support


def test_eq14_with_the_trim_stays_on_the_object_beside_a_face(box) -> None:
    truth, shape = box
    views = circle_views("box-long", truth, n_views=4, radius=1.2, rng=13, start=0.2, sweep=0.4)
    errors = {}
    for trim in (0.0, 0.08):
        poses = ObjectPoses(trim=trim)
        poses.match(4, 1, shape, shape.origin)
        worst = 0.0
        for view in views:
            support, ranges = _with_a_face_beside(view)
            snapshot = Snapshot(view.t, support, (truth.x, truth.y), 0.5, tracker=4)
            robot = Pose(view.loc[0], view.loc[1], view.head)
            percepts = poses.update(view.t, robot, (snapshot,), ranges)
            loc = next(p.value for p in percepts if p.name == "loc")
            worst = max(worst, math.dist(loc, shape.origin[:2]))
        errors[trim] = worst
    # (what is left: the face's first readings by the corner, within the tolerance)
    assert errors[0.08] < 0.05 and errors[0.0] > 4 * errors[0.08], errors
