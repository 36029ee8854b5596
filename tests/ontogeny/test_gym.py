"""``ontogeny.gym``: the registered environments pass Gymnasium's checker, repeat by seed, and the control laws reach the face goal."""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from grounding.actions.control_law import ControlLawDriver  # noqa: E402
from ontogeny.gym import ENV_IDS, MAX_STEPS  # noqa: E402
from planner.paper_actions import TURN_LEFT_OF, TURN_RIGHT_OF  # noqa: E402


@pytest.mark.parametrize("env_id", sorted(ENV_IDS.values()))
def test_check_env_passes(env_id):
    env = gymnasium.make(env_id, render_mode="rgb_array")
    with __import__("warnings").catch_warnings():
        __import__("warnings").simplefilter("error")  # a checker's warning fails the test
        check_env(env.unwrapped, skip_render_check=False)
    frame = env.unwrapped.render()
    assert frame.shape == (200, 300, 3) and frame.dtype == np.uint8
    assert ((frame == (60, 90, 200)).all(axis=2)).sum() > 100  # the robot's disc is drawn


def _episode(seed: int, steps: int = 25):
    env = gymnasium.make("Ontogeny/Face-v0")
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    trace = [obs]
    for _ in range(steps):
        action = rng.uniform([-0.2, -0.4], [0.2, 0.4]).astype(np.float32)
        obs, reward, *_, info = env.step(action)
        trace.append({**obs, "reward": np.float32(reward)})
    return trace, info


def test_the_same_seed_gives_the_same_episode():
    a, info_a = _episode(7)
    b, info_b = _episode(7)
    c, _ = _episode(8)
    for x, y in zip(a, b, strict=True):
        for key in x:
            np.testing.assert_array_equal(x[key], y[key])
    assert info_a["truth_robot"] == info_b["truth_robot"]
    assert not np.array_equal(a[0]["object"], c[0]["object"])  # another seed, another bin


def test_a_random_policy_stays_in_the_spaces_and_is_scored():
    env = gymnasium.make("Ontogeny/Approach-v0")
    env.action_space.seed(0)
    obs, info = env.reset(seed=1)
    assert obs["object"][0] == 1.0 and 2.5 < obs["object"][2] < 3.1  # the bin ahead, 2.8 m
    for _ in range(60):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        assert -1.0 <= reward <= 0.0
        if terminated or truncated:
            break
    assert set(info) >= {"truth_robot", "truth_objects", "truth_error", "own_error"}
    assert "recycle-bin" in info["truth_objects"]


def test_the_learned_control_laws_reach_the_face_goal():
    env = gymnasium.make("Ontogeny/Face-v0")
    core = env.unwrapped
    _, info = env.reset(seed=0)
    assert info["truth_error"] > 20  # the bin starts 46 degrees to the left
    terminated = False
    for _ in range(MAX_STEPS["face"]):
        angle = core.own_value()
        action = TURN_RIGHT_OF if angle > 90 else TURN_LEFT_OF  # Figure 5's action I, its mirror
        law = ControlLawDriver(action, core.tracker, goal=90.0)
        command = law.command(core.percepts)
        _, reward, terminated, truncated, info = env.step(np.array([command.drive, command.turn]))
        if terminated or truncated:
            break
    assert terminated and reward == 0.0
    assert info["own_error"] == 0.0 and info["truth_error"] == 0.0  # |angle - 90| < 10, truly
    assert info["t"] < 4.0 + 5.0
