"""Objects (Eq 6-7): dynamic readings, snapshots, trackers, an object's extent, and the percepts supp, angle, dist."""

from grounding.objects.extent import ExtentConfig, released_outline
from grounding.objects.motion import RecentScans, held_readings, receding_readings, within_circles
from grounding.objects.motion_config import MotionConfig
from grounding.objects.percepts import (
    DEFAULT_HOLD,
    Percepts,
    angle_of,
    dist_of,
    robot_percepts,
    tracker_percepts,
)
from grounding.objects.snapshots import SnapshotConfig, find_snapshots, min_enclosing_circle
from grounding.objects.through import through_readings
from grounding.objects.trackers import TrackerConfig, Trackers, TrackerUpdate
from grounding.objects.unseen_floor import beside_dynamic, near_trackers, other_side

__all__ = [
    "DEFAULT_HOLD",
    "ExtentConfig",
    "MotionConfig",
    "Percepts",
    "RecentScans",
    "SnapshotConfig",
    "TrackerConfig",
    "TrackerUpdate",
    "Trackers",
    "angle_of",
    "beside_dynamic",
    "dist_of",
    "find_snapshots",
    "held_readings",
    "min_enclosing_circle",
    "near_trackers",
    "other_side",
    "receding_readings",
    "released_outline",
    "robot_percepts",
    "through_readings",
    "tracker_percepts",
    "within_circles",
]
