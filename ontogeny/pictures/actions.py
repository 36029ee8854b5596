"""Pictures of action learning: the delta distributions with the chosen epsilon marked.

One panel per percept: a histogram of delta over the babble steps (||delta|| for loc), the
Parzen-window density the threshold was read from, and epsilon (and -epsilon for ``down``) as
vertical lines, labelled with the rule that chose it. Written through the Agg canvas (headless).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

UNITS = {
    "angle": "delta angle (beam-index degrees)",
    "dist": "delta dist (m)",
    "loc": "||delta loc(tau)|| (m)",
}
UP_COLOUR = "#d62728"
DOWN_COLOUR = "#1f77b4"


def save_deltas(
    deltas: Mapping[str, np.ndarray],
    thresholds: Sequence[object],
    path: Path,
    title: str = "",
) -> Path:
    """Write the delta distributions with epsilon marked to ``path`` (a PNG); return it.

    Args:
        deltas: by percept (angle, dist, loc), the samples (delta, or ||delta|| for loc).
        thresholds: ``grounding.actions.learning.Threshold`` records (percept, behaviour, epsilon, rule,
            grid, density).
        path: the PNG to write.
        title: the figure's title.
    """
    names = [n for n in ("angle", "dist", "loc") if n in deltas]
    figure = Figure(figsize=(4.2 * len(names), 3.6), dpi=110)
    FigureCanvasAgg(figure)
    for k, name in enumerate(names):
        ax = figure.add_subplot(1, len(names), k + 1)
        values = np.asarray(deltas[name], dtype=np.float64)
        values = values[np.isfinite(values)]
        if len(values):
            lo, hi = np.percentile(values, [0.5, 99.5])
            ax.hist(values, bins=80, range=(lo, hi), density=True, color="#bbbbbb", label="steps")
        for t in thresholds:
            if getattr(t, "percept", None) != name:
                continue
            behaviour = str(t.behaviour)
            sign = -1.0 if behaviour == "down" else 1.0
            colour = DOWN_COLOUR if behaviour == "down" else UP_COLOUR
            grid = np.asarray(t.grid)
            if len(grid):
                ax.plot(sign * grid, t.density, color=colour, lw=1.2)
            ax.axvline(
                sign * t.epsilon,
                color=colour,
                ls="--",
                label=f"{behaviour}: epsilon = {t.epsilon:.3g} ({t.rule})",
            )
        ax.set_xlabel(UNITS.get(name, name))
        ax.set_ylabel("density")
        ax.legend(fontsize=7, loc="upper right")
    if title:
        figure.suptitle(title, fontsize=10)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path)
    return path


MAX_STORED_DELTAS = 20_000
"""Samples per percept a run's params keep at most (evenly thinned beyond it)."""


def deltas_record(deltas: Mapping[str, np.ndarray], thresholds: Sequence[object]) -> dict:
    """The deltas and thresholds as a run's params keep them (JSON), so the picture can be drawn
    again from the knowledge base alone (``ontogeny serve``'s action pages)."""
    kept: dict[str, list[float]] = {}
    for name, values in deltas.items():
        v = np.asarray(values, dtype=np.float64)
        v = v[np.isfinite(v)]
        if len(v) > MAX_STORED_DELTAS:
            v = v[np.round(np.linspace(0, len(v) - 1, MAX_STORED_DELTAS)).astype(int)]
        kept[name] = [round(float(x), 5) for x in v]
    return {
        "deltas": kept,
        "thresholds": [
            {
                "percept": t.percept,  # type: ignore[attr-defined]
                "behaviour": str(t.behaviour),  # type: ignore[attr-defined]
                "epsilon": float(t.epsilon),  # type: ignore[attr-defined]
                "rule": str(t.rule),  # type: ignore[attr-defined]
            }
            for t in thresholds
        ],
    }
