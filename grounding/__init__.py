"""Sensorimotor stream -> map, localization, objects, shapes and concepts, learned actions.

The paper's parts are subpackages, each below the next: ``grounding.map`` (the static world's
occupancy grid), ``grounding.localization`` (the robot's pose against it), ``grounding.objects``
(dynamic readings, snapshots, trackers, percepts), ``grounding.shapes`` (views, shapes, concepts,
object pose, recognition) and ``grounding.actions`` (babbling, action learning, control laws,
pushability). At the top: the scan (``grounding.scan``, which every part reads), the pipeline
that runs them per tick (``grounding.pipeline``), the closed loop (``grounding.loop``) and the
compiled kernels' warm-up (``grounding.jit``).

Public names are re-exported lazily, so ``import grounding`` loads no stage it does not name.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

_EXPORTS = {
    "grounding.scan": ("ScanSpec", "clean_ranges", "clean_scan"),
    "grounding.pipeline": ("Perception", "PerceptionConfig", "STAGES"),
    "grounding.loop": ("ClosedLoop", "Driver", "Hold", "Tick"),
    "grounding.jit": ("warm_up", "loaded_kernels"),
    "grounding.map": ("OccupancyGrid", "GridConfig", "ConsistencyMeter", "scan_consistency",
                      "Shapes", "predict_scan"),
    "grounding.localization": ("Localizer", "LocalizerConfig"),
    "grounding.objects": ("MotionConfig", "RecentScans", "SnapshotConfig", "find_snapshots",
                          "min_enclosing_circle", "Trackers", "TrackerConfig", "TrackerUpdate",
                          "Percepts", "angle_of", "dist_of", "robot_percepts", "tracker_percepts"),
    "grounding.shapes": ("ViewConfig", "ViewSelector", "Inspection", "InspectionConfig", "Match",
                         "ShapeConfig", "ShapeModel", "consistent_shape", "error_vectors",
                         "inconsistency", "pack", "shape_distance", "ETA_PAPER",
                         "ConceptLearner", "ShapeConcept", "form_concepts", "ObjectPoses",
                         "object_pose", "Recognizer", "MATCH_BOUND", "match_cost"),
    "grounding.actions": ("Babbler", "DRIVES", "TURNS", "Steps", "TickLog", "TickRecorder",
                          "steps_from_log", "tick_log_from_kb", "SearchConfig", "search_context",
                          "ActionLearning", "LearnedAction", "LearningConfig", "Threshold",
                          "learn_actions", "parzen_threshold", "ControlLawDriver",
                          "PushEpisodes", "push_episodes", "push_records"),
}  # fmt: skip
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}
__all__ = sorted(_WHERE)


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module 'grounding' has no attribute {name!r}")
    return getattr(import_module(_WHERE[name]), name)
