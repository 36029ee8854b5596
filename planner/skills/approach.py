"""Approach: drive a learned action's law on dist(tau) (Figure 5's action II or its mirror) until the distance is at its aim.

Any other scalar percept's action runs the same way, under this name: nothing is added to the
loop of ``planner.skills._law``.
"""

from __future__ import annotations

from typing import ClassVar

from planner.skills._law import LawSkill


class Approach(LawSkill):
    """Brings the object's dist to its aim with the leaf's dist action (driving towards it, or
    away with the mirror)."""

    name: ClassVar[str] = "approach"
