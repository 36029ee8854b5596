"""Action learning on hand-made babbling whose rules are known: thresholds, contexts, laws."""

from __future__ import annotations

import numpy as np
import pytest

from grounding.actions.action_data import Steps
from grounding.actions.contexts import search_context
from grounding.actions.learning import (
    ActionLearningError,
    label,
    learn_actions,
    parzen_threshold,
)
from grounding.actions.pushability import push_records
from kb.ontology import Behaviour, Description

DRIVES = np.array([-0.2, 0.0, 0.2])
TURNS = np.array([-0.4, 0.0, 0.4])


def synthetic_steps(
    n: int = 3000, seed: int = 0, heavy_share: float = 0.0
) -> tuple[Steps, list[str]]:
    """Babbling with the simulator's rules, simplified: turning moves angle by 23 degrees a step
    against the turn, driving changes dist by 0.2 cos(bearing) until contact at 0.2 m, and a
    push (contact, object ahead within 25 degrees, driving on) moves loc 0.2 m along the heading
    unless the object is heavy, which stalls the robot (it advances 0.2 m a step otherwise)."""
    rng = np.random.default_rng(seed)
    drive = DRIVES[rng.integers(3, size=n)]
    turn = TURNS[rng.integers(3, size=n)]
    angle0 = rng.uniform(10, 170, n)
    dist0 = np.where(rng.random(n) < 0.25, rng.uniform(0.19, 0.22, n), rng.uniform(0.22, 3.0, n))
    heading = rng.uniform(-np.pi, np.pi, n)
    angle1 = angle0 - turn / 0.4 * 23.0 + rng.normal(0, 1.5, n)
    angle1[(angle1 < 0) | (angle1 > 180)] = np.nan
    bearing = np.radians(angle0 - 90.0)
    dist1 = np.maximum(dist0 - drive * np.cos(bearing), 0.2) + rng.normal(0, 0.01, n)
    kinds = np.where(rng.random(n) < heavy_share, "crate", "bin")
    pushed = (dist0 <= 0.22) & (np.abs(angle0 - 90) < 25) & (drive > 0) & (turn == 0)
    moves = pushed & (kinds == "bin")
    loc0 = rng.uniform(0, 5, (n, 2))
    step = np.where(moves, 0.2, 0.0)[:, None] * np.column_stack((np.cos(heading), np.sin(heading)))
    loc1 = loc0 + step + rng.normal(0, 0.01, (n, 2))
    pose0 = np.column_stack((rng.uniform(0, 5, (n, 2)), heading))
    # The robot advances as it drives, except against a heavy object (it stalls).
    advance = np.where(pushed & (kinds != "bin"), 0.0, drive)[:, None]
    pose1 = pose0 + np.column_stack(
        (advance * np.cos(heading)[:, None], advance * np.sin(heading)[:, None], np.zeros((n, 1)))
    )
    steps = Steps(
        group=np.zeros(n, dtype=np.int64),
        tracker=np.arange(n, dtype=np.int64),
        t0=np.arange(n, dtype=np.float64),
        drive=drive,
        turn=turn,
        angle0=angle0,
        angle1=angle1,
        dist0=dist0,
        dist1=dist1,
        loc0=loc0,
        loc1=loc1,
        pose0=pose0,
        pose1=pose1,
        steps=n,
    )
    return steps, kinds.tolist()


def test_epsilon_is_the_first_minimum_of_the_parzen_density_above_zero():
    rng = np.random.default_rng(1)
    values = np.concatenate((rng.normal(0.0, 1.0, 2000), rng.normal(23.0, 2.0, 700)))
    t = parzen_threshold(values, "angle", Behaviour.UP)
    assert t.rule == "parzen-minimum"
    assert 4.0 < t.epsilon < 18.0
    assert t.density[np.searchsorted(t.grid, t.epsilon)] < t.density[0] / 10


def test_without_a_minimum_epsilon_is_one_sd_above_the_mean():
    values = np.abs(np.random.default_rng(2).normal(0.0, 0.05, 3000))
    t = parzen_threshold(values, "loc", Behaviour.DIR)
    assert t.rule == "mean+sd"
    assert t.epsilon == pytest.approx(values.mean() + values.std())


def test_too_few_distinct_deltas_is_a_clear_error():
    with pytest.raises(ActionLearningError, match="at least two different values"):
        parzen_threshold(np.zeros(10), "dist", Behaviour.UP)


def test_the_greedy_search_recovers_a_known_context_and_motor_constraint():
    rng = np.random.default_rng(3)
    n = 4000
    u = np.column_stack((DRIVES[rng.integers(3, size=n)], TURNS[rng.integers(3, size=n)]))
    dist = rng.uniform(0.2, 3.0, n)
    angle = rng.uniform(0, 180, n)
    truth = (u[:, 0] >= 0.2) & (dist >= 0.5) & (angle >= 60) & (angle <= 120)
    labels = truth ^ (rng.random(n) < 0.03)
    result = search_context(
        {"angle": angle, "dist": dist}, {"angle": angle, "dist": dist}, u, labels
    )
    bounds = {(c.percept, c.op): c.value for c in result.context.constraints}
    assert bounds[("dist", ">=")] == pytest.approx(0.5, abs=0.06)
    assert bounds[("angle", ">=")] == pytest.approx(60, abs=6)
    assert bounds[("angle", "<=")] == pytest.approx(120, abs=6)
    assert [str(c) for c in result.motor] == ["drive >= 0.2"]
    assert result.figures.utility > 0.85
    # each round raised U
    utilities = [u for _, u in result.rounds]
    assert all(b > a for a, b in zip(utilities, utilities[1:], strict=False))


def test_the_five_actions_with_figure_5s_signs_and_contexts():
    steps, _ = synthetic_steps()
    learning = learn_actions(steps)
    turn_up = learning.find("angle", "up").action.control_law
    turn_down = learning.find("angle", "down").action.control_law
    assert (turn_up.drive, turn_up.turn) == (0.0, -0.4)
    assert (turn_down.drive, turn_down.turn) == (0.0, 0.4)
    closer = learning.find("dist", "down")
    assert (closer.action.control_law.drive, closer.action.control_law.turn) == (0.2, 0.0)
    assert any(c.percept == "dist" and c.op == ">=" for c in closer.action.context.constraints)
    away = learning.find("dist", "up").action.control_law
    assert (away.drive, away.turn) == (-0.2, 0.0)
    push = learning.find("loc", "dir")
    assert (push.action.control_law.drive, push.action.control_law.turn) == (0.2, 0.0)
    bounds = {(c.percept, c.op): c.value for c in push.action.context.constraints}
    assert 0.2 <= bounds[("dist", "<=")] <= 0.3
    assert bounds.get(("angle", ">="), 0) <= 90 <= bounds.get(("angle", "<="), 180)
    assert push.action.description.direction == "head"
    assert push.action.description.epsilon_prime is not None
    assert push.rate == pytest.approx(0.2, abs=0.03)
    law = learning.find("angle", "up").driver(tracker=3, goal=90.0)
    assert law.rate == pytest.approx(23.0, abs=2.0) and law.tracker == 3
    assert all(a.utility >= 0.5 for a in learning.actions)


def test_labels_follow_q_b():
    steps, _ = synthetic_steps(200)
    up = label(steps, Description("angle", Behaviour.UP, 12.0))
    assert np.array_equal(up, np.nan_to_num(steps.angle1 - steps.angle0, nan=0.0) > 12.0)


def test_no_samples_is_a_clear_error_and_nothing_moving_is_an_empty_result():
    steps, _ = synthetic_steps(100)
    with pytest.raises(ActionLearningError, match="no babble step began with a tracked object"):
        learn_actions(steps.take(np.zeros(len(steps), dtype=bool)))
    still = steps.take(np.ones(len(steps), dtype=bool))
    rng = np.random.default_rng(0)
    still = Steps(
        **{
            **{
                k: getattr(still, k)
                for k in ("group", "tracker", "t0", "drive", "turn", "pose0", "pose1")
            },
            "angle0": still.angle0,
            "angle1": still.angle0 + rng.normal(0, 0.5, len(still)),
            "dist0": still.dist0,
            "dist1": still.dist0 + rng.normal(0, 0.005, len(still)),
            "loc0": still.loc0,
            "loc1": still.loc0 + rng.normal(0, 0.002, (len(still), 2)),
        },
        steps=still.steps,
    )
    learning = learn_actions(still)
    assert learning.actions == ()
    assert learning.dropped and all(d.reason for d in learning.dropped)


def test_pushability_per_kind_separates_the_heavy_objects():
    steps, kinds = synthetic_steps(4000, seed=4, heavy_share=0.3)
    push = learn_actions(steps).find("loc", "dir")
    records = {r.subject: r for r in push_records(steps, push.action, kinds, source="truth")}
    assert records["crate"].pushes >= 10 and records["bin"].pushes >= 10
    assert records["crate"].moved_share <= 0.1
    assert records["bin"].moved_share >= 0.8
    with pytest.raises(ActionLearningError, match="one key per sample"):
        push_records(steps, push.action, kinds[:-1])


def _chain(heavy: bool, steps_n: int = 3) -> Steps:
    """One tracker pushed for ``steps_n`` consecutive 1 s steps: a bin moves with the robot, a
    heavy object stalls it; the snapshot centre of the heavy one shifts 0.12 m a step anyway."""
    t0 = np.arange(steps_n, dtype=np.float64)
    heading = np.zeros(steps_n)
    robot_x = np.arange(steps_n + 1) * (0.0 if heavy else 0.2)
    object_x = np.arange(steps_n + 1) * (0.12 if heavy else 0.2) + 0.4
    pose = lambda x: np.column_stack((x, np.zeros(steps_n), heading))  # noqa: E731
    return Steps(
        group=np.zeros(steps_n, dtype=np.int64),
        tracker=np.full(steps_n, 7, dtype=np.int64),
        t0=t0,
        drive=np.full(steps_n, 0.2),
        turn=np.zeros(steps_n),
        angle0=np.full(steps_n, 90.0),
        angle1=np.full(steps_n, 90.0),
        dist0=np.full(steps_n, 0.2),
        dist1=np.full(steps_n, 0.2),
        loc0=np.column_stack((object_x[:-1], np.zeros(steps_n))),
        loc1=np.column_stack((object_x[1:], np.zeros(steps_n))),
        pose0=pose(robot_x[:-1]),
        pose1=pose(robot_x[1:]),
        steps=steps_n,
    )


def test_consecutive_push_steps_are_one_episode_judged_against_the_robots_own_motion():
    from grounding.actions.pushability import push_episodes
    from kb.ontology import Action, Context, ControlLaw

    push = Action(
        Description("loc", Behaviour.DIR, 0.1, direction="head", epsilon_prime=0.3),
        Context(),
        ControlLaw(0.2, 0.0),
    )
    bin_ = push_episodes(_chain(heavy=False), push)
    assert len(bin_) == 1 and bin_.steps.tolist() == [3] and bin_.moved.tolist() == [True]
    assert bin_.object_along[0] == pytest.approx(0.6) and bin_.robot_along[0] == pytest.approx(0.6)
    # The heavy object's snapshot centre drifted 0.36 m along the heading (q_b holds on each
    # step), but the robot stalled: not moved.
    heavy = push_episodes(_chain(heavy=True), push)
    assert heavy.moved.tolist() == [False]
    assert label(_chain(heavy=True), push.description).all()
    records = push_records(_chain(heavy=True), push, ["crate"] * 3)
    assert [(r.subject, r.pushes, r.moved) for r in records] == [("crate", 1, 0)]


def test_a_push_episode_does_not_join_steps_across_a_tick_without_loc():
    """A crate, stalled, re-matched to another concept in its second step: loc(tau) is not
    perceived at 2 s (``grounding.shapes.object_pose``), and is 0.3 m further on in the new frame from
    then on. Joined across 2 s, the first step's start and the last step's end would differ by
    the frames' offset, a push; split there, neither episode moved."""
    from dataclasses import replace

    from grounding.actions.pushability import push_episodes
    from kb.ontology import Action, Context, ControlLaw

    push = Action(
        Description("loc", Behaviour.DIR, 0.1, direction="head", epsilon_prime=0.3),
        Context(),
        ControlLaw(0.2, 0.0),
    )
    steps = _chain(heavy=True, steps_n=4)
    loc0 = np.column_stack((np.array([0.4, 0.4, np.nan, 0.7]), np.zeros(4)))
    loc1 = np.column_stack((np.array([0.4, np.nan, 0.7, 0.7]), np.zeros(4)))
    steps = replace(steps, loc0=loc0, loc1=loc1)
    episodes = push_episodes(steps, push)
    assert episodes.first.tolist() == [0, 3] and episodes.last.tolist() == [0, 3]
    assert episodes.moved.tolist() == [False, False]


def test_the_stopping_test_adds_a_small_real_window_and_no_bound_on_noise():
    """An angle window that buys only a little U is kept when the samples it excludes really
    show the behaviour less often; a percept unrelated to the labels gets no bound."""
    rng = np.random.default_rng(5)
    n = 6000
    u = np.column_stack((DRIVES[rng.integers(3, size=n)], TURNS[rng.integers(3, size=n)]))
    angle = rng.uniform(0, 180, n)
    noise = rng.uniform(0.2, 3.0, n)
    # Driving shows the behaviour 95 % of the time ahead, 40 % beyond 30 degrees of the edges.
    ahead = (angle >= 30) & (angle <= 150)
    labels = (u[:, 0] >= 0.2) & (rng.random(n) < np.where(ahead, 0.95, 0.4))
    result = search_context(
        {"angle": angle, "dist": noise}, {"angle": angle, "dist": noise}, u, labels
    )
    bounds = {(c.percept, c.op): c.value for c in result.context.constraints}
    # U weighs recall too: the window sits at or outside the edges of the true one
    assert 15 <= bounds[("angle", ">=")] <= 35
    assert 145 <= bounds[("angle", "<=")] <= 165
    assert ("dist", ">=") not in bounds and ("dist", "<=") not in bounds
    gains = [b - a for (_, a), (_, b) in zip(result.rounds, result.rounds[1:], strict=False)]
    assert min(gains) < 0.01, "a window worth less than 0.01 of U is still added"


def test_the_push_gets_its_angle_window_when_loc_follows_the_object_not_its_visible_part():
    """With loc(tau) that stays put when the robot drives past an object beside it (Eq 14),
    III's context is Figure 5's: dist <= c and an angle window around 90. A loc that shifts
    by half the robot's travel there (the snapshot circle's centre) makes those steps look like
    pushes, and the window goes."""
    from dataclasses import replace

    steps, _ = synthetic_steps()
    push = learn_actions(steps).find("loc", "dir")
    bounds = {(c.percept, c.op): c.value for c in push.action.context.constraints}
    assert 0.2 <= bounds[("dist", "<=")] <= 0.3
    assert bounds[("angle", ">=")] <= 90 <= bounds[("angle", "<=")]
    assert bounds[("angle", "<=")] - bounds[("angle", ">=")] <= 70
    beside = (steps.dist0 <= 0.3) & (np.abs(steps.angle0 - 90) >= 25) & (steps.drive > 0)
    beside &= steps.turn == 0
    heading = np.column_stack((np.cos(steps.pose0[:, 2]), np.sin(steps.pose0[:, 2])))
    centre_like = replace(steps, loc1=steps.loc1 + (0.1 * beside)[:, None] * heading)
    push = learn_actions(centre_like).find("loc", "dir")
    assert not any(c.percept == "angle" for c in push.action.context.constraints)
