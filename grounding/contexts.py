"""The greedy search for an action's context C and motor constraints M on U (Eq 18-19).

Constraints are axis-aligned half-spaces ``x <= c`` or ``x >= c`` on the scalar percepts at z_t
(the context C) and on the motor components drive and turn of u_t (M). Starting from the empty C
and the whole motor space, each round tries every candidate constraint added to (C, M) and keeps
the one with the highest

    U = (precision * recall * repeatability) ** (1/3)            (Eq 19)
    precision     mu0 = Pr(q_b(delta_t) | z_t in C and u_t in M)
    recall        mu1 = Pr(z_t in C and u_t in M | q_b(delta_t))
    repeatability mu2 = Pr(z_{t+1} in C | z_t in C and u_t in M)

The stopping test: the search ends when the best constraint raises U by less than ``min_gain``
(0.01: one point of U; with the thousands of samples of 30 minutes of babbling a gain that small is
beyond the sampling noise of each figure, about 1 / sqrt(n)), or would leave fewer than
``min_support`` samples in (C, M). A constraint on a percept and direction already bounded
replaces the looser bound, so a context has at most one ``<=`` and one ``>=`` per variable.

A percept not perceived at z_{t+1} (NaN) is outside every non-empty context (``Context.unsatisfied``
counts a missing percept as failing); the empty context always holds. All candidates of a round are
scored at once on boolean matrices, so a search over a few thousand samples takes milliseconds.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from kb.ontology import Constraint, Context

MOTOR = ("drive", "turn")
"""The motor components pi_k(u) that M may bound."""


@dataclass(frozen=True)
class SearchConfig:
    """How the greedy search runs.

    Args:
        min_gain: a constraint is added only when it raises U by at least this.
        min_support: (C, M) must keep at least this many samples.
        max_constraints: at most this many constraints (C and M together).
        grids: candidate thresholds per context percept (values of z_t); the motor components'
            candidates are the distinct commands seen.
    """

    min_gain: float = 0.01
    min_support: int = 20
    max_constraints: int = 8
    grids: Mapping[str, np.ndarray] = field(
        default_factory=lambda: {
            "angle": np.arange(0.0, 181.0, 1.0),
            "dist": np.round(
                np.concatenate((np.arange(0.15, 1.0, 0.01), np.arange(1.0, 4.01, 0.05))), 2
            ),
        }
    )


@dataclass(frozen=True)
class Figures:
    """The utility figures of one (C, M) on the training data."""

    precision: float
    recall: float
    repeatability: float
    support: int
    """How many samples (C, M) selects."""

    @property
    def utility(self) -> float:
        return float((self.precision * self.recall * self.repeatability) ** (1.0 / 3.0))


@dataclass(frozen=True)
class SearchResult:
    """The context and motor constraints found, their figures, and each round's choice."""

    context: Context
    motor: tuple[Constraint, ...]
    figures: Figures
    selected: np.ndarray
    """bool (n,): the samples with z_t in C and u_t in M."""
    rounds: tuple[tuple[str, float], ...] = ()
    """(the constraint added, U after adding it), in order."""


def figures(selected: np.ndarray, stays: np.ndarray, labels: np.ndarray) -> Figures:
    """U's figures for one selection: ``stays`` is z_{t+1} in C, ``labels`` q_b(delta_t)."""
    n = int(selected.sum())
    positives = int(labels.sum())
    hits = int((selected & labels).sum())
    if n == 0 or positives == 0:
        return Figures(0.0, 0.0, 0.0, n)
    return Figures(hits / n, hits / positives, int((selected & stays).sum()) / n, n)


def _candidates(
    z0: Mapping[str, np.ndarray],
    z1: Mapping[str, np.ndarray],
    u: np.ndarray,
    config: SearchConfig,
) -> tuple[list[Constraint], np.ndarray, np.ndarray, list[bool]]:
    """Every candidate constraint with its masks at z_t (or u_t) and at z_{t+1}."""
    constraints: list[Constraint] = []
    now: list[np.ndarray] = []
    later: list[np.ndarray] = []
    motor: list[bool] = []
    n = len(u)
    with np.errstate(invalid="ignore"):
        for name, values in z0.items():
            grid = config.grids.get(name)
            if grid is None:
                finite = values[np.isfinite(values)]
                grid = np.unique(np.quantile(finite, np.linspace(0.02, 0.98, 49))) if len(finite) else np.zeros(0)
            nxt = z1[name]
            for op in ("<=", ">="):
                for c in grid:
                    constraints.append(Constraint(name, op, float(c)))  # type: ignore[arg-type]
                    if op == "<=":
                        now.append(values <= c)
                        later.append(nxt <= c)
                    else:
                        now.append(values >= c)
                        later.append(nxt >= c)
                    motor.append(False)
    for k, name in enumerate(MOTOR):
        for c in np.unique(u[:, k]):
            for op in ("<=", ">="):
                constraints.append(Constraint(name, op, float(c)))  # type: ignore[arg-type]
                now.append(u[:, k] <= c if op == "<=" else u[:, k] >= c)
                later.append(np.ones(n, dtype=bool))
                motor.append(True)
    shape = (len(constraints), n)
    return (
        constraints,
        np.array(now, dtype=bool).reshape(shape),
        np.array(later, dtype=bool).reshape(shape),
        motor,
    )


def search_context(
    z0: Mapping[str, np.ndarray],
    z1: Mapping[str, np.ndarray],
    u: np.ndarray,
    labels: np.ndarray,
    config: SearchConfig | None = None,
) -> SearchResult:
    """Greedily choose C and M maximising U (Eq 19) for the labelled samples.

    Args:
        z0: the context percepts at z_t by name, float (n,) each (NaN: not perceived).
        z1: the same percepts at z_{t+1}.
        u: the commands u_t, (n, 2): drive, turn.
        labels: bool (n,), q_b(delta_t).
        config: the search's settings.
    """
    config = config or SearchConfig()
    labels = np.asarray(labels, dtype=bool)
    n = len(labels)
    constraints, now, later, motor = _candidates(z0, z1, u, config)
    chosen: dict[tuple[str, str], int] = {}
    selected = np.ones(n, dtype=bool)
    stays = np.ones(n, dtype=bool)
    best = figures(selected, stays, labels)
    rounds: list[tuple[str, float]] = []
    y = labels.astype(np.float64)
    positives = max(float(y.sum()), 1.0)
    while len(chosen) < config.max_constraints and len(constraints):
        sel_base, stay_base = _without(chosen, now, later, motor, n, keep=None)
        scores = np.full(len(constraints), -1.0)
        # Score each candidate as it would stand in the context: replacing any bound of the
        # same variable and direction.
        for key in {(c.percept, c.op) for c in constraints}:
            idx = np.array([i for i, c in enumerate(constraints) if (c.percept, c.op) == key])
            if key in chosen:
                base_sel, base_stay = _without(chosen, now, later, motor, n, keep=key)
            else:
                base_sel, base_stay = sel_base, stay_base
            sel = base_sel[None, :] & now[idx]
            count = sel.sum(axis=1)
            hits = sel.astype(np.float64) @ y
            stay = (sel & (base_stay[None, :] & later[idx])).sum(axis=1)
            with np.errstate(invalid="ignore", divide="ignore"):
                u3 = (hits / count) * (hits / positives) * (stay / count)
            u3 = np.where(count >= config.min_support, u3, -1.0)
            scores[idx] = np.where(u3 >= 0, np.cbrt(np.maximum(u3, 0.0)), -1.0)
        k = int(np.argmax(scores))
        if scores[k] < best.utility + config.min_gain:
            break
        c = constraints[k]
        chosen[(c.percept, c.op)] = k
        selected, stays = _without(chosen, now, later, motor, n, keep=None)
        best = figures(selected, stays, labels)
        rounds.append((str(c), best.utility))
    context = tuple(
        sorted(
            (constraints[k] for k in chosen.values() if not motor[k]),
            key=lambda c: (c.percept, c.op),
        )
    )
    motor_constraints = tuple(constraints[k] for k in chosen.values() if motor[k])
    return SearchResult(Context(context), motor_constraints, best, selected, tuple(rounds))


def _without(
    chosen: Mapping[tuple[str, str], int],
    now: np.ndarray,
    later: np.ndarray,
    motor: Sequence[bool],
    n: int,
    keep: tuple[str, str] | None,
) -> tuple[np.ndarray, np.ndarray]:
    """The selection (z_t in C, u_t in M) and the stays (z_{t+1} in C) of the chosen constraints,
    leaving out the one on ``keep`` (a variable and direction about to be replaced)."""
    sel = np.ones(n, dtype=bool)
    stay = np.ones(n, dtype=bool)
    for key, k in chosen.items():
        if key == keep:
            continue
        sel &= now[k]
        if not motor[k]:
            stay &= later[k]
    return sel, stay


def motor_box(motor: Sequence[Constraint], commands: np.ndarray) -> np.ndarray:
    """The distinct commands (rows drive, turn) that satisfy the motor constraints M."""
    distinct = np.unique(np.asarray(commands, dtype=np.float64).reshape(-1, 2), axis=0)
    ok = np.ones(len(distinct), dtype=bool)
    for c in motor:
        column = distinct[:, MOTOR.index(c.percept)]
        ok &= column <= c.value if c.op == "<=" else column >= c.value
    return distinct[ok]
