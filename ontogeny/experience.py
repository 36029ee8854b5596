"""The robot's experience: a body (the simulator or a recorded log) on the closed loop, and its truth.

The loop itself (body -> frame -> perception -> percepts -> driver -> command) is
``grounding.loop.ClosedLoop``; this module builds the bodies for ``perceive``, ``learn``, the demo
and the experiments, and hands the simulator's truth, when there is one, beside each tick to
evaluation. Perception and the drivers never see it.
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from grounding.actions.babbling import Babbler
from grounding.loop import ClosedLoop, Driver, Hold
from grounding.pipeline import Perception, PerceptionConfig, Percepts
from ontogeny.recording import Recording
from sim.replay import Replay
from sim.scenario import Scenario, load_scenario
from sim.sensors import STOP, TICK, Body, Pose, SensorFrame
from sim.world import Truth, World

DEFAULT_SECONDS = 60.0
"""How long a run in the simulator lasts when nobody says."""


@dataclass
class Experience:
    """A body, the perceiver of its stream, and the driver that drives it (the babbler unless told).

    Build one with ``Experience.in_world`` or ``Experience.from_log``; ``loop`` is the closed loop
    they run on, which the planner's executor may drive further with drivers of its own.
    """

    body: Body
    perception: Perception
    driver: Driver
    source: str
    seed: int | None
    first: SensorFrame
    scenario: Scenario | None = None
    loop: ClosedLoop = field(init=False)

    def __post_init__(self) -> None:
        self.loop = ClosedLoop(self.body, self.perception, self.first)

    @classmethod
    def in_world(
        cls,
        scenario: str | Scenario,
        *,
        seed: int | None = 0,
        babble_seed: int | None = None,
        config: PerceptionConfig | None = None,
        driver: Driver | None = None,
        world_options: Mapping[str, Any] | None = None,
    ) -> Experience:
        """Babble in a simulated scenario; the robot is given its start pose, as on a known map.

        Args:
            scenario: a name or path for ``sim.scenario.load_scenario``, or a ``Scenario``.
            seed: seeds the world's noise (and the babbling, unless ``babble_seed`` is given).
            babble_seed: seeds the babbler.
            config: the perception pipeline's settings.
            driver: a ``grounding.loop.Driver`` (``command(percepts) -> MotorCommand``) to drive
                the robot instead of the babbler (a held command, a control law).
            world_options: more keyword arguments for ``sim.world.World``.
        """
        scenario = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
        world = World(scenario, seed=seed, **dict(world_options or {}))
        first = world.frame  # the world resets itself, with this seed, when it is built
        perception = Perception(scenario.robot, config)
        driver = driver or Babbler(seed if babble_seed is None else babble_seed)
        return cls(world, perception, driver, scenario.name, seed, first, scenario)

    @classmethod
    def of(
        cls,
        scenario: str | Scenario,
        *,
        seed: int | None = 0,
        recording: Recording | None = None,
    ) -> Experience:
        """The body a command's options choose: the ``recording``'s replay when one is given
        (``from_recording``), else babbling in ``scenario`` with ``seed`` (``in_world``)."""
        if recording is not None:
            return cls.from_recording(recording)
        return cls.in_world(scenario, seed=seed)

    @classmethod
    def from_log(
        cls,
        path: str | Path,
        *,
        config: PerceptionConfig | None = None,
        fov: float | None = None,
        range_max: float | None = None,
    ) -> Experience:
        """Replay a recorded text log (``sim.replay``); its map frame is the first odometry pose.

        ``fov`` (degrees) and ``range_max`` (m) are the laser's layout where the format does
        not say it (None: 180 degrees and 8.183 m).
        """
        return cls.from_recording(Recording(Path(path), "log", fov, range_max), config=config)

    @classmethod
    def from_recording(
        cls, recording: Recording, *, config: PerceptionConfig | None = None
    ) -> Experience:
        """Replay a recorded log or ROS bag; its map frame is the first odometry pose."""
        replay = recording.body()
        first = replay.reset()
        odometry = first.odometry
        if recording.footprint is not None:  # the robot's body, masked
            config = config or PerceptionConfig()
            config = replace(
                config, self_mask=replace(config.self_mask, footprint=recording.footprint)
            )
        contents = getattr(replay, "contents", None)
        if contents is not None and not contents.has_odometry:
            # a laser-only bag: scan matching alone, each pose predicted by the last motion
            config = replace(config or PerceptionConfig(), motion_prior="constant-velocity")
        perception = Perception(Pose(odometry.x, odometry.y, odometry.theta), config)
        source = str(recording.path)
        return cls(replay, perception, Hold(STOP), source, None, first)  # a log obeys nobody

    @property
    def world(self) -> World | None:
        """The simulator, when the body is one (for evaluation and pictures only)."""
        return self.body if isinstance(self.body, World) else None

    def ticks(self, seconds: float | None = None) -> int:
        """How many ticks a run of ``seconds`` takes (a log: all its frames when None, else its
        frames up to ``seconds``, whatever its scan rate)."""
        if isinstance(self.body, Replay):
            frames = self.body.frames
            if seconds is None:
                return len(frames)
            return max(1, bisect_right([f.t for f in frames], seconds + 1e-9))
        return round((seconds if seconds is not None else DEFAULT_SECONDS) / TICK) + 1

    def run(
        self, seconds: float | None = None, *, driver: Driver | None = None
    ) -> Iterator[tuple[SensorFrame, Percepts, Truth | None]]:
        """Run the loop for ``seconds`` (a log: to its end when None); yield every tick.

        Each item is (the frame, what perception made of it, the simulator's truth at that tick
        or None on a log). The truth is for the caller's evaluation: perception and the driver
        never see it. The first call perceives the first frame first; a later call goes on from
        where the last stopped, with ``driver`` (default: the experience's own).
        """
        world = self.world
        for frame, percepts in self.loop.run(driver or self.driver, self.ticks(seconds)):
            yield frame, percepts, world.truth() if world else None

    def finish(self, t: float) -> Percepts | None:
        """End the live trackers (EndReason.END_OF_RUN); return them as a last empty tick."""
        ended = self.perception.finish(t)
        if not ended:
            return None
        return Percepts(t, self.perception.pose, (), (), ended, (), _EMPTY, _EMPTY)


def free_space_center(perception: Perception) -> tuple[float, float] | None:
    """The centroid of the cells the robot ever believed clear: where "center" is for this map."""
    grid = perception.grid
    cells = np.argwhere(grid.ever_clear)
    if not len(cells):
        return None
    x, y = grid.cell_centers(cells).mean(axis=0)
    return (round(float(x), 3), round(float(y), 3))


_EMPTY = np.zeros(0)
