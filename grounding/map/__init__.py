"""The map under the static-world assumption: occupancy grid, integration, footprint clearing, surfaces, consistency, scan prediction."""

from grounding.map.consistency import ConsistencyMeter, scan_consistency
from grounding.map.footprint import clear_footprint, footprint_radius
from grounding.map.grid_config import GridConfig
from grounding.map.integration import PosedScan, UpdateRules, integrate_scan
from grounding.map.occupancy import OccupancyGrid, ScanObserver
from grounding.map.scan_prediction import Shapes, predict_scan
from grounding.map.static_map import ClearView, FieldView, StaticMap, SurfaceView
from grounding.map.surfaces import fit_surface, surface_near, surface_of

__all__ = [
    "ClearView",
    "ConsistencyMeter",
    "FieldView",
    "GridConfig",
    "OccupancyGrid",
    "PosedScan",
    "ScanObserver",
    "Shapes",
    "StaticMap",
    "SurfaceView",
    "UpdateRules",
    "clear_footprint",
    "fit_surface",
    "footprint_radius",
    "integrate_scan",
    "predict_scan",
    "scan_consistency",
    "surface_near",
    "surface_of",
]
