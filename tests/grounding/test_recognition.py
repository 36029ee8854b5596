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


def test_an_l_seen_arm_first_is_rematched_as_the_l_once_its_other_arm_is_seen(
    shapes, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(recognition, "MATCH_EVERY", 1)  # every tick is a view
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
