"""Sensorimotor stream -> occupancy map, localization, snapshots, trackers, percepts.

Public names are re-exported lazily, so importing one stage does not compile the others.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

_EXPORTS = {
    "grounding.pipeline": ("Perception", "PerceptionConfig", "Percepts", "STAGES"),
    "grounding.scan": ("ScanSpec", "clean_ranges", "clean_scan"),
    "grounding.occupancy": ("OccupancyGrid", "GridConfig"),
    "grounding.consistency": ("ConsistencyMeter", "scan_consistency"),
    "grounding.localization": ("Localizer", "LocalizerConfig"),
    "grounding.scan_prediction": ("Shapes", "predict_scan"),
    "grounding.snapshots": ("SnapshotConfig", "find_snapshots", "min_enclosing_circle"),
    "grounding.motion": ("MotionConfig", "RecentScans"),
    "grounding.trackers": ("Trackers", "TrackerConfig", "TrackerUpdate"),
    "grounding.percepts": ("angle_of", "dist_of", "robot_percepts", "tracker_percepts"),
    "grounding.babbling": ("Babbler", "DRIVES", "TURNS"),
    "grounding.loop": ("ClosedLoop", "Driver", "Hold", "Tick"),
    "grounding.jit": ("warm_up", "loaded_kernels"),
}
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}
__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module 'grounding' has no attribute {name!r}")
    return getattr(import_module(_WHERE[name]), name)
