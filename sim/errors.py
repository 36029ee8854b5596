"""The simulator's errors (``sim`` imports nothing of ours, so it has its own root)."""

from __future__ import annotations


class SimError(ValueError):
    """Raised when input to the simulator (a scenario, a log, a command) breaks a rule."""


class ScenarioError(SimError):
    """Raised when a scenario file or definition is invalid; names the file, the key and the rule."""


class ObjectKindError(SimError):
    """Raised when an object kind breaks a rule (a mass that is not positive, a polygon that is not
    convex and counter-clockwise); ``field`` names the part (``mass``, ``polygons[1]``; empty for
    the kind as a whole) and ``rule`` says what is wrong with which value."""

    def __init__(self, name: str, field: str, rule: str) -> None:
        self.name = name
        self.field = field
        self.rule = rule
        super().__init__(f"{name}: {field} {rule}" if field else f"{name}: {rule}")


class LogFormatError(SimError):
    """Raised when a recorded log has a line that does not parse; names the file and line number."""


class LayoutError(SimError):
    """Raised when a laser layout given for a recording (field of view, range limits, mount)
    breaks its rule or contradicts the recording's data; names the value and the rule."""
