"""The closed loop: body -> sensor frame -> perception -> percepts -> driver -> motor command.

DESIGN.md's loop, below the application so that the learners and the planner's executor run on
the same loop as ``perceive`` and ``learn``. A driver sees each tick's percepts (a control law
scales its output by how far the predicted percept is from the goal, Eq 21-22); the babbler, a
held command and the executor are drivers of one protocol. The body is anything with the
``sim.sensors.Body`` protocol (the simulator, a recorded log, a real robot): the loop never sees
the world's truth.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

from grounding.pipeline import Perception, Percepts
from sim.sensors import Body, MotorCommand, SensorFrame


@runtime_checkable
class Driver(Protocol):
    """What drives the robot: given the tick's percepts, the command to hold for the next tick."""

    def command(self, percepts: Percepts) -> MotorCommand: ...


@dataclass(frozen=True)
class Hold:
    """A driver that holds one command, whatever it perceives.

    >>> from sim.sensors import MotorCommand
    >>> Hold(MotorCommand(0.2, 0.0)).command(None)
    MotorCommand(drive=0.2, turn=0.0)
    """

    held: MotorCommand

    def command(self, percepts: Percepts) -> MotorCommand:
        return self.held


class Tick(NamedTuple):
    """One turn of the loop: the frame sensed and what perception made of it."""

    frame: SensorFrame
    percepts: Percepts


class ClosedLoop:
    """A body and the perception of its stream, stepped by drivers tick by tick.

    The loop keeps its place: the first ``run`` perceives the body's first frame, and each later
    tick (in that run or a later one) holds the driver's command for one tick and perceives the
    frame that comes back. So an executor can run several segments, each with its own driver, on
    one loop; ``percepts`` is always the last tick's.

    Args:
        body: what is driven (``sim.sensors.Body``).
        perception: the perceiver of its frames.
        first: the body's first frame, when it was already reset (a ``World`` resets itself when
            built); otherwise the loop calls ``body.reset()`` on its first run.
    """

    def __init__(
        self, body: Body, perception: Perception, first: SensorFrame | None = None
    ) -> None:
        self.body = body
        self.perception = perception
        self._first = first
        self.frame: SensorFrame | None = None
        self.percepts: Percepts | None = None
        self.ticks = 0
        """Ticks perceived so far, the first frame included."""
        self.ended = False
        """True once the body has no more frames (a log's end)."""

    def run(self, driver: Driver, ticks: int | None = None) -> Iterator[Tick]:
        """Yield up to ``ticks`` ticks (for ever when None, until the body ends).

        The first tick of the loop's first run is the body's first frame, perceived before any
        command; every other tick steps the body with ``driver.command`` of the last percepts.
        A body that raises ``EOFError`` (a log's end) ends the run, and the loop.
        """
        done = 0
        if self.percepts is None and not self.ended and (ticks is None or ticks > 0):
            frame = self._first if self._first is not None else self.body.reset()
            yield self._perceive(frame)
            done = 1
        while not self.ended and (ticks is None or done < ticks):
            command = driver.command(self.percepts)
            try:
                frame = self.body.step(command)
            except EOFError:
                self.ended = True
                return
            yield self._perceive(frame)
            done += 1

    def _perceive(self, frame: SensorFrame) -> Tick:
        self.frame = frame
        self.percepts = self.perception.update(frame)
        self.ticks += 1
        return Tick(frame, self.percepts)
