"""Motor babbling: the paper's command set, held, seeded."""

from __future__ import annotations

import numpy as np
import pytest

from grounding.actions.babbling import DRIVES, TURNS, Babbler
from sim.sensors import TICK


def commands(babbler: Babbler, seconds: float) -> list[tuple[float, float]]:
    return [(c.drive, c.turn) for c in (babbler.at(k * TICK) for k in range(round(seconds / TICK)))]


def test_held_for_hold_seconds_and_drawn_from_the_set() -> None:
    cmds = commands(Babbler(3, hold=1.0), 60.0)
    for k in range(0, 600, 10):
        assert len(set(cmds[k : k + 10])) == 1  # ten ticks of 0.1 s share one command
    assert {d for d, _ in cmds} <= set(DRIVES) and {w for _, w in cmds} <= set(TURNS)
    # All nine pairs turn up in a minute, and commands do change.
    assert len(set(cmds)) == 9
    assert sum(cmds[k] != cmds[k - 10] for k in range(10, 600, 10)) > 30


def test_same_seed_same_commands_other_seed_other() -> None:
    assert commands(Babbler(11), 30.0) == commands(Babbler(11), 30.0)
    assert commands(Babbler(11), 30.0) != commands(Babbler(12), 30.0)
    assert commands(Babbler(np.random.default_rng(11)), 30.0) == commands(Babbler(11), 30.0)


def test_other_hold_and_set() -> None:
    cmds = commands(Babbler(0, hold=0.5, drives=(0.1,), turns=(0.0, 1.0)), 10.0)
    assert {d for d, _ in cmds} == {0.1}
    for k in range(0, 100, 5):
        assert len(set(cmds[k : k + 5])) == 1


def test_bad_hold() -> None:
    with pytest.raises(ValueError, match="hold must be positive, actual value: 0"):
        Babbler(0, hold=0)
