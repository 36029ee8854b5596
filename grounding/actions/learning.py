"""Action learning from motor babbling (Eq 15-20): thresholds, descriptions, contexts, control laws.

For each percept of the tracked object, angle and dist (scalars) and loc (a vector: Eq 14's object
pose where the tracker is matched to a concept, else the centre of the tracker's snapshot circle;
``grounding.actions.action_data`` says which, ``ActionLearning.loc_source``):

1. epsilon by a Parzen window: a Gaussian kernel density (``scipy.stats.gaussian_kde``, Scott's
   bandwidth) over delta, or ||delta|| for loc; epsilon is the first local minimum of the density
   above zero (up to the 99.5th percentile: the sparse extreme tail only makes spurious bumps) (for ``down``: the first below zero, as a distance from it), else one standard
   deviation from the mean (mean + sd of delta, of -delta, or of ||delta||). ``Threshold.rule``
   says which was used.
2. Descriptions D = <j, b, q_b>: angle and dist ``up`` and ``down``; loc ``dir[head]`` (the object
   moves along the robot's heading, head(rho), as a unit vector). q_b labels each sample.
3. C and M by the greedy search of ``grounding.actions.contexts`` on U (Eq 19). For dir, epsilon' (the
   cosine's slack) is chosen with the context: the search runs for each value of
   ``epsilon_primes`` and the one giving the highest U is kept.
4. The control law m = argmin over u in M of ||u|| (Eq 20), over the commands babbling used.

An action is dropped, with its reason, when its U is below ``min_utility`` (0.5), when its control
law is no motion, or when fewer than ``min_support`` samples show the behaviour at all.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.stats import gaussian_kde

from grounding.actions.action_data import DEFAULT_HOLD, Steps
from grounding.actions.contexts import SearchConfig, SearchResult, motor_box, search_context
from grounding.actions.control_law import ControlLawDriver
from kb.errors import OntogenyError
from kb.ontology import Action, Behaviour, Context, ControlLaw, Description

CONTEXT_PERCEPTS = ("angle", "dist")
"""The scalar percepts a context may bound: the object's angle and dist (head(rho), the robot's
heading in the room, says nothing about the object and is left out)."""
BEHAVIOURS: tuple[tuple[str, Behaviour], ...] = (
    ("angle", Behaviour.UP),
    ("angle", Behaviour.DOWN),
    ("dist", Behaviour.UP),
    ("dist", Behaviour.DOWN),
    ("loc", Behaviour.DIR),
)
"""The descriptions tried: each scalar up and down, loc(tau) dir[head(rho)]."""
TAIL_QUANTILE = 0.995
"""The density is searched for its minimum up to this quantile of the values."""
DIRECTION = "head"
"""f_k of dir[f_k]: the robot's heading."""


class ActionLearningError(OntogenyError, ValueError):
    """Raised when there is nothing to learn from: no samples of the tracked object."""


@dataclass(frozen=True)
class LearningConfig:
    """Action learning's settings (see the module docstring).

    Args:
        hold: seconds a babble step lasts (its delta spans it).
        min_utility: actions with a lower U are dropped.
        min_support: fewer samples showing the behaviour than this: not learned.
        epsilon_primes: the values of epsilon' tried for dir, with the context.
        grid_points: points the density is evaluated on, from 0 to the largest value.
        search: the greedy search's settings.
    """

    hold: float = DEFAULT_HOLD
    min_utility: float = 0.5
    min_support: int = 20
    epsilon_primes: tuple[float, ...] = (0.02, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5)
    grid_points: int = 1024
    search: SearchConfig = field(default_factory=SearchConfig)


@dataclass(frozen=True)
class Threshold:
    """epsilon of one percept and behaviour, and how it was chosen.

    ``rule`` is ``"parzen-minimum"`` (the density's first local minimum above zero) or
    ``"mean+sd"`` (no such minimum: one standard deviation from the mean). ``grid`` and
    ``density`` are the Parzen estimate it was read from (for the picture).
    """

    percept: str
    behaviour: Behaviour
    epsilon: float
    rule: str
    samples: int
    grid: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    density: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))


@dataclass(frozen=True)
class LearnedAction:
    """A learned action with what it was learned from.

    ``rate`` is the percept's mean change per second over the samples in (C, M) that showed the
    behaviour (a scalar; for dir, the speed along the heading, m/s): the control law's latency
    prediction uses it. ``rounds`` is the greedy search's trace.
    """

    action: Action
    threshold: Threshold
    motor: tuple[str, ...]
    support: int
    rate: float
    rounds: tuple[tuple[str, float], ...] = ()

    @property
    def utility(self) -> float:
        return self.action.utility

    def driver(
        self, tracker: int, goal: float | tuple[float, float] | None = None
    ) -> ControlLawDriver:
        """The action's control law as a closed-loop driver on ``tracker`` toward ``goal``, with
        the latency prediction at the learned rate."""
        return ControlLawDriver(self.action, tracker, goal, rate=self.rate)


@dataclass(frozen=True)
class Dropped:
    """A description for which no action was kept, and why."""

    percept: str
    behaviour: Behaviour
    reason: str
    utility: float = 0.0


@dataclass(frozen=True)
class ActionLearning:
    """What learning made of the samples: kept actions, dropped ones with reasons, thresholds."""

    actions: tuple[LearnedAction, ...]
    dropped: tuple[Dropped, ...]
    thresholds: tuple[Threshold, ...]
    samples: int
    steps: int
    seconds: float
    loc_source: str

    def find(self, percept: str, behaviour: Behaviour | str) -> LearnedAction | None:
        """The kept action on ``percept`` with ``behaviour``, if any."""
        for learned in self.actions:
            d = learned.action.description
            if d.percept == percept and d.behaviour == Behaviour(behaviour):
                return learned
        return None


# --- thresholds -------------------------------------------------------------------------------


def parzen_threshold(
    values: np.ndarray, percept: str, behaviour: Behaviour, grid_points: int = 1024
) -> Threshold:
    """epsilon for ``values`` (delta, -delta or ||delta||: larger means more of the behaviour).

    The density of ``values`` by a Gaussian Parzen window (Scott's bandwidth); epsilon is its
    first local minimum above zero (read on a grid from 0 to the 99.5th percentile of ``values``),
    else mean + sd of ``values``.

    >>> rng = np.random.default_rng(0)
    >>> v = np.concatenate((rng.normal(0, 1, 500), rng.normal(20, 2, 300)))
    >>> t = parzen_threshold(v, "angle", Behaviour.UP)
    >>> t.rule, 3 < t.epsilon < 17
    ('parzen-minimum', True)
    """
    values = np.asarray(values, dtype=np.float64)
    values = values[np.isfinite(values)]
    if len(values) < 2 or float(np.ptp(values)) == 0.0:
        raise ActionLearningError(
            f"epsilon of {percept} {behaviour}: a density needs at least two different values "
            f"of delta, actual samples: {len(values)}"
        )
    kde = gaussian_kde(values)
    # The extreme tail (the last half percent) holds a few scattered points whose bumps would
    # make spurious minima: the density is read up to its 99.5th percentile.
    top = float(np.quantile(values, TAIL_QUANTILE))
    fallback = float(values.mean() + values.std())
    if top <= 0:
        return Threshold(percept, behaviour, max(fallback, 0.0), "mean+sd", len(values))
    grid = np.linspace(0.0, top, grid_points)
    density = kde(grid)
    inner = (density[1:-1] < density[:-2]) & (density[1:-1] <= density[2:])
    minima = np.flatnonzero(inner) + 1
    if len(minima):
        return Threshold(
            percept, behaviour, float(grid[minima[0]]), "parzen-minimum", len(values), grid, density
        )
    return Threshold(percept, behaviour, fallback, "mean+sd", len(values), grid, density)


def effect_values(steps: Steps, percept: str, behaviour: Behaviour) -> np.ndarray:
    """The values epsilon is chosen over: delta (up), -delta (down), ||delta|| (dir)."""
    delta = steps.delta(percept)
    if behaviour is Behaviour.DIR:
        return np.linalg.norm(delta, axis=1)
    return delta if behaviour is Behaviour.UP else -delta


def heading_vectors(steps: Steps) -> np.ndarray:
    """head(rho) at z_t as unit vectors (n, 2): the direction of dir[head]."""
    theta = steps.pose0[:, 2]
    return np.column_stack((np.cos(theta), np.sin(theta)))


def label(steps: Steps, description: Description) -> np.ndarray:
    """q_b(delta_t) for every sample (False where the percept is not perceived at z_{t+1})."""
    delta = steps.delta(description.percept)
    with np.errstate(invalid="ignore"):
        if description.behaviour is Behaviour.UP:
            out = delta > description.epsilon
        elif description.behaviour is Behaviour.DOWN:
            out = -delta > description.epsilon
        else:
            norm = np.linalg.norm(delta, axis=1)
            cosine = np.einsum("ij,ij->i", delta, heading_vectors(steps)) / np.where(
                norm > 0, norm, 1.0
            )
            out = (norm > description.epsilon) & (cosine > 1.0 - (description.epsilon_prime or 0.0))
    return np.asarray(out & np.isfinite(delta if delta.ndim == 1 else delta[:, 0]), dtype=bool)


# --- learning ---------------------------------------------------------------------------------


def learn_actions(steps: Steps, config: LearningConfig | None = None) -> ActionLearning:
    """Learn the actions <D, C, H> the babbling samples support.

    Raises:
        ActionLearningError: there are no samples (no babble step began with a tracked object).
    """
    config = config or LearningConfig()
    clock = time.perf_counter()
    if len(steps) == 0:
        raise ActionLearningError(
            f"no babble step began with a tracked object (of {steps.steps} steps): "
            f"nothing to learn actions from"
        )
    z0 = {name: steps.z0(name) for name in CONTEXT_PERCEPTS}
    z1 = {name: steps.z1(name) for name in CONTEXT_PERCEPTS}
    u = steps.u
    kept: list[LearnedAction] = []
    dropped: list[Dropped] = []
    thresholds: list[Threshold] = []
    for percept, behaviour in BEHAVIOURS:
        try:
            threshold = parzen_threshold(
                effect_values(steps, percept, behaviour), percept, behaviour, config.grid_points
            )
        except ActionLearningError as error:
            dropped.append(Dropped(percept, behaviour, str(error)))
            continue
        thresholds.append(threshold)
        primes: Sequence[float | None] = (
            config.epsilon_primes if behaviour is Behaviour.DIR else (None,)
        )
        best: tuple[SearchResult, Description, np.ndarray] | None = None
        for prime in primes:
            description = Description(
                percept,
                behaviour,
                threshold.epsilon,
                direction=DIRECTION if behaviour is Behaviour.DIR else None,
                epsilon_prime=prime,
            )
            labels = label(steps, description)
            if labels.sum() < config.min_support:
                continue
            result = search_context(z0, z1, u, labels, config.search)
            if best is None or result.figures.utility > best[0].figures.utility:
                best = (result, description, labels)
        if best is None:
            dropped.append(
                Dropped(
                    percept,
                    behaviour,
                    f"fewer than {config.min_support} samples show {percept} {behaviour} "
                    f"(epsilon {threshold.epsilon:.3g})",
                )
            )
            continue
        result, description, labels = best
        outcome = _action_of(steps, result, description, labels, threshold, config)
        if isinstance(outcome, Dropped):
            dropped.append(outcome)
        else:
            kept.append(outcome)
    return ActionLearning(
        tuple(kept),
        tuple(dropped),
        tuple(thresholds),
        len(steps),
        steps.steps,
        time.perf_counter() - clock,
        steps.loc_source,
    )


def _action_of(
    steps: Steps,
    result: SearchResult,
    description: Description,
    labels: np.ndarray,
    threshold: Threshold,
    config: LearningConfig,
) -> LearnedAction | Dropped:
    f = result.figures
    percept, behaviour = description.percept, description.behaviour
    if f.utility < config.min_utility:
        return Dropped(
            percept,
            behaviour,
            f"U = {f.utility:.3f} is below {config.min_utility:g} (context {result.context}, "
            f"motor {', '.join(map(str, result.motor)) or 'any'})",
            f.utility,
        )
    box = motor_box(result.motor, steps.u[result.selected])
    if not len(box):
        return Dropped(percept, behaviour, "no command babbled satisfies M", f.utility)
    m = box[np.argmin(np.hypot(box[:, 0], box[:, 1]))]
    if m[0] == 0.0 and m[1] == 0.0:
        return Dropped(
            percept, behaviour, f"the control law is no motion (M: {result.motor})", f.utility
        )
    action = Action(
        description,
        result.context,
        ControlLaw(float(m[0]), float(m[1])),
        f.precision,
        f.recall,
        f.repeatability,
    )
    good = result.selected & labels
    if behaviour is Behaviour.DIR:
        along = np.einsum("ij,ij->i", steps.delta(percept), heading_vectors(steps))
        rate = float(np.mean(along[good])) / config.hold
    else:
        rate = float(np.mean(steps.delta(percept)[good])) / config.hold
    return LearnedAction(
        action,
        threshold,
        tuple(str(c) for c in result.motor),
        f.support,
        rate,
        result.rounds,
    )


def in_context(steps: Steps, context: Context) -> np.ndarray:
    """bool (n,): z_t in C for each sample."""
    ok = np.ones(len(steps), dtype=bool)
    with np.errstate(invalid="ignore"):
        for c in context.constraints:
            z = steps.z0(c.percept)
            ok &= z <= c.value if c.op == "<=" else z >= c.value
    return ok


def uses_law(steps: Steps, law: ControlLaw) -> np.ndarray:
    """bool (n,): u_t is the control law's command m."""
    return np.isclose(steps.drive, law.drive) & np.isclose(steps.turn, law.turn)


def describe(learned: LearnedAction) -> str:
    """The action in the paper's notation, with its figures, on four lines."""
    a = learned.action
    return (
        f"{a}\nU = {a.utility:.3f} (precision {a.precision:.3f}, recall {a.recall:.3f}, "
        f"repeatability {a.repeatability:.3f}, {learned.support} samples; epsilon by "
        f"{learned.threshold.rule})"
    )
