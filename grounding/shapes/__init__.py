"""Shapes and concepts (Eq 8-14): situated views, consistent shapes, d(A, B), concepts, object pose, inspection, recognition."""

from grounding.shapes.concepts import ETA_PAPER, ConceptLearner, ShapeConcept, form_concepts
from grounding.shapes.inspection import Inspection, InspectionConfig
from grounding.shapes.match import MATCH_BOUND, match_cost
from grounding.shapes.object_pose import ObjectPoses, object_pose
from grounding.shapes.recognition import Recognizer
from grounding.shapes.shape import (
    ShapeConfig,
    ShapeModel,
    consistent_shape,
    error_vectors,
    inconsistency,
    pack,
)
from grounding.shapes.shape_search import Match, distance, refine_match, shape_distance
from grounding.shapes.views import ViewConfig, ViewSelector

__all__ = [
    "ConceptLearner",
    "ETA_PAPER",
    "Inspection",
    "InspectionConfig",
    "MATCH_BOUND",
    "Match",
    "ObjectPoses",
    "Recognizer",
    "ShapeConcept",
    "ShapeConfig",
    "ShapeModel",
    "ViewConfig",
    "ViewSelector",
    "consistent_shape",
    "distance",
    "error_vectors",
    "form_concepts",
    "inconsistency",
    "match_cost",
    "object_pose",
    "pack",
    "refine_match",
    "shape_distance",
]
