"""How well one live view fits a concept's shape: the match cost over the cross pairs, and its bound.

The binder (``planner.binding``) and the recognizer (``grounding.shapes.recognition``) both
decide by it which concept a tracker's view is of.
"""

from __future__ import annotations

import numpy as np

from grounding.shapes.shape import ShapeConfig, ShapeModel, error_vectors
from grounding.shapes.shape_search import cross_terms
from sim.sensors import Pose

__all__ = ["MATCH_BOUND", "match_cost", "match_cost_reference"]

_DISTANCE_POINTS = ShapeConfig().distance_points
"""Readings per view of the shape ``match_cost`` compares a view with (the shape distance's)."""
MATCH_BOUND = 2e-4
"""m^2: the largest match cost (``match_cost``) a live view may have to a concept's prototype and
still be bound to it (about 1.4 cm root mean square per reading). Measured on the push room with
a recycle bin (at four headings) and a crate 1.5 m ahead, the bin's prototype learned by the
robot's own inspection: the bin's live views cost 6e-7 to 8.4e-5, the crate's 2.0e-3 to 3.7e-3;
on views cast from the catalogue's outlines (1 to 3 m), a bin's at most 5e-5, a crate's at least
3.1e-4. A box of about the bin's size (box-medium, box-small) can match one view as well: one view
does not tell them apart."""


def match_cost(shape: ShapeModel, view: ShapeModel, in_object: Pose) -> float:
    """The mean squared error vector between one view and a shape over the cross pairs only.

    ``in_object``: the view's pose in the shape's frame (Eq 14's argmin). d (Eq 13) averages
    over the prototype's own view pairs too, which a single view's few readings barely move; the
    cross pairs (the view's readings against the shape's views and the shape's readings against
    the view) are what says whether this view is of that shape (m^2 per reading and view pair,
    as mu and d are normalised).
    """
    a = shape.thinned(_DISTANCE_POINTS)
    total, pairs = cross_terms(a, view, in_object)  # compiled (``match_cost_reference``)
    return total / max(1, pairs)


def match_cost_reference(shape: ShapeModel, view: ShapeModel, in_object: Pose) -> float:
    """``match_cost`` from the error vectors themselves (``grounding.shapes.shape.error_vectors``), as
    it was computed before the compiled cross cost; kept to test that against."""
    moved = view.with_poses(np.array([in_object.compose(Pose(*view.poses[0]))], dtype=np.float64))
    a = shape.thinned(_DISTANCE_POINTS)
    there = error_vectors(a, moved)
    back = error_vectors(moved, a)
    pairs = there.shape[0] * there.shape[1] + back.shape[0] * back.shape[1]
    return float((np.sum(there**2) + np.sum(back**2)) / max(1, pairs))
