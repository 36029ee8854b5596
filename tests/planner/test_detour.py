"""A detour for a push with no pose behind the object that fits: the bin pushed past a pillar's
corner, its last push's poses all in the pillar (the goal suite's dev l-hall, seed 1)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from kb.ontology import PerceptGoal
from planner.ablation import ENV
from planner.execute import DETOURS, Executor
from planner.navigate import FreeSpace
from planner.outcome import Outcome, Stop
from planner.paper_actions import PUSH
from planner.pose_simulation import DiscPredictor, simulate_poses
from planner.reposition import DETOUR_RINGS, NoPushPose, detour, fits_at
from sim.sensors import Pose
from tests.planner.test_execute import _Trace
from tests.planner.test_route import _Grid

LOC, SIZE, TARGET = (4.30, 1.68), 0.26, (4.9, 1.5)
"""The bin beside the pillar's right face near its top, its target down to the right."""
ROBOT = Pose(4.09, 1.96, -0.92)


def _grid(pillar: bool = True) -> _Grid:
    grid = _Grid()
    if pillar:  # 0.4 x 0.4 m at (3.7, 1.5): x 3.5-3.9, y 1.3-1.7
        grid.log_odds[70:78, 26:34] = 2.0
    return grid


def _push_poses(grid: _Grid, loc, target, seed: int = 0):
    walls = FreeSpace.from_grid(grid)
    return simulate_poses(
        PUSH, ROBOT, loc, SIZE, target=target, band=0.25, predictor=DiscPredictor(),
        fits=fits_at(walls, loc, SIZE), rng=seed,
    )  # fmt: skip


def _actor(grid: _Grid, seed: int = 0) -> SimpleNamespace:
    situation = SimpleNamespace(loc=LOC, size=SIZE, pose=ROBOT, t=64.0, tracker=1, in_view=True)
    return SimpleNamespace(
        now=lambda: situation,
        loop=SimpleNamespace(perception=SimpleNamespace(grid=grid)),
        predictor=DiscPredictor(),
        rng=np.random.default_rng(seed),
        trace=_Trace(),
        root=0,
        detours=0,
    )


GOAL = PerceptGoal("recycle-bin", "label", "loc", "within", TARGET, 0.25)
LEAF = SimpleNamespace(action=PUSH, goal=GOAL, aim=None)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_push_whose_poses_are_all_in_a_pillar_goes_by_a_point_from_which_one_fits(seed):
    assert not _push_poses(_grid(), LOC, TARGET, seed).kept  # every pose behind it: the pillar
    assert _push_poses(_grid(pillar=False), LOC, TARGET, seed).kept  # the pillar is why
    point = detour(_actor(_grid(), seed), LEAF)
    assert point is not None
    assert min(abs(math.dist(point, LOC) - r) for r in DETOUR_RINGS) < 1e-9
    # Both pushes find poses: to the point, and on from it with the object there.
    assert _push_poses(_grid(), LOC, point, seed).kept
    assert _push_poses(_grid(), point, TARGET, seed).kept


def test_the_detour_is_taken_only_for_a_push_with_no_pose_at_most_twice_and_not_ablated(
    monkeypatch,
):
    monkeypatch.delenv(ENV, raising=False)
    actor = _actor(_grid())
    no_pose = NoPushPose(Outcome.UNREACHABLE, "none of 600 simulated poses ...", 3)
    leg = Executor._detour(actor, GOAL, LEAF, no_pose)
    assert leg is not None and leg.target != TARGET and leg.tolerance < GOAL.tolerance
    assert actor.detours == 1 and "first to" in actor.trace.steps[-1]
    other = Stop(Outcome.UNREACHABLE, "navigation ... got no nearer", 3)
    assert Executor._detour(_actor(_grid()), GOAL, LEAF, other) is None
    actor.detours = DETOURS
    assert Executor._detour(actor, GOAL, LEAF, no_pose) is None
    monkeypatch.setenv(ENV, "detour")
    assert Executor._detour(_actor(_grid()), GOAL, LEAF, no_pose) is None
