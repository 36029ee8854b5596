"""The control law H of a learned action as a driver of the closed loop (Eq 20-22).

H(z_t) = s(g, tau) * m: the constant command m (Eq 20), scaled near the goal by
s = min(1, |E[f_t(tau)] - g| / epsilon) (Eq 21-22). E[f_t] is the percept predicted over the
perceptual latency: the value perceived at the tick plus the action's learned rate of change times
``latency`` (default one tick, 0.1 s: the percept is of the scan at the tick, and the command
chosen from it acts over the tick that follows), so the law slows down before it overshoots.

For ``up`` and ``down`` the scale is zero once the predicted percept has reached or passed the
goal in the action's direction (the other action of the pair moves it back); for ``dir`` the
remaining distance is ||E[loc] - g||. Without a goal the law is the plain constant m. A tick on
which the tracker is not perceived gives STOP: the law has nothing to act on (the planner decides
what to do about a lost object).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from grounding.objects.percepts import Percepts
from kb.errors import OntogenyError
from kb.ontology import Action, Behaviour
from sim.sensors import STOP, TICK, MotorCommand


class ControlLawError(OntogenyError, ValueError):
    """Raised when a control law is given a goal it cannot pursue (a point for a scalar...)."""


def percept_of(percepts: Percepts, tracker: int, name: str) -> float | tuple[float, float] | None:
    """The tracker's percept ``name`` at this tick (loc: the snapshot circle's centre), or None.

    Uses ``loc`` from the percepts when perception provides it (shape matching, Eq 14), else the
    centre of the tracker's snapshot (``grounding.actions.action_data.LOC_SOURCE``).
    """
    values = percepts.of(tracker)
    if name in values:
        value = values[name]
        return tuple(value) if isinstance(value, tuple) else float(value)  # type: ignore[arg-type, return-value]
    if name == "loc":
        for snapshot in percepts.snapshots:
            if snapshot.tracker == tracker:
                return (float(snapshot.center[0]), float(snapshot.center[1]))
    return None


@dataclass
class ControlLawDriver:
    """Run a learned action's control law on one tracker, toward a goal value (a ``Driver``).

    Args:
        action: the learned action (its description gives the percept, behaviour and epsilon).
        tracker: the tracker id the law acts on.
        goal: the goal value g (a float for angle and dist, (x, y) for loc), or None: plain m.
        rate: the percept's expected change per second under the law (``LearnedAction.rate``;
            for dir the speed along the heading), for the latency prediction; 0 turns it off.
        latency: the perceptual latency predicted over, s.

    >>> from kb.ontology import Context, ControlLaw, Description
    >>> turn = Action(Description("angle", Behaviour.UP, 12.0), Context(), ControlLaw(0.0, -0.4))
    >>> law = ControlLawDriver(turn, tracker=1, goal=90.0, rate=0.0)
    >>> law.scale(84.0), law.scale(96.0), law.scale(30.0)
    (0.5, 0.0, 1.0)
    """

    action: Action
    tracker: int
    goal: float | tuple[float, float] | None = None
    rate: float = 0.0
    latency: float = TICK

    def __post_init__(self) -> None:
        d = self.action.description
        if self.goal is not None:
            if d.behaviour is Behaviour.DIR:
                if not (isinstance(self.goal, tuple) and len(self.goal) == 2):
                    raise ControlLawError(
                        f"the goal of {d.percept} dir[{d.direction}] must be a point (x, y), "
                        f"actual value: {self.goal!r}"
                    )
            elif isinstance(self.goal, tuple) or not math.isfinite(float(self.goal)):
                raise ControlLawError(
                    f"the goal of {d.percept} {d.behaviour} must be a finite number, "
                    f"actual value: {self.goal!r}"
                )
        if not (math.isfinite(self.latency) and self.latency >= 0):
            raise ControlLawError(f"latency must be >= 0 s, actual value: {self.latency!r}")

    def predicted(
        self, value: float | tuple[float, float], heading: float = 0.0
    ) -> float | tuple[float, float]:
        """E[f_t]: the perceived value carried over the latency at the learned rate."""
        step = self.rate * self.latency
        if isinstance(value, tuple):
            return (value[0] + step * math.cos(heading), value[1] + step * math.sin(heading))
        return value + step

    def scale(self, expected: float | tuple[float, float]) -> float:
        """s(g, tau) for the predicted percept (1 without a goal; 0 past the goal)."""
        if self.goal is None:
            return 1.0
        d = self.action.description
        epsilon = d.epsilon
        if d.behaviour is Behaviour.DIR:
            remaining = math.dist(expected, self.goal)  # type: ignore[arg-type]
        elif d.behaviour is Behaviour.UP:
            remaining = max(0.0, float(self.goal) - float(expected))  # type: ignore[arg-type]
        else:
            remaining = max(0.0, float(expected) - float(self.goal))  # type: ignore[arg-type]
        return 1.0 if epsilon <= 0 else min(1.0, remaining / epsilon)

    def command(self, percepts: Percepts) -> MotorCommand:
        """H(z_t) = s(g, tau) * m for this tick's percepts (STOP when the tracker is not seen)."""
        name = self.action.description.percept
        value = percept_of(percepts, self.tracker, name)
        if value is None:
            return STOP
        s = self.scale(self.predicted(value, float(percepts.pose[2])))
        law = self.action.control_law
        return MotorCommand(s * law.drive, s * law.turn)

    def reached(self, percepts: Percepts) -> bool:
        """Whether the predicted percept is at the goal (the scale has fallen to zero)."""
        value = percept_of(percepts, self.tracker, self.action.description.percept)
        if value is None or self.goal is None:
            return False
        return self.scale(self.predicted(value, float(percepts.pose[2]))) == 0.0
