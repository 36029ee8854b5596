"""The greedy search for an action's context C and motor constraints M on U (Eq 18-19).

Constraints are axis-aligned half-spaces ``x <= c`` or ``x >= c`` on the scalar percepts at z_t
(the context C) and on the motor components drive and turn of u_t (M). Starting from the empty C
and the whole motor space, each round tries every candidate constraint added to (C, M) and keeps
the one with the highest

    U = (precision * recall * repeatability) ** (1/3)            (Eq 19)
    precision     mu0 = Pr(q_b(delta_t) | z_t in C and u_t in M)
    recall        mu1 = Pr(z_t in C and u_t in M | q_b(delta_t))
    repeatability mu2 = Pr(z_{t+1} in C | z_t in C and u_t in M)

The stopping test is a likelihood-ratio (G) test on precision, not a fixed gain of U: a
candidate constraint counts only if the samples it takes out of (C, M) show the behaviour
significantly less often than the samples it keeps (a tightening), or the samples it lets in show
it significantly more often than those still left out (a replacing bound that loosens). The test
is the G statistic of that 2 x 2 table (behaviour or not, kept or taken out), one-sided, against
chi-squared with one degree of freedom at ``alpha`` (0.01) divided by the candidates a round tries
(Bonferroni: each round picks the best of some hundreds of thresholds, so the test allows for the
choice). Each round adds the significant candidate with the highest U, if it raises U by more than
``min_gain`` (0 by default); the search ends when none does, or when every candidate would leave
fewer than ``min_support`` samples in (C, M). So an angle window is added when the off-axis samples
it excludes really fail the behaviour more often, however little U moves (with the object off to
the side, driving hardly shortens dist: a few points of precision bought with a point of recall).
A constraint on a percept and direction already bounded replaces the looser bound, so a context
has at most one ``<=`` and one ``>=`` per variable.

A percept not perceived at z_{t+1} (NaN) is outside every non-empty context (``Context.unsatisfied``
counts a missing percept as failing); the empty context always holds. All candidates of a round are
scored at once on boolean matrices, so a search over a few thousand samples takes milliseconds.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.stats import chi2

from kb.ontology import Constraint, Context

MOTOR = ("drive", "turn")
"""The motor components pi_k(u) that M may bound."""


@dataclass(frozen=True)
class SearchConfig:
    """How the greedy search runs.

    Args:
        min_gain: a constraint is added only when it raises U by more than this.
        alpha: the family-wise level of the stopping test (module docstring), divided among the
            candidates of a round.
        min_support: (C, M) must keep at least this many samples.
        max_constraints: at most this many constraints (C and M together).
        grids: candidate thresholds per context percept (values of z_t); the motor components'
            candidates are the distinct commands seen.
    """

    min_gain: float = 0.0
    alpha: float = 0.01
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


def g_statistic(
    hits_a: np.ndarray, n_a: np.ndarray, hits_b: np.ndarray, n_b: np.ndarray
) -> np.ndarray:
    """The G statistic (likelihood ratio) of a 2 x 2 table, signed: positive when group a shows
    the behaviour more often than group b, negative when less, 0 where a group is empty.

    >>> round(float(g_statistic(np.array(80.0), np.array(100.0), np.array(40.0), np.array(100.0))), 2)
    34.52
    """
    ha, na, hb, nb = (np.asarray(x, dtype=np.float64) for x in (hits_a, n_a, hits_b, n_b))
    n = na + nb
    h = ha + hb
    with np.errstate(invalid="ignore", divide="ignore"):
        observed = (ha, na - ha, hb, nb - hb)
        expected = (na * h / n, na * (n - h) / n, nb * h / n, nb * (n - h) / n)
        g = 2.0 * sum(
            np.where(o > 0, o * np.log(np.where(o > 0, o, 1.0) / np.where(e > 0, e, 1.0)), 0.0)
            for o, e in zip(observed, expected, strict=True)
        )
        sign = np.sign(ha / np.where(na > 0, na, 1.0) - hb / np.where(nb > 0, nb, 1.0))
    return np.where((na > 0) & (nb > 0), np.nan_to_num(g, nan=0.0) * sign, 0.0)


class _Variable:
    """One variable a constraint may bound: a context percept (values at z_t and z_{t+1}) or a
    motor component (its values at u_t; M does not enter repeatability)."""

    def __init__(
        self, name: str, now: np.ndarray, later: np.ndarray | None, grid: np.ndarray
    ) -> None:
        self.name = name
        self.now = np.asarray(now, dtype=np.float64)
        self.later = None if later is None else np.asarray(later, dtype=np.float64)
        self.grid = np.asarray(grid, dtype=np.float64)

    @property
    def motor(self) -> bool:
        return self.later is None

    def masks(self, op: str, c: float) -> tuple[np.ndarray, np.ndarray]:
        """(holds at z_t / u_t, holds at z_{t+1}) for ``name op c`` (NaN: does not hold)."""
        with np.errstate(invalid="ignore"):
            now = self.now <= c if op == "<=" else self.now >= c
            if self.later is None:
                return now, np.ones(len(now), dtype=bool)
            later = self.later <= c if op == "<=" else self.later >= c
        return now, later

    def score(
        self,
        op: str,
        base: np.ndarray,
        stay: np.ndarray,
        labels: np.ndarray,
        positives: float,
        min_support: int,
        current: tuple[float, float],
        g_min: float,
    ) -> np.ndarray:
        """U of ``base`` with ``name op c`` added, for every c of the grid (-1: too few samples,
        or the change is not significant by the stopping test).

        ``current`` is (samples, hits) of the selection before the change (``base`` itself, or
        ``base`` with the bound this one replaces). Counting by sorted values: the samples a
        bound keeps are a prefix or suffix of them.
        """
        v = self.now[base]
        ok = np.isfinite(v)
        sign = 1.0 if op == "<=" else -1.0  # ">= c" is "-v <= -c"
        key = np.sort(sign * v[ok])
        hit_key = np.sort(sign * v[ok & labels[base]])
        edges = sign * self.grid
        count = np.searchsorted(key, edges, side="right").astype(np.float64)
        hits = np.searchsorted(hit_key, edges, side="right").astype(np.float64)
        if self.later is None:
            kept = np.searchsorted(np.sort(sign * v[ok & stay[base]]), edges, side="right")
        else:
            w = self.later[base]
            both = np.fmax(sign * v, sign * w)  # stays: holds at z_t and at z_{t+1}
            both = both[stay[base] & ok & np.isfinite(w)]
            kept = np.searchsorted(np.sort(both), edges, side="right")
        with np.errstate(invalid="ignore", divide="ignore"):
            u3 = (hits / count) * (hits / positives) * (kept / count)
        n_now, h_now = current
        total = float(len(labels))
        # Tightening: kept vs taken out; loosening: let in vs still left out.
        tighter = count <= n_now
        g = np.where(
            tighter,
            g_statistic(hits, count, h_now - hits, n_now - count),
            g_statistic(hits - h_now, count - n_now, positives - hits, total - count),
        )
        ok = (count >= min_support) & (g >= g_min)
        return np.where(ok, np.cbrt(np.nan_to_num(u3, nan=0.0)), -1.0)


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
    u = np.asarray(u, dtype=np.float64).reshape(-1, 2)
    variables: list[_Variable] = []
    for name, values in z0.items():
        grid = config.grids.get(name)
        if grid is None:
            finite = values[np.isfinite(values)]
            grid = (
                np.unique(np.quantile(finite, np.linspace(0.02, 0.98, 49)))
                if len(finite)
                else np.zeros(0)
            )
        variables.append(_Variable(name, values, z1[name], grid))
    for k, name in enumerate(MOTOR):
        variables.append(_Variable(name, u[:, k], None, np.unique(u[:, k])))
    by_name = {v.name: v for v in variables}
    chosen: dict[tuple[str, str], float] = {}
    positives = max(float(labels.sum()), 1.0)

    def masks(leave_out: tuple[str, str] | None) -> tuple[np.ndarray, np.ndarray]:
        sel = np.ones(n, dtype=bool)
        stay = np.ones(n, dtype=bool)
        for (name, op), c in chosen.items():
            if (name, op) == leave_out:
                continue
            now, later = by_name[name].masks(op, c)
            sel &= now
            stay &= later
        return sel, stay

    selected, stays = masks(None)
    best = figures(selected, stays, labels)
    rounds: list[tuple[str, float]] = []
    candidates = 2 * sum(len(v.grid) for v in variables)
    g_min = float(chi2.isf(config.alpha / max(candidates, 1), 1))
    # A round may replace a bound instead of adding one; U rises every round, but a zero or
    # negative min_gain could replace for ever: the rounds are capped too.
    for _ in range(4 * config.max_constraints if n else 0):
        if len(chosen) >= config.max_constraints:
            break
        top = (-1.0, None, 0.0)
        for variable in variables:
            for op in ("<=", ">="):
                # A bound on a variable and direction already bounded replaces it.
                base, stay = (
                    masks((variable.name, op))
                    if (variable.name, op) in chosen
                    else (selected, stays)
                )
                current = (float(selected.sum()), float((selected & labels).sum()))
                scores = variable.score(
                    op, base, stay, labels, positives, config.min_support, current, g_min
                )
                if len(scores):
                    i = int(np.argmax(scores))
                    if scores[i] > top[0]:
                        top = (float(scores[i]), (variable.name, op), float(variable.grid[i]))
        score, key, value = top
        if key is None or score <= best.utility + config.min_gain:
            break
        chosen[key] = value
        selected, stays = masks(None)
        best = figures(selected, stays, labels)
        rounds.append((str(Constraint(key[0], key[1], value)), best.utility))  # type: ignore[arg-type]
    constraints = [Constraint(name, op, c) for (name, op), c in chosen.items()]  # type: ignore[arg-type]
    context = tuple(
        sorted((c for c in constraints if c.percept not in MOTOR), key=lambda c: (c.percept, c.op))
    )
    motor = tuple(c for c in constraints if c.percept in MOTOR)
    return SearchResult(Context(context), motor, best, selected, tuple(rounds))


def motor_box(motor: Sequence[Constraint], commands: np.ndarray) -> np.ndarray:
    """The distinct commands (rows drive, turn) that satisfy the motor constraints M."""
    distinct = np.unique(np.asarray(commands, dtype=np.float64).reshape(-1, 2), axis=0)
    ok = np.ones(len(distinct), dtype=bool)
    for c in motor:
        column = distinct[:, MOTOR.index(c.percept)]
        ok &= column <= c.value if c.op == "<=" else column >= c.value
    return distinct[ok]
