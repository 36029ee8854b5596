"""The world: pymunk physics, the robot, its laser and odometry, objects, scenarios, log replay.

Public names are re-exported lazily, so ``import sim.sensors`` (all that grounding and the
planner may use) stays light and does not load the physics.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

_EXPORTS = {
    "sim.sensors": (
        "Body",
        "LaserScan",
        "MotorCommand",
        "Odometry",
        "Pose",
        "SensorFrame",
        "STOP",
        "TICK",
        "MAX_DRIVE",
        "MAX_TURN",
        "N_BEAMS",
    ),
    "sim.errors": ("SimError", "ScenarioError", "ObjectKindError", "LogFormatError", "LayoutError"),
    "sim.world": ("World", "Truth", "ObjectTruth"),
    "sim.scenario": (
        "Scenario",
        "WalkerSpec",
        "load_scenario",
        "random_scenario",
        "SCENARIO_NAMES",
    ),
    "sim.walkers": ("WalkPath",),
    "sim.objects": ("CATALOGUE", "KINDS", "WALKER_KINDS", "ObjectKind"),
    "sim.odometry": ("OdometryNoise",),
    "sim.lidar": ("Lidar", "LidarConfig", "Geometry", "cast_rays", "shape_geometry"),
    "sim.replay": ("Replay", "read_log", "LogLayout", "LOG_RANGE_MAX", "LOG_FOV"),
    "sim.bag": ("BagReplay", "BagContents", "read_bag"),
}
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}
__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module 'sim' has no attribute {name!r}")
    return getattr(import_module(_WHERE[name]), name)
