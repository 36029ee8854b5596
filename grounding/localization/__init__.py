"""Localization: scan-to-map matching seeded by odometry, the scan's information, loc(rho) and head(rho)."""

from grounding.localization.borrowed import borrowed, borrowed_field, borrowed_surfaces
from grounding.localization.constraint import covariance, scan_constraint, weak_direction
from grounding.localization.localizer import Localizer, LocalizerConfig
from grounding.localization.matching import (
    GaussNewton,
    Prior,
    ScanPoints,
    match_field,
    match_surfaces,
    scan_points,
)

__all__ = [
    "GaussNewton",
    "Localizer",
    "LocalizerConfig",
    "Prior",
    "ScanPoints",
    "borrowed",
    "borrowed_field",
    "borrowed_surfaces",
    "covariance",
    "match_field",
    "match_surfaces",
    "scan_constraint",
    "scan_points",
    "weak_direction",
]
