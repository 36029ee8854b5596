"""The knowledge base store: every part of the vocabulary in and out, atomic batches, read-only SQL."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sqlalchemy import create_engine, text

from kb.errors import (
    KnowledgeBaseError,
    ReadOnlyError,
    RecordError,
    SchemaVersionError,
    UnknownNameError,
)
from kb.ontology import (
    Action,
    Behaviour,
    Concept,
    Constraint,
    Context,
    ControlLaw,
    Description,
    EndReason,
    FrameRecord,
    Label,
    Membership,
    Percept,
    PerceptGoal,
    Place,
    Plan,
    PlanStatus,
    PlanStep,
    Run,
    Shape,
    SituatedView,
    Snapshot,
    Tracker,
)
from kb.schema import SCHEMA_VERSION, TABLES
from kb.store import KnowledgeBase


def _stream(ticks: int, trackers: tuple[int, ...]) -> list[Percept]:
    """A made-up stream: rho's loc and head, each tracker's supp, angle and dist per tick."""
    out = []
    for i in range(ticks):
        t = round(i * 0.1, 10)
        out.append(Percept(None, t, "loc", (1.0 + i, 2.0 - i)))
        out.append(Percept(None, t, "head", 0.01 * i))
        for k in trackers:
            out.append(Percept(k, t, "supp", (k, k + 1, k + i)))
            out.append(Percept(k, t, "angle", 90.0 + k + i))
            out.append(Percept(k, t, "dist", 0.5 * k + 0.1 * i))
    return out


def _action(op: str = ">=", precision: float = 0.9) -> Action:
    return Action(
        Description("dist", Behaviour.DOWN, 0.19),
        Context((Constraint("dist", op, 0.43), Constraint("angle", "<=", 132.0))),  # type: ignore[arg-type]
        ControlLaw(0.2, 0.0),
        precision=precision,
        recall=0.8,
        repeatability=0.7,
    )


def test_percepts_round_trip_as_series(kb: KnowledgeBase) -> None:
    run = kb.begin_run(Run("recycle-bin", seed=3, params={"seconds": 10}))
    kb.assert_trackers(run, [Tracker(1, 0.0), Tracker(2, 0.0)])
    stream = _stream(12, (1, 2))
    assert kb.assert_percepts(run, stream) == len(stream)

    dist = kb.percept_series(run, 2, "dist")
    expected = [p for p in stream if p.subject == 2 and p.name == "dist"]
    assert dist.t.tolist() == [p.t for p in expected]
    assert dist.values.tolist() == [p.value for p in expected]
    assert list(dist.percepts()) == expected

    loc = kb.percept_series(run, None, "loc")
    assert loc.values.shape == (12, 2)
    assert [tuple(v) for v in loc.values.tolist()] == [p.value for p in stream if p.name == "loc"]
    supp = kb.percept_series(run, 1, "supp")
    assert list(supp.values) == [p.value for p in stream if p.subject == 1 and p.name == "supp"]
    assert kb.run(run) == Run("recycle-bin", 3, {"seconds": 10}, id=run)


def test_tracker_numbers_are_per_run(kb: KnowledgeBase) -> None:
    first, second = kb.begin_run(Run("a")), kb.begin_run(Run("b"))
    for run, value in ((first, 1.0), (second, 2.0)):
        kb.record_batch(run, trackers=[Tracker(1, 0.0)], percepts=[Percept(1, 0.0, "dist", value)])
    assert kb.percept_series(first, 1, "dist").values.tolist() == [1.0]
    assert kb.percept_series(second, 1, "dist").values.tolist() == [2.0]
    with pytest.raises(UnknownNameError, match="no tracker 7 in run"):
        kb.percept_series(first, 7, "dist")
    with pytest.raises(UnknownNameError, match="did you mean dist"):
        kb.percept_series(first, 1, "dits")


def test_trackers_end_with_reason(kb: KnowledgeBase) -> None:
    run = kb.begin_run(Run("clutter"))
    kb.assert_trackers(run, [Tracker(1, 0.0), Tracker(2, 0.5)])
    kb.assert_trackers(run, [Tracker(1, 0.0, 3.0, EndReason.SPLIT)])
    assert kb.trackers(run) == (Tracker(1, 0.0, 3.0, EndReason.SPLIT), Tracker(2, 0.5))
    _, rows = kb.query("SELECT tracker, end_reason, lifetime FROM v_trackers ORDER BY tracker")
    assert rows == [(1, "split", 3.0), (2, None, None)]  # alive: no lifetime yet


def _counts_of_stream(kb: KnowledgeBase) -> tuple[int, int]:
    counts = kb.counts()
    return counts["percepts"], counts["trackers"]


def test_percept_of_unknown_tracker_writes_nothing(kb: KnowledgeBase) -> None:
    run = kb.begin_run(Run("a"))
    batch = [Percept(1, 0.0, "dist", 1.0), Percept(4, 0.1, "dist", 1.0)]
    with pytest.raises(KnowledgeBaseError) as error:
        kb.record_batch(run, trackers=[Tracker(1, 0.0)], percepts=batch)
    assert str(error.value) == (
        f"record 1 of the batch, dist_0.1(tau4) = 1: tracker 4 does not exist in run {run} "
        f"(assert it first)"
    )
    assert _counts_of_stream(kb) == (0, 0)  # not even the batch's own new tracker
    kb.record_batch(
        run, trackers=[Tracker(1, 0.0)], percepts=batch[:1]
    )  # the cache was not polluted
    assert _counts_of_stream(kb) == (1, 1)


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        (
            Percept(1, 0.2, "dist", math.nan),
            "record 2 of the batch, dist_0.2(tau1) = nan: its value must be finite numbers "
            "(no NaN where a value is required), actual value: nan",
        ),
        (
            Percept(None, 0.2, "loc", (1.0, math.inf)),
            "record 2 of the batch, loc_0.2(rho) = (1, inf): its point must be finite numbers "
            "(no NaN where a value is required), actual value: (1.0, inf)",
        ),
        (
            Percept(1, math.nan, "angle", 3.0),
            "record 2 of the batch, angle_nan(tau1) = 3: its time must be finite numbers "
            "(no NaN where a value is required), actual value: nan",
        ),
        (
            Percept(1, 0.2, "size", 3.0),
            "record 2 of the batch, size_0.2(tau1) = 3: a percept's name must be one of "
            "('supp', 'angle', 'dist', 'loc', 'head'), actual value: 'size'",
        ),
    ],
)
def test_bad_percept_fails_the_whole_batch(kb: KnowledgeBase, bad: Percept, message: str) -> None:
    run = kb.begin_run(Run("a"))
    kb.assert_trackers(run, [Tracker(1, 0.0)])
    good = [Percept(1, 0.0, "dist", 1.0), Percept(None, 0.1, "loc", (0.0, 0.0))]
    with pytest.raises(KnowledgeBaseError) as error:
        kb.assert_percepts(run, [*good, bad, *good])
    assert str(error.value) == message
    assert kb.counts()["percepts"] == 0


_DEFAULT_BEAMS = "(the run's params give no n_beams: the store's bound, 10000)"


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        (
            Percept(1, 0.2, "dist", 10**400),
            f"record 2 of the batch, {Percept(1, 0.2, 'dist', 10**400)!r}: its value must be "
            f"finite numbers (no NaN where a value is required), actual value: {10**400!r}",
        ),
        (
            Percept(None, 0.2, "loc", (1.0, 10**400)),
            f"record 2 of the batch, {Percept(None, 0.2, 'loc', (1.0, 10**400))!r}: its point "
            f"must be finite numbers (no NaN where a value is required), actual value: "
            f"{(1.0, 10**400)!r}",
        ),
        (
            Percept(1, "0.1", "dist", 1.0),  # type: ignore[arg-type]
            "record 2 of the batch, Percept(subject=1, t='0.1', name='dist', value=1.0): its time "
            "must be finite numbers (no NaN where a value is required), actual value: '0.1'",
        ),
        (
            Percept(1, 0.2, "dist", "1.5"),  # type: ignore[arg-type]
            "record 2 of the batch, Percept(subject=1, t=0.2, name='dist', value='1.5'): its value "
            "must be finite numbers (no NaN where a value is required), actual value: '1.5'",
        ),
        (
            Percept(True, 0.2, "dist", 1.0),  # type: ignore[arg-type]
            "a tracker's id must be an integer, actual value: True in record 2 of the batch, "
            "dist_0.2(tauTrue) = 1",
        ),
        (
            Percept(1, 0.2, "supp", (-5, 3)),
            "record 2 of the batch, supp_0.2(tau1) = (-5, 3): its beam indices must be in "
            f"0..9999 {_DEFAULT_BEAMS}, actual value: (-5, 3)",
        ),
        (
            Percept(1, 0.2, "supp", (3, 10_000)),
            "record 2 of the batch, supp_0.2(tau1) = (3, 10000): its beam indices must be in "
            f"0..9999 {_DEFAULT_BEAMS}, actual value: (3, 10000)",
        ),
        (
            Percept(1, 0.2, "supp", (3, 4.5)),
            "record 2 of the batch, supp_0.2(tau1) = (3, 4.5): its beam indices must be integers, "
            "actual value: (3, 4.5)",
        ),
    ],
)
def test_values_beyond_the_rules_are_knowledge_base_errors(
    kb: KnowledgeBase, bad: Percept, message: str
) -> None:
    run = kb.begin_run(Run("a"))
    kb.assert_trackers(run, [Tracker(1, 0.0)])
    good = [Percept(1, 0.0, "dist", 1.0), Percept(None, 0.1, "loc", (0.0, 0.0))]
    with pytest.raises(KnowledgeBaseError) as error:
        kb.assert_percepts(run, [*good, bad, *good])
    assert str(error.value) == message
    assert kb.counts()["percepts"] == 0


def test_numbers_of_other_types_are_stored_as_floats(kb: KnowledgeBase) -> None:
    run = kb.begin_run(Run("a"))
    kb.assert_trackers(run, [Tracker(np.int64(1), 0.0)])  # type: ignore[arg-type]
    kb.assert_percepts(
        run,
        [
            Percept(1, 10**30, "dist", 1),  # an integer time beyond SQLite's 64-bit INTEGER
            Percept(np.int64(1), np.float32(2.5), "angle", np.float64(90.0)),  # type: ignore[arg-type]
            Percept(1, 3, "supp", (np.int64(0), 179)),
        ],
    )
    dist = kb.percept_series(run, 1, "dist")
    assert (dist.t.tolist(), dist.values.tolist()) == ([1e30], [1.0])
    assert kb.percept_series(run, 1, "angle").t.tolist() == [2.5]
    assert kb.percept_series(run, 1, "supp").values.tolist() == [(0, 179)]


def test_beam_indices_are_bounded_by_the_runs_laser(kb: KnowledgeBase) -> None:
    run = kb.begin_run(Run("a", params={"n_beams": 181}))
    kb.assert_trackers(run, [Tracker(1, 0.0)])
    kb.assert_percepts(run, [Percept(1, 0.0, "supp", (0, 180))])
    with pytest.raises(KnowledgeBaseError) as error:
        kb.assert_percepts(run, [Percept(1, 0.1, "supp", (180, 181))])
    assert str(error.value) == (
        "record 0 of the batch, supp_0.1(tau1) = (180, 181): its beam indices must be in 0..180 "
        "(the run's n_beams is 181), actual value: (180, 181)"
    )
    with pytest.raises(KnowledgeBaseError) as error:
        kb.assert_snapshots(run, [Snapshot(0.1, (-5, 999), (1.0, 1.0), 0.2)])
    assert str(error.value) == (
        "a snapshot's support must be in 0..180 (the run's n_beams is 181), actual value: "
        "(-5, 999) in snapshot at t=0.1 (0 of the batch)"
    )
    view = SituatedView(1, 0.0, (0.0, 0.0), 0.0, (2, 3), (1.0, 1.0, 1.0))  # a 3-beam scan
    with pytest.raises(KnowledgeBaseError) as error:
        kb.assert_shapes(run, [Shape(1, (view,), 0.01)])
    assert str(error.value) == (
        "a view's support must be in 0..2 (the view's scan has 3 beams), actual value: (2, 3) "
        "in shape 0 of the batch (tracker 1)"
    )
    reopened = KnowledgeBase.open(kb.engine.url)  # the bound is read back from the run
    try:
        with pytest.raises(KnowledgeBaseError, match=r"must be in 0\.\.180 \(the run's n_beams"):
            reopened.assert_percepts(run, [Percept(1, 0.2, "supp", (181,))])
    finally:
        reopened.close()
    assert (kb.counts()["percepts"], kb.counts()["snapshots"], kb.counts()["shapes"]) == (1, 0, 0)
    with pytest.raises(
        KnowledgeBaseError, match="n_beams must be a positive integer, actual value: 0"
    ):
        kb.begin_run(Run("b", params={"n_beams": 0}))


def test_a_boolean_is_not_a_tracker(kb: KnowledgeBase) -> None:
    run = kb.begin_run(Run("a"))
    kb.assert_trackers(run, [Tracker(1, 0.0)])
    with pytest.raises(
        KnowledgeBaseError, match="a tracker's id must be an integer, actual value: True"
    ):
        kb.assert_trackers(run, [Tracker(True, 0.0)])  # type: ignore[arg-type]
    with pytest.raises(KnowledgeBaseError) as error:
        kb.assert_snapshots(run, [Snapshot(0.0, (1,), (0.0, 0.0), 0.1, (), True)])  # type: ignore[arg-type]
    assert str(error.value) == (
        "a tracker's id must be an integer, actual value: True in snapshot at t=0.0 (0 of the batch)"
    )
    with pytest.raises(
        KnowledgeBaseError, match="a tracker's id must be an integer, actual value: True"
    ):
        kb.assert_shapes(run, [Shape(True, (), 0.1)])  # type: ignore[arg-type]
    with pytest.raises(
        KnowledgeBaseError, match="a tracker's id must be an integer, actual value: 1.0"
    ):
        kb.assert_percepts(run, [Percept(1.0, 0.0, "dist", 1.0)])  # type: ignore[arg-type]
    counts = kb.counts()
    assert (counts["trackers"], counts["snapshots"], counts["shapes"], counts["percepts"]) == (
        1,
        0,
        0,
        0,
    )


def test_runwriter_batches_the_stream(kb: KnowledgeBase) -> None:
    run = kb.begin_run(Run("push"))
    committed = []
    with kb.writer(run, every=4) as writer:
        for i in range(10):
            t = i * 0.1
            alive = [Tracker(1, 0.0)] if i < 6 else [Tracker(2, 0.6)]
            ended = [Tracker(1, 0.0, 0.6, EndReason.NO_SUCCESSOR)] if i == 6 else []
            percepts = [Percept(tr.id, t, "dist", float(i)) for tr in alive]
            snapshots = [
                Snapshot(t, (3, 4), (1.0, 1.0), 0.2, ((1.0, 0.8), (1.1, 0.9)), alive[0].id)
            ]
            done = writer.add(
                t, trackers=alive, ended=ended, snapshots=snapshots, percepts=percepts
            )
            if done:
                committed.append((i, done, kb.counts()["percepts"]))
    assert committed == [(3, 1, 4), (7, 2, 8)]
    assert (writer.batches, writer.rows) == (3, 10)
    assert kb.trackers(run) == (
        Tracker(1, 0.0, 0.6, EndReason.NO_SUCCESSOR),
        Tracker(2, 0.6),
    )
    assert kb.percept_series(run, 2, "dist").values.tolist() == [6.0, 7.0, 8.0, 9.0]
    snaps = kb.snapshots(run, tracker=1)
    assert len(snaps) == 6 and snaps[0] == Snapshot(
        0.0, (3, 4), (1.0, 1.0), 0.2, ((1.0, 0.8), (1.1, 0.9)), 1
    )


def test_runwriter_commits_what_it_holds_when_the_loop_fails(kb: KnowledgeBase) -> None:
    run = kb.begin_run(Run("a"))
    with pytest.raises(RuntimeError), kb.writer(run, every=100) as writer:
        writer.add(0.0, trackers=[Tracker(1, 0.0)], percepts=[Percept(1, 0.0, "dist", 1.0)])
        raise RuntimeError("the simulator broke")
    assert kb.counts()["percepts"] == 1


def test_frames_keep_the_scan_as_float32(kb: KnowledgeBase) -> None:
    run = kb.begin_run(Run("loop5.log"))
    ranges = np.linspace(0.5, 8.0, 181).astype("<f4")
    frame = FrameRecord(0.1, (1.0, 2.0, 0.5), (1.1, 2.1, 0.4), 0.2, -0.4, ranges.tobytes())
    kb.assert_frames(run, [frame])
    (back,) = kb.frames(run)
    assert back == frame
    assert np.array_equal(np.frombuffer(back.ranges, dtype="<f4"), ranges)
    with pytest.raises(KnowledgeBaseError, match="must be float32 bytes, actual length: 3"):
        kb.assert_frames(run, [FrameRecord(0.2, (0, 0, 0), (0, 0, 0), 0, 0, b"abc")])


def test_actions_read_in_the_papers_notation(kb: KnowledgeBase) -> None:
    (action_id,) = kb.assert_actions([_action()])
    (back,) = kb.actions()
    assert back == _action().__class__(**{**_action().__dict__, "id": action_id})
    columns, rows = kb.query("SELECT d, c, h, utility FROM v_actions")
    assert columns == ["d", "c", "h", "utility"]
    assert rows == [
        (
            "dist(tau) down, -delta > 0.19",
            "dist >= 0.43, angle <= 132",
            "drive = 0.2 m/s, turn = 0 rad/s",
            pytest.approx(_action().utility),
        )
    ]
    assert kb.actions(percept="angle") == ()
    _, on_dist = kb.query("SELECT action_id FROM v_actions WHERE percept = 'dist'")
    assert on_dist == [(action_id,)]


def test_constraint_with_unknown_operator_writes_no_action(kb: KnowledgeBase) -> None:
    bad = _action()
    object.__setattr__(bad.context.constraints[0], "op", "<")  # past Constraint's own check
    with pytest.raises(KnowledgeBaseError) as error:
        kb.assert_actions([_action(), bad])
    assert str(error.value) == (
        "a constraint's operator must be one of ('<=', '>='), actual value: '<' "
        "in constraint 0 of action 1 of the batch (dist down)"
    )
    with pytest.raises(KnowledgeBaseError, match="an action's precision must be finite"):
        kb.assert_actions([_action(precision=math.nan)])
    assert kb.counts()["actions"] == 0 and kb.counts()["constraints"] == 0


@pytest.mark.parametrize("percept", ["nonsense", "loc", "supp"])
def test_a_context_constrains_scalar_percepts_only(kb: KnowledgeBase, percept: str) -> None:
    bad = Action(
        Description("dist", Behaviour.DOWN, 0.19),
        Context((Constraint("dist", ">=", 0.43), Constraint(percept, "<=", 1.0))),
        ControlLaw(0.2, 0.0),
    )
    with pytest.raises(KnowledgeBaseError) as error:
        kb.assert_actions([_action(), bad])
    assert str(error.value) == (
        "a constraint's percept must be a scalar percept, one of ('angle', 'dist', 'head'), "
        f"actual value: {percept!r} in constraint 1 of action 1 of the batch (dist down)"
    )
    assert kb.counts()["actions"] == 0 and kb.counts()["constraints"] == 0


def _shape_world(kb: KnowledgeBase) -> tuple[int, tuple[int, ...], int]:
    run = kb.begin_run(Run("recycle-bin"))
    kb.assert_trackers(run, [Tracker(1, 0.0, 5.0, EndReason.END_OF_RUN), Tracker(2, 1.0)])
    views = tuple(
        SituatedView(1, 0.1 * i, (1.0, 2.0 + i), 0.5, (0, 1, 2), (1.5, 2.5, 8.0)) for i in range(3)
    )
    shape_ids = kb.assert_shapes(run, [Shape(1, views, 0.01), Shape(2, (), 0.2)])
    (concept,) = kb.assert_concepts([Concept("shape", shape_ids[0], 0.02)])
    return run, shape_ids, concept


def test_shapes_concepts_labels(kb: KnowledgeBase) -> None:
    run, shape_ids, concept = _shape_world(kb)
    shapes = kb.shapes(run)
    assert [s.id for s in shapes] == list(shape_ids)
    assert shapes[0].views[2] == SituatedView(1, 0.2, (1.0, 4.0), 0.5, (0, 1, 2), (1.5, 2.5, 8.0))
    assert kb.concepts() == (Concept("shape", shape_ids[0], 0.02, id=concept),)
    kb.assert_memberships(
        [Membership(shape_ids[0], concept, 0.0), Membership(shape_ids[1], concept, 0.015)]
    )
    kb.assert_memberships([Membership(shape_ids[1], concept, 0.012)])  # re-measured
    assert kb.memberships(concept) == (
        Membership(shape_ids[0], concept, 0.0),
        Membership(shape_ids[1], concept, 0.012),
    )
    kb.assert_labels([Label("recycle-bin", concept)])
    assert kb.label("recycle-bin") == Label("recycle-bin", concept)
    with pytest.raises(UnknownNameError) as error:
        kb.label("recycle-bn")
    assert str(error.value) == "no concept is labelled recycle-bn; did you mean recycle-bin?"
    _, rows = kb.query("SELECT labels, members, max_distance FROM v_concepts")
    assert rows == [("recycle-bin", 2, 0.012)]
    _, rows = kb.query("SELECT tracker, label FROM v_trackers ORDER BY tracker")
    assert rows == [(1, "recycle-bin"), (2, "recycle-bin")]
    with pytest.raises(KnowledgeBaseError, match="a label must name a stored concept"):
        kb.assert_labels([Label("chair", 99)])
    with pytest.raises(KnowledgeBaseError, match="tracker 9 does not exist"):
        kb.assert_shapes(run, [Shape(9, (), 0.1)])


def test_labels_record_their_source(kb: KnowledgeBase) -> None:
    _, _, concept = _shape_world(kb)
    kb.assert_labels([Label("recycle-bin", concept, "truth"), Label("bin", concept)])
    assert kb.label("recycle-bin").source == "truth"
    assert kb.label("bin").source == "experimenter"
    _, rows = kb.query("SELECT labels, label_sources FROM v_concepts")
    assert sorted(rows[0][0].split(", ")) == ["bin", "recycle-bin"]
    assert sorted(rows[0][1].split(", ")) == ["experimenter", "truth"]
    with pytest.raises(
        KnowledgeBaseError, match="a label's source must be one of experimenter, truth"
    ):
        Label("x", concept, "guess")


def test_places_are_named_points(kb: KnowledgeBase) -> None:
    kb.assert_places([Place("center", 3.0, 2.0), Place("door", 0.5, 4.0)])
    kb.assert_places([Place("center", 3.5, 2.0)])
    assert kb.places() == (Place("center", 3.5, 2.0), Place("door", 0.5, 4.0))
    assert kb.place("door").point == (0.5, 4.0)
    with pytest.raises(UnknownNameError, match="no place is called centre; did you mean center"):
        kb.place("centre")
    with pytest.raises(KnowledgeBaseError, match="a place's y must be finite, actual value: nan"):
        kb.assert_places([Place("nowhere", 1.0, math.nan)])


def test_goals_keep_their_compiled_form(kb: KnowledgeBase) -> None:
    goal = PerceptGoal("recycle-bin", "label", "loc", "within", (3.0, 2.0), 0.15)
    goal_id = kb.assert_goal("place recycle-bin at center", [goal])
    stored = kb.goal(goal_id)
    assert (stored.text, stored.compiled) == ("place recycle-bin at center", (goal,))
    other = kb.assert_goal("anything", {"and": [1, 2]})
    assert kb.goal(other).compiled == {"and": [1, 2]}
    with pytest.raises(UnknownNameError, match="no goal 99"):
        kb.goal(99)


def _plan() -> Plan:
    return Plan(
        "place recycle-bin at center",
        PlanStatus.RUNNING,
        (
            PlanStep("goal", "loc(tau_recycle-bin) within 0.15 of (3, 2)", t_start=0.0),
            PlanStep("subgoal", "dist(tau) <= 0.3", parent=0, order=1),
            PlanStep("action", "approach", parent=0, order=0, data={"action": 1}),
            PlanStep("simulate", "reaches it in 4 s", parent=2, order=0, t_start=0.5, t_end=4.5),
        ),
    )


def test_plans_are_trees_in_order(kb: KnowledgeBase) -> None:
    goal_id = kb.assert_goal("place recycle-bin at center", [])
    plan_id = kb.assert_plan(_plan(), goal_id=goal_id)
    assert kb.plan(plan_id) == Plan(_plan().goal, PlanStatus.RUNNING, _plan().steps, id=plan_id)
    kb.update_plan(
        plan_id,
        status=PlanStatus.FAILED,
        reason="the bin did not move",
        steps=[PlanStep("fail", "no progress for 5 s", parent=1)],
    )
    plan = kb.plan(plan_id)
    assert (plan.status, plan.reason, plan.steps[4].parent) == (
        PlanStatus.FAILED,
        "the bin did not move",
        1,
    )
    _, rows = kb.query(
        "SELECT step, depth, kind FROM v_plan_trace WHERE plan_id = :p ORDER BY path",
        {"p": plan_id},
    )
    # depth first, siblings by their order: the action (order 0) before the subgoal (order 1)
    assert rows == [
        (0, 0, "goal"),
        (2, 1, "action"),
        (3, 2, "simulate"),
        (1, 1, "subgoal"),
        (4, 2, "fail"),
    ]
    with pytest.raises(KnowledgeBaseError, match="must form a tree, actual cycle through steps"):
        kb.assert_plan(
            Plan(
                "g", PlanStatus.FAILED, (PlanStep("a", "x", parent=1), PlanStep("b", "y", parent=0))
            )
        )
    with pytest.raises(
        KnowledgeBaseError, match=r"another step of the plan \(0\.\.0\), actual value: 0"
    ):
        kb.assert_plan(Plan("g", PlanStatus.FAILED, (PlanStep("a", "x", parent=0),)))
    with pytest.raises(UnknownNameError, match="no plan 999"):
        kb.plan(999)


def test_plan_trace_sorts_any_order(kb: KnowledgeBase) -> None:
    orders = (1_000_000, 999_999, 5, 2**31 - 1, 0)
    steps = (PlanStep("goal", "g"), *(PlanStep("try", str(o), parent=0, order=o) for o in orders))
    plan_id = kb.assert_plan(Plan("g", PlanStatus.RUNNING, steps))
    _, rows = kb.query(
        "SELECT summary FROM v_plan_trace WHERE plan_id = :p AND depth = 1 ORDER BY path",
        {"p": plan_id},
    )
    assert [int(summary) for (summary,) in rows] == sorted(orders)
    for order in (-1, 2**31, 1.5):
        with pytest.raises(KnowledgeBaseError) as error:
            kb.assert_plan(Plan("h", PlanStatus.RUNNING, (PlanStep("goal", "h", order=order),)))  # type: ignore[arg-type]
        assert re.fullmatch(
            f"a step's order must be an integer in 0\\.\\.2147483647, actual value: {order!r} "
            r"in step 0 of plan \d+ \(goal: h\)",  # PostgreSQL's ids are not rolled back
            str(error.value),
        )
    with pytest.raises(KnowledgeBaseError, match="a step's order must be an integer"):
        kb.update_plan(plan_id, steps=[PlanStep("try", "x", parent=0, order=-3)])
    assert len(kb.plan(plan_id).steps) == len(steps) and len(kb.plans()) == 1


def test_query_is_read_only(kb: KnowledgeBase) -> None:
    run = kb.begin_run(Run("a"))
    kb.record_batch(run, trackers=[Tracker(1, 0.0)], percepts=_stream(3, (1,)))
    before = kb.counts()
    for sql in (
        "DELETE FROM percepts",
        "UPDATE trackers SET started = 5",
        "INSERT INTO places (name, x, y) VALUES ('x', 1, 2)",
        "DROP TABLE percepts",
        "CREATE TABLE junk (a INTEGER)",
    ):
        with pytest.raises(
            ReadOnlyError, match="^user SQL is read-only, and this statement writes: "
        ):
            kb.query(sql)
    assert kb.counts() == before
    assert kb.trackers(run) == (Tracker(1, 0.0),)


def test_query_reports_bad_sql_on_one_line(kb: KnowledgeBase) -> None:
    with pytest.raises(KnowledgeBaseError) as error:
        kb.query("SELEC * FROM percepts")
    assert str(error.value).startswith("invalid SQL: ")
    assert "SELEC" in str(error.value) and "\n" not in str(error.value)
    with pytest.raises(KnowledgeBaseError, match="invalid SQL: .*no_such_table"):
        kb.query("SELECT * FROM no_such_table")
    with pytest.raises(KnowledgeBaseError, match="the SQL must not be empty"):
        kb.query("  ")


def test_query_binds_parameters(kb: KnowledgeBase) -> None:
    run = kb.begin_run(Run("a"))
    kb.record_batch(run, trackers=[Tracker(1, 0.0)], percepts=_stream(5, (1,)))
    columns, rows = kb.query(
        "SELECT t, value FROM v_percepts WHERE tracker = :k AND name = :n AND t >= :t0 ORDER BY t",
        {"k": 1, "n": "dist", "t0": 0.25},
    )
    assert columns == ["t", "value"]
    assert rows == [(0.3, pytest.approx(0.8)), (0.4, pytest.approx(0.9))]


def test_counts_cover_every_table(kb: KnowledgeBase) -> None:
    run = kb.begin_run(Run("a"))
    kb.record_batch(run, trackers=[Tracker(1, 0.0)], percepts=_stream(2, (1,)))
    counts = kb.counts()
    assert list(counts) == list(TABLES)
    assert (counts["runs"], counts["trackers"], counts["percepts"], counts["meta"]) == (1, 1, 10, 2)
    assert kb.schema_version == SCHEMA_VERSION


def test_another_schema_version_is_refused(kb_url: str) -> None:
    KnowledgeBase.open(kb_url).close()
    engine = create_engine(kb_url)
    with engine.begin() as conn:
        conn.execute(text("UPDATE meta SET value = '999' WHERE key = 'schema_version'"))
    engine.dispose()
    with pytest.raises(SchemaVersionError) as error:
        KnowledgeBase.open(kb_url)
    assert f"has schema version 999, this program reads version {SCHEMA_VERSION};" in str(
        error.value
    )
    assert "never migrated silently" in str(error.value)


def test_a_foreign_database_is_refused(kb_url: str) -> None:
    engine = create_engine(kb_url)
    with engine.begin() as conn:
        conn.execute(text("CREATE TABLE customers (id INTEGER PRIMARY KEY)"))
    engine.dispose()
    with pytest.raises(KnowledgeBaseError, match=r"holds tables \(customers\) but no meta table"):
        KnowledgeBase.open(kb_url)


def test_sqlite_connections_are_wal_with_foreign_keys(tmp_path) -> None:
    with KnowledgeBase.open(f"sqlite:///{tmp_path / 'kb.db'}") as kb, kb.engine.connect() as conn:
        assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
        assert conn.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1
        assert conn.exec_driver_sql("PRAGMA busy_timeout").scalar() >= 1000


def test_missing_file_is_not_created_when_reading(tmp_path) -> None:
    path = tmp_path / "none.db"
    with pytest.raises(KnowledgeBaseError, match="no knowledge base at .*none.db"):
        KnowledgeBase.open(f"sqlite:///{path}", create=False)
    assert not path.exists()


def test_in_memory_knowledge_base_works_and_stays_read_only() -> None:
    with KnowledgeBase.open("sqlite://") as kb:
        run = kb.begin_run(Run("a"))
        kb.record_batch(run, trackers=[Tracker(1, 0.0)], percepts=_stream(2, (1,)))
        with pytest.raises(ReadOnlyError):
            kb.query("DELETE FROM percepts")
        assert kb.query("SELECT COUNT(*) FROM percepts")[1] == [(10,)]
        kb.assert_places([Place("center", 1.0, 1.0)])  # writable again after the query
        assert kb.place("center") == Place("center", 1.0, 1.0)


def test_bad_urls_are_one_clear_error() -> None:
    with pytest.raises(KnowledgeBaseError, match="not a database URL: 'no url'"):
        KnowledgeBase.open("no url")
    with pytest.raises(KnowledgeBaseError) as error:
        KnowledgeBase.open("nosuchdb://somewhere/x")
    assert str(error.value) == (
        "cannot open the knowledge base at nosuchdb://somewhere/x: "
        "Can't load plugin: sqlalchemy.dialects:nosuchdb"
    )
    with pytest.raises(KnowledgeBaseError) as error:
        KnowledgeBase.open("mysql+nosuchdriver://u@h/x")
    assert "PostgreSQL" not in str(error.value)
    with pytest.raises(KnowledgeBaseError) as error:
        KnowledgeBase.open("postgresql+nosuchdriver://u@h/x")
    assert str(error.value) == (
        "cannot open the knowledge base at postgresql+nosuchdriver://u@h/x: Can't load plugin: "
        "sqlalchemy.dialects:postgresql.nosuchdriver (for PostgreSQL: pip install 'ontogeny[postgres]')"
    )


def test_json_refuses_nan_naming_the_key(kb: KnowledgeBase) -> None:
    with pytest.raises(KnowledgeBaseError) as error:
        kb.begin_run(Run("a", params={"seconds": 10, "noise": {"sigma": [0.1, math.nan]}}))
    assert str(error.value) == (
        "a run's params must be JSON without NaN or infinity, actual value: "
        "['noise']['sigma'][1] = nan"
    )
    with pytest.raises(KnowledgeBaseError) as error:
        kb.assert_plan(
            Plan("g", PlanStatus.RUNNING, (PlanStep("goal", "g", data={"cost": math.inf}),))
        )
    assert str(error.value) == (
        "the data of step 0 of plan 1 (goal: g) must be JSON without NaN or infinity, "
        "actual value: ['cost'] = inf"
    )
    with pytest.raises(KnowledgeBaseError, match="must be JSON, Object of type set"):
        kb.begin_run(Run("a", params={"s": {1}}))
    assert kb.counts()["runs"] == 0 and kb.counts()["plans"] == 0


def test_docstring_examples_run() -> None:
    import doctest

    import kb.store

    assert doctest.testmod(kb.store).failed == 0


_finite_floats = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)


@st.composite
def _series_sets(draw: st.DrawFn) -> list[Percept]:
    out = []
    for subject in (None, 1, 2):
        for name in ("angle", "dist", "head", "loc", "supp"):
            for i in range(draw(st.integers(0, 6))):
                if name == "loc":
                    value = (draw(_finite_floats), draw(_finite_floats))
                elif name == "supp":
                    value = tuple(draw(st.lists(st.integers(0, 180), max_size=8)))
                else:
                    value = draw(_finite_floats)
                out.append(Percept(subject, draw(st.floats(0, 1e3)) + 2e3 * i, name, value))
    return draw(st.permutations(out))


@settings(max_examples=25, deadline=None)
@given(stream=_series_sets())
def test_any_stream_comes_back_series_by_series(stream: list[Percept]) -> None:
    with KnowledgeBase.open("sqlite://") as kb:
        run = kb.begin_run(Run("a"))
        kb.record_batch(run, trackers=[Tracker(1, 0.0), Tracker(2, 0.0)], percepts=stream)
        for subject in (None, 1, 2):
            for name in ("angle", "dist", "head", "loc", "supp"):
                expected = sorted(
                    (p for p in stream if p.subject == subject and p.name == name),
                    key=lambda p: p.t,
                )
                assert list(kb.percept_series(run, subject, name).percepts()) == expected


def test_a_concepts_rho_is_stored_and_checked(kb: KnowledgeBase) -> None:
    """The ratio rule's bound goes in and out with its concept (None: Eq 10 alone), and is shown
    by v_concepts; a rho that is not a positive number is one clear error."""
    run, shape_ids, plain = _shape_world(kb)
    (bounded,) = kb.assert_concepts([Concept("shape", shape_ids[1], 6e-5, rho=1.9)])
    assert kb.concepts() == (
        Concept("shape", shape_ids[0], 0.02, id=plain),
        Concept("shape", shape_ids[1], 6e-5, id=bounded, rho=1.9),
    )
    _, rows = kb.query("SELECT concept_id, rho FROM v_concepts ORDER BY concept_id")
    assert rows == [(plain, None), (bounded, 1.9)]
    with pytest.raises(RecordError, match="a concept's rho must be positive, actual value: 0.0"):
        Concept("shape", shape_ids[1], 6e-5, rho=0.0)
    with pytest.raises(RecordError, match="a concept's rho"):
        Concept("shape", shape_ids[1], 6e-5, rho=math.nan)
