"""The project's errors: one root, each subclass also the builtin it resembles.

Every message says which rule was broken and which value broke it.
"""

from __future__ import annotations


class OntogenyError(Exception):
    """Raised for any error of Ontogeny above the simulator; the command line prints it and exits 2."""


class KnowledgeBaseError(OntogenyError, ValueError):
    """Raised when a record asserted into the knowledge base breaks a rule of the ontology."""


class RecordError(KnowledgeBaseError):
    """Raised when a record of ``kb.ontology`` is built breaking a rule of the ontology.

    It is a ``KnowledgeBaseError`` (and a ``ValueError``): a record that cannot be built cannot be
    asserted either, and callers catch both alike.
    """


class RoomError(OntogenyError, ValueError):
    """Raised when the room a goal is compiled against is not a rectangle of positive, finite extent."""


class UnknownNameError(OntogenyError, LookupError):
    """Raised when a name (label, place, tracker, concept) is not known to the knowledge base."""


class SchemaVersionError(KnowledgeBaseError):
    """Raised when a knowledge base was written with another schema version than this code's."""


class ReadOnlyError(KnowledgeBaseError, PermissionError):
    """Raised when user SQL, which runs on a read-only connection, tries to write."""


class PerceptionError(OntogenyError, ValueError):
    """Raised when the sensor stream breaks what the perceiver was built for (beam count, field of view)."""


class _Positioned(OntogenyError):
    """An error at a place in a goal text: ``line`` and ``column`` (1-based; 0 when unknown)
    and ``context``, the line with a caret under the place."""

    def __init__(self, message: str, *, line: int = 0, column: int = 0, context: str = "") -> None:
        self.message = message
        self.line = line
        self.column = column
        self.context = context
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = (
            f"line {self.line}, column {self.column}: {self.message}" if self.line else self.message
        )
        return f"{where}\n{self.context.rstrip()}" if self.context else where


class GoalSyntaxError(_Positioned, SyntaxError):
    """Raised when a goal sentence does not follow the goal language's grammar.

    Carries ``line`` and ``column`` (1-based) and ``context``, the offending line with a caret.
    """

    def __init__(self, message: str, *, line: int, column: int, context: str = "") -> None:
        super().__init__(message, line=line, column=column, context=context)


class GoalError(_Positioned, ValueError):
    """Raised when a goal parses but means nothing valid (zero tolerance, a point outside the room).

    Carries ``line`` and ``column`` (1-based) of the offending word.
    """


class GoalNameError(_Positioned, UnknownNameError):
    """Raised when a goal sentence names a label, place or concept that is not known where it is used.

    Carries ``line``, ``column`` (1-based), ``context`` (the line with a caret), ``name`` and
    ``suggestions`` (the closest known names), like ``GoalError``.
    """

    def __init__(
        self,
        message: str,
        *,
        line: int = 0,
        column: int = 0,
        context: str = "",
        name: str = "",
        suggestions: tuple[str, ...] = (),
    ) -> None:
        self.name = name
        self.suggestions = suggestions
        super().__init__(message, line=line, column=column, context=context)


class ShapeError(OntogenyError, ValueError):
    """Raised when a shape percept breaks a rule of Eq 8-13 (too few views, a view without bounding rays)."""


class ConfigurationError(OntogenyError, ValueError):
    """Raised when a setting of a component (grid, localizer, snapshots, trackers, babbler) breaks its rule."""
