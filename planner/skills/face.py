"""Turn to face: drive a learned action's law on angle(tau) (turning in place, Figure 5's action I) until the angle is in its band."""

from __future__ import annotations

from typing import ClassVar

from planner.skills._law import LawSkill


class Face(LawSkill):
    """Brings the object's angle to its aim with the leaf's angle action (the loop of
    ``planner.skills._law``, with nothing added)."""

    name: ClassVar[str] = "face"
