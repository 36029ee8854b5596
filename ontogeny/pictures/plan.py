"""A plan drawn like the paper's Figure 7: the robot's and the object's paths, the goal x, the trace beside.

The shaded shapes are the robot's percepts of itself and of the object (its pose estimates and
loc(tau)) along the way; the start poses are unshaded; the goal location is marked x. When the
simulator's truth is given (evaluation), its paths are drawn thin and dashed beside. The
explanation trace is printed beside the map, as ``ontogeny trace`` prints it.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from rich.console import Console

from kb.ontology import Plan
from ontogeny.pictures.world import ROBOT_COLOUR, draw_room
from planner.trace import tree
from sim.robot import ROBOT_RADIUS
from sim.scenario import Scenario

OBJECT_COLOUR = "#2ca02c"
TREE_LINES = 70
"""Trace lines printed beside the map at most (the rest is elided)."""


def trace_text(plan: Plan, width: int = 96) -> str:
    """The trace as plain text, as ``ontogeny trace`` prints it."""
    console = Console(record=True, width=width, file=io.StringIO())
    console.print(tree(plan))
    return console.export_text()


def _rows(plan: Plan) -> np.ndarray:
    path = plan.steps[0].data.get("path", []) if plan.steps else []
    rows = np.array(
        [[math.nan if v is None else v for v in r] for r in path if len(r) >= 6], dtype=float
    )
    return rows.reshape(-1, 6)


def _goal_point(plan: Plan) -> tuple[float, float] | None:
    for step in plan.steps:
        target = step.data.get("target") if isinstance(step.data, dict) else None
        if isinstance(target, list | tuple) and len(target) == 2:
            return (float(target[0]), float(target[1]))
    return None


def draw_plan(
    plan: Plan,
    out: Path,
    *,
    scenario: Scenario | None = None,
    truth_path: Sequence[Sequence[float]] = (),
    goal_point: tuple[float, float] | None = None,
    size: float = 0.23,
) -> Path:
    """Write the Figure 7-like picture of ``plan`` to ``out`` (a PNG) and return its path.

    Args:
        plan: a stored plan whose root step holds ``path`` rows (t, x, y, theta, loc x, loc y).
        out: the PNG's path.
        scenario: the room to draw (else the paths' extent is framed).
        truth_path: the simulator's (t, x, y, theta, object x, object y) rows, for evaluation.
        goal_point: where the object should go (a ``place`` goal), marked x.
        size: the object's radius to draw, m.
    """
    rows = _rows(plan)
    fig = Figure(figsize=(17, 7.5), dpi=100)
    ax = fig.add_axes((0.04, 0.08, 0.42, 0.85))
    text_ax = fig.add_axes((0.48, 0.02, 0.51, 0.96))
    text_ax.axis("off")
    if scenario is not None:
        draw_room(ax, scenario)
    else:
        ax.set_aspect("equal")
    if len(rows):
        ax.plot(rows[:, 1], rows[:, 2], color=ROBOT_COLOUR, lw=1.2, label="robot (its estimate)")
        seen = ~np.isnan(rows[:, 4])
        ax.plot(
            rows[seen, 4],
            rows[seen, 5],
            color=OBJECT_COLOUR,
            lw=1.2,
            label="loc(tau) (its percept)",
        )
        step = max(1, len(rows) // 25)
        for r in rows[::step]:
            ax.add_patch(Circle((r[1], r[2]), ROBOT_RADIUS, color=ROBOT_COLOUR, alpha=0.12, lw=0))
            if not math.isnan(r[4]):
                ax.add_patch(Circle((r[4], r[5]), size, color=OBJECT_COLOUR, alpha=0.12, lw=0))
        start, end = rows[0], rows[-1]
        _robot(ax, start, fill=False)
        _robot(ax, end, fill=True)
        first = rows[seen][0] if seen.any() else None
        if first is not None:
            ax.add_patch(Circle((first[4], first[5]), size, fill=False, ec=OBJECT_COLOUR, lw=1.5))
        if seen.any():
            last = rows[seen][-1]
            ax.add_patch(Circle((last[4], last[5]), size, color=OBJECT_COLOUR, alpha=0.5, lw=0))
        if scenario is None:
            xs = np.concatenate([rows[:, 1], rows[seen, 4]])
            ys = np.concatenate([rows[:, 2], rows[seen, 5]])
            ax.set_xlim(xs.min() - 0.6, xs.max() + 0.6)
            ax.set_ylim(ys.min() - 0.6, ys.max() + 0.6)
    truth = np.array([r for r in truth_path if len(r) >= 6], dtype=float).reshape(-1, 6)
    if len(truth):
        ax.plot(truth[:, 1], truth[:, 2], color="black", lw=0.7, ls="--", label="robot (truth)")
        ok = ~np.isnan(truth[:, 4])
        ax.plot(truth[ok, 4], truth[ok, 5], color="#555555", lw=0.7, ls=":", label="object (truth)")
    goal_point = goal_point or _goal_point(plan)
    if goal_point is not None:
        ax.plot(*goal_point, marker="x", color="red", ms=12, mew=2.5, ls="none", label="goal")
    ax.set_title(f"{plan.goal} -> {plan.status}", fontsize=10)
    ax.legend(loc="lower left", fontsize=7)
    lines = trace_text(plan).splitlines()
    if len(lines) > TREE_LINES:
        lines = [
            *lines[: TREE_LINES - 8],
            f"... ({len(lines) - TREE_LINES + 1} more lines) ...",
            *lines[-7:],
        ]
    text_ax.text(0.0, 1.0, "\n".join(lines), family="monospace", fontsize=6.3, va="top", ha="left")
    out.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig).print_png(str(out))
    return out


def _robot(ax, row: np.ndarray, *, fill: bool) -> None:  # noqa: ANN001 - a matplotlib Axes
    x, y, theta = row[1], row[2], row[3]
    ax.add_patch(
        Circle(
            (x, y),
            ROBOT_RADIUS,
            fill=fill,
            ec=ROBOT_COLOUR,
            fc=ROBOT_COLOUR if fill else "none",
            alpha=0.6 if fill else 1.0,
            lw=1.5,
        )
    )
    ax.plot(
        [x, x + ROBOT_RADIUS * math.cos(theta)],
        [y, y + ROBOT_RADIUS * math.sin(theta)],
        color="black",
        lw=1,
    )
