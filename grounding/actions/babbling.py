"""Motor babbling: the robot's own exploration, random commands each held for a fixed time.

The paper's set: drive in {-0.2, 0, 0.2} m/s times turn in {-0.4, 0, 0.4} rad/s, a new pair drawn
uniformly every ``hold`` seconds (default 1 s). Action learning reuses it; perception runs use it
to drive the robot.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from kb.errors import ConfigurationError
from sim.sensors import MotorCommand

if TYPE_CHECKING:
    from grounding.objects.percepts import Percepts

DRIVES = (-0.2, 0.0, 0.2)
TURNS = (-0.4, 0.0, 0.4)


class Babbler:
    """Random motor commands, each held for ``hold`` seconds; seeded, so reproducible.

    A driver of the closed loop (``grounding.loop.Driver``): ``command(percepts)`` answers for
    the tick's time, ``at(t)`` for any time. A new command is drawn the first time a time in a
    new hold period is asked for (period ``k`` covers ``[k * hold, (k + 1) * hold)``); the same
    seed and the same sequence of times give the same commands. It reads nothing else of the
    percepts: babbling is goal-free.

    >>> b = Babbler(0)
    >>> b.at(0.0) == b.at(0.9)
    True
    >>> b.at(0.0).drive in DRIVES and b.at(0.0).turn in TURNS
    True

    Args:
        rng_or_seed: a ``numpy.random.Generator`` or a seed (int or None).
        hold: seconds each command is held, > 0.
        drives: the forward speeds to draw from, m/s.
        turns: the turn rates to draw from, rad/s.
    """

    def __init__(
        self,
        rng_or_seed: np.random.Generator | int | None = None,
        hold: float = 1.0,
        drives: Sequence[float] = DRIVES,
        turns: Sequence[float] = TURNS,
    ) -> None:
        if not (math.isfinite(hold) and hold > 0):
            raise ConfigurationError(f"hold must be positive, actual value: {hold}")
        if not drives or not turns:
            raise ConfigurationError(
                f"drives and turns must be non-empty, actual values: drives={tuple(drives)}, "
                f"turns={tuple(turns)}"
            )
        self.rng = (
            rng_or_seed
            if isinstance(rng_or_seed, np.random.Generator)
            else np.random.default_rng(rng_or_seed)
        )
        self.hold = float(hold)
        self.drives = tuple(float(d) for d in drives)
        self.turns = tuple(float(w) for w in turns)
        self._period: int | None = None
        self._current = MotorCommand()

    def period(self, t: float) -> int:
        """The index of the hold period that contains time ``t``."""
        # The tolerance keeps t = 1.0000000001 - 1e-12 (float sums of TICK) in period 1.
        return math.floor(t / self.hold + 1e-9)

    def command(self, percepts: Percepts) -> MotorCommand:
        """The command to hold after the tick of ``percepts`` (the one in force at its time)."""
        return self.at(percepts.t)

    def at(self, t: float) -> MotorCommand:
        """The command in force at time ``t`` (s)."""
        k = self.period(t)
        if k != self._period:
            self._period = k
            drive = self.drives[int(self.rng.integers(len(self.drives)))]
            turn = self.turns[int(self.rng.integers(len(self.turns)))]
            self._current = MotorCommand(drive, turn)
        return self._current
