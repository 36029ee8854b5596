"""Pictures of the simulated world: room, furniture, objects, robot and laser scan (matplotlib, Agg).

``draw_world(ax, truth, scenario, scan=None)`` draws everything on a matplotlib ``Axes``; the
pieces (``draw_room``, ``draw_object``, ``draw_robot``, ``draw_scan``) are there for pictures
that need only some of it (a map with the room's outline, a plan over the room).
``save_world`` writes a PNG through the Agg canvas, without pyplot's global state, so it works
headless and in threads.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from sim.objects import KINDS, ObjectKind
from sim.robot import ROBOT_RADIUS
from sim.scenario import Scenario, wall_polygons
from sim.sensors import LaserScan, Pose
from sim.world import Truth

WALL_COLOUR = "#6b6b6b"
FURNITURE_COLOUR = "#a0a0a0"
ROBOT_COLOUR = "#1f77b4"
SCAN_COLOUR = "#d62728"
_OBJECT_COLOURS = ("#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22")


def draw_room(ax: Axes, scenario: Scenario) -> None:
    """The walls and the static furniture, and the axes framed on the room (equal aspect, m)."""
    for poly in wall_polygons(scenario.width, scenario.height):
        ax.add_patch(Polygon(poly, closed=True, facecolor=WALL_COLOUR, edgecolor="none"))
    for piece in scenario.furniture:
        ax.add_patch(
            Polygon(
                piece.polygon(),
                closed=True,
                facecolor=FURNITURE_COLOUR,
                edgecolor="black",
                linewidth=0.5,
            )
        )
    margin = 0.4
    ax.set_xlim(-margin, scenario.width + margin)
    ax.set_ylim(-margin, scenario.height + margin)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def draw_object(
    ax: Axes,
    kind: str | ObjectKind,
    pose: Pose,
    *,
    colour: str = _OBJECT_COLOURS[0],
    label: str | None = None,
    alpha: float = 0.8,
) -> None:
    """One object of ``kind`` at ``pose``: its cross-section, filled, and a label.

    ``kind`` is an ``ObjectKind`` (a scenario's, ``Scenario.kind(name)``) or a catalogue name.
    """
    spec = KINDS[kind] if isinstance(kind, str) else kind
    for poly in spec.polygons:
        ax.add_patch(
            Polygon(
                Pose(*pose).to_world(poly),
                closed=True,
                facecolor=colour,
                edgecolor="black",
                linewidth=0.6,
                alpha=alpha,
            )
        )
    for cx, cy, r in spec.circles:
        (centre,) = Pose(*pose).to_world([(cx, cy)])
        ax.add_patch(
            Circle(
                tuple(centre), r, facecolor=colour, edgecolor="black", linewidth=0.6, alpha=alpha
            )
        )
    if label:
        ax.annotate(
            label, (pose.x, pose.y + spec.radius + 0.05), ha="center", va="bottom", fontsize=7
        )


def draw_robot(ax: Axes, pose: Pose, *, colour: str = ROBOT_COLOUR, alpha: float = 0.9) -> None:
    """The robot's disc at ``pose`` and a line along its heading."""
    ax.add_patch(
        Circle(
            (pose.x, pose.y),
            ROBOT_RADIUS,
            facecolor=colour,
            edgecolor="black",
            linewidth=0.6,
            alpha=alpha,
        )
    )
    ax.plot(
        [pose.x, pose.x + ROBOT_RADIUS * math.cos(pose.theta)],
        [pose.y, pose.y + ROBOT_RADIUS * math.sin(pose.theta)],
        color="white",
        linewidth=1.5,
    )


def scan_endpoints(pose: Pose, scan: LaserScan) -> np.ndarray:
    """The world-frame endpoints (k, 2) of the readings that returned (below ``range_max``)."""
    ranges = np.asarray(scan.ranges, dtype=float)
    keep = np.isfinite(ranges) & (ranges < scan.range_max) & (ranges >= scan.range_min)
    angles = pose.theta + scan.bearings()[keep]
    r = ranges[keep]
    return np.column_stack((pose.x + r * np.cos(angles), pose.y + r * np.sin(angles)))


def draw_scan(
    ax: Axes, pose: Pose, scan: LaserScan, *, colour: str = SCAN_COLOUR, rays: bool = True
) -> None:
    """The scan taken from ``pose``: its endpoints as dots, and faint rays to them."""
    ends = scan_endpoints(pose, scan)
    if rays and len(ends):
        xs = np.column_stack((np.full(len(ends), pose.x), ends[:, 0], np.full(len(ends), np.nan)))
        ys = np.column_stack((np.full(len(ends), pose.y), ends[:, 1], np.full(len(ends), np.nan)))
        ax.plot(xs.ravel(), ys.ravel(), color=colour, linewidth=0.3, alpha=0.25)
    ax.plot(ends[:, 0], ends[:, 1], ".", color=colour, markersize=2.5)


def draw_world(
    ax: Axes,
    truth: Truth,
    scenario: Scenario,
    scan: LaserScan | None = None,
    *,
    trail: np.ndarray | None = None,
) -> None:
    """The whole world as it is: room, furniture, present objects, the robot and its last scan.

    Args:
        ax: where to draw.
        truth: the world's true state (``World.truth()``).
        scenario: its room, furniture and kinds.
        scan: the last scan, drawn from the robot's true pose (optional).
        trail: float (k, 2) positions the robot went through, drawn as a line (optional).
    """
    draw_room(ax, scenario)
    if trail is not None and len(trail):
        ax.plot(trail[:, 0], trail[:, 1], color=ROBOT_COLOUR, linewidth=0.8, alpha=0.5)
    for i, obj in enumerate(truth.objects.values()):
        if obj.present:
            colour = _OBJECT_COLOURS[i % len(_OBJECT_COLOURS)]
            draw_object(ax, scenario.kind(obj.kind), obj.pose, colour=colour, label=obj.name)
    if scan is not None:
        draw_scan(ax, truth.robot, scan)
    draw_robot(ax, truth.robot)


def save_world(
    path: Path | str,
    truth: Truth,
    scenario: Scenario,
    scan: LaserScan | None = None,
    *,
    trail: np.ndarray | None = None,
    title: str | None = None,
) -> Path:
    """Draw the world (``draw_world``) into a PNG at ``path``; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(2.0 + 1.3 * scenario.width, 1.2 + 1.3 * scenario.height))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    draw_world(ax, truth, scenario, scan, trail=trail)
    ax.set_title(title if title is not None else f"{scenario.name} at t = {truth.t:g} s")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path
