"""The planner's skills: the ways of acting on the closed loop, one module each, all with one interface (``Skill``), named in the trace."""

from planner.skills.approach import Approach
from planner.skills.back_out import BackOut
from planner.skills.base import Actor, Segment, Skill
from planner.skills.dock import Dock
from planner.skills.face import Face
from planner.skills.push import Push
from planner.skills.search import Search
from planner.skills.standoff import Standoff

SKILLS: dict[str, type] = {
    skill.name: skill for skill in (Face, Approach, Standoff, Dock, Push, BackOut, Search)
}
"""Every skill by the name the trace gives it."""

__all__ = [
    "SKILLS",
    "Actor",
    "Approach",
    "BackOut",
    "Dock",
    "Face",
    "Push",
    "Search",
    "Segment",
    "Skill",
    "Standoff",
]
