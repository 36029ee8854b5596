"""Percept goals -> plans -> control: backchaining, pose simulation, navigation, execution with named skills, traces."""

from planner.backchain import Aim, Check, Choice, aim_of, backchain
from planner.binding import Binder, ConceptBinder, NearestInView
from planner.execute import Executor
from planner.navigate import FreeSpace, Laws, Path, PathFollower, find_path
from planner.outcome import Budget, Outcome, Result
from planner.paper_actions import PAPER_ACTIONS
from planner.pose_simulation import (
    Candidate,
    DiscPredictor,
    MapPredictor,
    Predictor,
    Simulation,
    simulate_poses,
)
from planner.situation import Observer, Situation
from planner.skills import SKILLS, Segment, Skill
from planner.trace import Trace, as_json, tree

__all__ = [
    "PAPER_ACTIONS",
    "SKILLS",
    "Aim",
    "Binder",
    "Budget",
    "Candidate",
    "Check",
    "ConceptBinder",
    "Choice",
    "DiscPredictor",
    "MapPredictor",
    "Executor",
    "FreeSpace",
    "Laws",
    "NearestInView",
    "Observer",
    "Outcome",
    "Path",
    "PathFollower",
    "Predictor",
    "Result",
    "Segment",
    "Simulation",
    "Situation",
    "Skill",
    "Trace",
    "aim_of",
    "as_json",
    "backchain",
    "find_path",
    "simulate_poses",
    "tree",
]
