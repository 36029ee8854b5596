"""Sensorimotor stream -> map, localization, snapshots, trackers, percepts, shapes, concepts.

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
    "grounding.views": ("ViewConfig", "ViewSelector"),
    "grounding.inspection": ("Inspection", "InspectionConfig"),
    "grounding.shapes": (
        "Match",
        "ShapeConfig",
        "ShapeModel",
        "consistent_shape",
        "error_vectors",
        "inconsistency",
        "pack",
        "shape_distance",
    ),
    "grounding.concepts": ("ETA_PAPER", "ConceptLearner", "ShapeConcept", "form_concepts"),
    "grounding.object_pose": ("ObjectPoses", "object_pose"),
    "grounding.jit": ("warm_up", "loaded_kernels"),
    "grounding.action_data": (
        "Steps",
        "TickLog",
        "TickRecorder",
        "steps_from_log",
        "tick_log_from_kb",
    ),
    "grounding.contexts": ("SearchConfig", "search_context"),
    "grounding.actions": (
        "ActionLearning",
        "LearnedAction",
        "LearningConfig",
        "Threshold",
        "learn_actions",
        "parzen_threshold",
    ),
    "grounding.control_law": ("ControlLawDriver",),
    "grounding.pushability": ("PushEpisodes", "push_episodes", "push_records"),
}
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}
__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module 'grounding' has no attribute {name!r}")
    return getattr(import_module(_WHERE[name]), name)
