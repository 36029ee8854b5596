"""Pictures of shapes and classification: Figure 4 (learned shape models) and Figure 6 (accuracy).

``save_shapes`` draws a learned shape model of every kind, its readings in the object frame after
the consistent-shape optimisation, with the kind's true outline where the object really lay (the
simulator's truth, for reference only). ``save_curve`` draws
accuracy against training examples per kind with standard deviations, the chance level and the
perfect learner, like Figure 6; ``save_distances`` the same-kind and different-kind distance
histograms with eta. All write PNGs through the Agg canvas.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from grounding.shapes.shape import ShapeModel
from sim.objects import CATALOGUE, ObjectKind
from sim.sensors import Pose


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=110)
    return path


def save_shapes(
    shapes: Mapping[str, Sequence[ShapeModel | None]],
    path: Path,
    truths: Mapping[str, Sequence[Pose]] | None = None,
    *,
    title: str | None = None,
    specs: Mapping[str, ObjectKind] | None = None,
) -> Path:
    """Figure 4: for each kind, its first learned shape model (readings in the object frame).

    With ``truths`` (each shape's object's true pose in the map, evaluation only) the kind's true
    outline is drawn where it really lay, in the shape's frame (``ShapeModel.origin``). ``title``
    replaces the figure's title (which speaks of the true outlines).
    """
    kinds = list(shapes)
    cols = min(5, len(kinds))
    rows = math.ceil(len(kinds) / cols)
    fig = Figure(figsize=(3.0 * cols, 3.1 * rows))
    colours = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e"]
    for index, kind in enumerate(kinds):
        ax = fig.add_subplot(rows, cols, index + 1)
        spec = (specs or {}).get(kind) or CATALOGUE.get(kind)
        limit = (spec.radius if spec else 0.4) + 0.15
        for k, shape in enumerate(shapes[kind][:1]):
            if shape is None:
                continue
            points = shape.world_points()
            ax.scatter(points[:, 0], points[:, 1], s=3, color=colours[k % len(colours)])
        first_shape = shapes[kind][0] if shapes[kind] else None
        place = Pose(0.0, 0.0, 0.0)
        if truths and first_shape is not None:
            place = first_shape.origin.relative(truths[kind][0])
        if spec is not None:
            for polygon in spec.polygons:
                outline = place.to_world(np.array(polygon, dtype=np.float64))
                ax.add_patch(
                    Polygon(outline, closed=True, fill=False, ls=":", lw=0.8, color="grey")
                )
            for cx, cy, r in spec.circles:
                centre = place.to_world(np.array([[cx, cy]]))[0]
                ax.add_patch(Circle(tuple(centre), r, fill=False, ls=":", lw=0.8, color="grey"))
        first = next((s for s in shapes[kind] if s is not None), None)
        mu = f"mu = {first.mu:.1e} m^2, {first.n_views} views" if first else "no shape"
        ax.set_title(f"{kind}\n{mu}", fontsize=8)
        ax.set_xlim(-limit, limit)
        ax.set_ylim(-limit, limit)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=6)
    fig.suptitle(
        title
        or "Learned shape models (readings in the object frame after the optimisation); dotted: "
        "the kind's true outline where it lay (from the simulator's truth, for reference)",
        fontsize=9,
    )
    fig.tight_layout()
    return _save(fig, path)


def save_curve(result: Mapping[str, object], path: Path) -> Path:
    """Figure 6: accuracy against training examples per kind, mean and sd, with the paper's
    statements (perfect learner, chance) beside."""
    fig = Figure(figsize=(6.4, 4.2))
    ax = fig.add_subplot(1, 1, 1)
    for key, label, colour in (
        ("curve", f"ours, eta = {result['eta']:.2g} (calibrated)", "#1f77b4"),
        ("curve_at_paper_eta", f"ours, eta = {result['eta_paper']} (the paper's)", "#ff7f0e"),
    ):
        curve = result.get(key) or []
        x = [c["examples_per_kind"] for c in curve]  # type: ignore[index]
        y = [100 * c["accuracy_mean"] for c in curve]  # type: ignore[index]
        e = [100 * c["accuracy_sd"] for c in curve]  # type: ignore[index]
        ax.errorbar(x, y, yerr=e, marker="o", capsize=3, label=label, color=colour)
    kinds = result["kinds"]
    n = len(kinds)  # type: ignore[arg-type]
    ax.axhline(
        100,
        color="green",
        ls="--",
        lw=0.8,
        label="perfect learner (paper: 100% from one per class)",
    )
    ax.axhline(100 / n, color="grey", ls=":", lw=0.8, label=f"chance (1/{n})")
    ax.set_xlabel("training examples per kind")
    ax.set_ylabel("classification accuracy (%)")
    ax.set_ylim(0, 105)
    ax.set_title(
        f"Figure 6 reproduced: {n} kinds x {result['occasions_per_kind']} occasions, "
        f"{result['folds']}-fold stratified CV, seeds {result['seeds']}",
        fontsize=9,
    )
    ticks = sorted({c["examples_per_kind"] for c in result.get("curve") or []})  # type: ignore[index, union-attr]
    if ticks:
        ax.set_xticks(ticks)
    ax.legend(fontsize=7, loc="center right")
    fig.tight_layout()
    return _save(fig, path)


def save_distances(
    same: Sequence[float], different: Sequence[float], eta: float, eta_paper: float, path: Path
) -> Path:
    """Histograms of log10 d for same-kind and different-kind pairs, with both etas."""
    fig = Figure(figsize=(6.4, 3.6))
    ax = fig.add_subplot(1, 1, 1)
    floor = 1e-8
    bins = np.linspace(-7, 1, 60)
    for values, label, colour in (
        (same, "same kind", "#2ca02c"),
        (different, "different kinds", "#d62728"),
    ):
        v = np.log10(np.maximum(np.asarray(values, dtype=float), floor))
        ax.hist(
            v, bins=bins, alpha=0.6, label=f"{label} ({len(v)} pairs)", color=colour, density=True
        )
    ax.axvline(math.log10(eta), color="#1f77b4", label=f"eta = {eta:.2g} (calibrated)")
    ax.axvline(math.log10(eta_paper), color="#ff7f0e", ls="--", label=f"eta = {eta_paper} (paper)")
    ax.set_xlabel("log10 d(A, B)  (m^2 per reading and view pair)")
    ax.set_ylabel("density")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, path)
