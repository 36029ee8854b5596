"""Object kinds from a file: a scenario's ``[[kinds]]``, or a file of nothing but ``[[kinds]]``.

The classification experiment (``ontogeny eval classify --scenario FILE`` / ``--kinds-file FILE``)
runs on the kinds a researcher defines, beside the catalogue's or alone. A scenario file is read
as every scenario is (``sim.scenario.load_scenario``); a kinds file holds only an optional
``description`` and its ``[[kinds]]`` tables, each keeping the rules a scenario's kinds keep
(``sim.objects.check_kind``, a name of its own). Every rule broken is one ``ScenarioError`` naming
the file, the key and the value.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from sim.errors import ScenarioError
from sim.objects import CATALOGUE, ObjectKind
from sim.scenario import load_scenario, scenario_from_dict
from sim.sensors import Pose

_KINDS_FILE_KEYS = ("description", "kinds")


def load_kinds(path: str | Path, *, scenario: bool | None = None) -> tuple[ObjectKind, ...]:
    """The kinds ``path`` defines, in the file's order.

    Args:
        path: a scenario TOML file, or a kinds file (``description`` and ``[[kinds]]`` only).
        scenario: True to read it as a scenario, False as a kinds file; None: a scenario when it
            has a ``[room]`` table.

    Raises:
        ScenarioError: the file is missing, not TOML, breaks a rule, or defines no kind.
    """
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: no such file")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{path}: not valid TOML: {error}") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ScenarioError(f"{path}: cannot read the file: {error}") from None
    if scenario is None:
        scenario = "room" in data
    if scenario:
        kinds = load_scenario(path).own_kinds
    else:
        extra = sorted(set(data) - set(_KINDS_FILE_KEYS))
        if extra:
            raise ScenarioError(
                f"{path}: {extra[0]}: a kinds file holds only {', '.join(_KINDS_FILE_KEYS)} "
                f"(a scenario needs a [room] table), actual keys: {', '.join(sorted(data))}"
            )
        # Checked exactly as a scenario's kinds are: an empty room around them.
        holder = {
            "room": {"width": 8.0, "height": 8.0},
            "robot": {"x": 1.0, "y": 1.0, "theta": 0.0},
            "kinds": data.get("kinds", []),
        }
        kinds = scenario_from_dict(holder, str(path)).own_kinds
    if not kinds:
        raise ScenarioError(f"{path}: kinds: the file defines no [[kinds]] (at least one needed)")
    return tuple(kinds)


def kind_table(kind: ObjectKind) -> dict[str, object]:
    """``kind`` as a scenario's ``[[kinds]]`` table (for a scenario built from a dict)."""
    table: dict[str, object] = {
        "name": kind.name,
        "description": kind.description,
        "mass": kind.mass,
        "floor_mu": kind.floor_mu,
    }
    if kind.polygons:
        table["polygons"] = [[list(p) for p in polygon] for polygon in kind.polygons]
    if kind.circles:
        table["circles"] = [list(c) for c in kind.circles]
    return table


def kind_spec(kind: str | ObjectKind, own: Mapping[str, ObjectKind] | None = None) -> ObjectKind:
    """The kind itself: ``kind`` when given as one, else the file's (``own``) or the catalogue's."""
    if isinstance(kind, ObjectKind):
        return kind
    if own and kind in own:
        return own[kind]
    return CATALOGUE[kind]


def outline_points(kind: ObjectKind, per_circle: int = 360) -> np.ndarray:
    """Points on the kind's outline (its polygons' vertices and edges, its circles), object frame."""
    points = []
    for polygon in kind.polygons:
        corners = np.array(polygon, dtype=np.float64)
        ends = np.roll(corners, -1, axis=0)
        steps = np.linspace(0.0, 1.0, 16, endpoint=False)[:, None, None]
        points.append((corners[None] + steps * (ends - corners)[None]).reshape(-1, 2))
    for cx, cy, r in kind.circles:
        a = np.linspace(0, 2 * math.pi, per_circle, endpoint=False)
        points.append(np.column_stack((cx + r * np.cos(a), cy + r * np.sin(a))))
    return np.concatenate(points)


MAX_ORDER = 64
"""The largest symmetry order ``symmetry_order`` looks for (a polygon of more sides counts as
that of its largest divisor up to it)."""


def symmetry_order(kind: ObjectKind, tolerance: float = 1e-6) -> int:
    """How many times the kind's outline maps onto itself in a turn about its centroid (0: round,
    it maps onto itself at any angle: circles only, all centred on the centroid), from the
    outline itself: the largest n up to ``MAX_ORDER`` such that turning by 2 pi / n moves no
    outline point farther than ``tolerance`` m from the outline."""
    if not kind.polygons and all(math.hypot(cx, cy) < 1e-9 for cx, cy, _ in kind.circles):
        return 0
    outline = outline_points(kind)
    tree = cKDTree(outline)
    for order in range(MAX_ORDER, 1, -1):
        turned = Pose(0.0, 0.0, 2 * math.pi / order).to_world(outline)
        gaps, _ = tree.query(turned, distance_upper_bound=10 * tolerance)
        if gaps.max() < tolerance:
            return order
    return 1
