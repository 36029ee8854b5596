"""The goal language: sentences -> syntax tree (``parse``) -> percept goals (``compile``)."""

from dsl.ast import (
    Approach,
    Center,
    ConceptRef,
    Define,
    Distance,
    Face,
    LabelRef,
    NamedPlace,
    Place,
    Point,
    Script,
    Sequence,
    TrackerRef,
    format_script,
    format_tree,
)
from dsl.compiler import Names, compile, compile_goals, compile_sentences
from dsl.parser import parse

__all__ = [
    "Approach",
    "Center",
    "ConceptRef",
    "Define",
    "Distance",
    "Face",
    "LabelRef",
    "NamedPlace",
    "Names",
    "Place",
    "Point",
    "Script",
    "Sequence",
    "TrackerRef",
    "compile",
    "compile_goals",
    "compile_sentences",
    "format_script",
    "format_tree",
    "parse",
]
