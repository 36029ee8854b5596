"""The knowledge base: typed assertions and reads of the ontology over any SQLAlchemy URL.

``KnowledgeBase.open(url)`` creates the schema of ``kb.schema`` in an empty database, refuses one of
another schema version, and on SQLite turns on WAL, foreign keys and a busy timeout. Every write is
one transaction: a batch is validated and written whole or not at all. ``query`` runs ONE statement
of a user's SQL on a read-only connection. ``RunWriter`` buffers the perception stream of a run,
tick by tick, into such batches.

>>> from kb.ontology import Percept, Run, Tracker
>>> with KnowledgeBase.open("sqlite://") as kb:
...     run = kb.begin_run(Run("empty-room", seed=1))
...     kb.assert_trackers(run, [Tracker(1, started=0.0)])
...     kb.assert_percepts(run, [Percept(1, 0.0, "dist", 1.5), Percept(1, 0.1, "dist", 1.25)])
...     kb.percept_series(run, 1, "dist").values.tolist()
2
[1.5, 1.25]
"""

from __future__ import annotations

from sqlalchemy.engine import URL

from kb.store.actions import Actions
from kb.store.codecs import MAX_BEAMS
from kb.store.concepts import Concepts
from kb.store.engines import BUSY_TIMEOUT_S, DEFAULT_URL, open_engine
from kb.store.guard import READ_ONLY_WITHOUT_ARGUMENT, READ_PRAGMAS, UserSql, _statement_count
from kb.store.plans import Plans, StoredGoal
from kb.store.pushability import Pushabilities
from kb.store.streams import PerceptSeries, Streams
from kb.store.versioning import Versioning
from kb.store.writer import PerceptsLike, RunWriter

__all__ = [
    "BUSY_TIMEOUT_S",
    "DEFAULT_URL",
    "MAX_BEAMS",
    "READ_ONLY_WITHOUT_ARGUMENT",
    "READ_PRAGMAS",
    "KnowledgeBase",
    "PerceptSeries",
    "PerceptsLike",
    "RunWriter",
    "StoredGoal",
    "_statement_count",
]


class KnowledgeBase(Versioning, Streams, Concepts, Actions, Pushabilities, Plans, UserSql):
    """The robot's knowledge base over one SQLAlchemy engine. Open it with ``KnowledgeBase.open``.

    A façade over the store's rooms, one mixin each: ``Versioning`` (schema), ``Runs`` and
    ``Streams`` (the perception stream), ``Concepts`` (shapes, concepts, labels, places),
    ``Actions``, ``Pushabilities`` (the push action per concept), ``Plans`` (goals and plans) and ``UserSql`` (counts and read-only SQL), all on
    ``Engines`` (the engine, its caches and write transactions).
    """

    @classmethod
    def open(cls, url: str | URL = DEFAULT_URL, *, create: bool = True) -> KnowledgeBase:
        """Open (and, if empty and ``create``, initialise) the knowledge base at ``url``.

        Args:
            url: any SQLAlchemy URL; ``sqlite:///ontogeny.db`` is a file in the working directory,
                ``sqlite://`` one in memory.
            create: create the schema in an empty database; if False an empty or missing one is
                an error (the readers' commands use this).

        Raises:
            SchemaVersionError: the database was written with another schema version.
            KnowledgeBaseError: it is not a knowledge base, or cannot be opened.
        """
        engine, shown = open_engine(url, create)
        kb = cls(engine, shown)
        try:
            kb._prepare(create)
        except BaseException:
            engine.dispose()
            raise
        return kb

    def writer(self, run_id: int, *, every: int = 100) -> RunWriter:
        """A ``RunWriter`` for run ``run_id`` that commits every ``every`` ticks."""
        return RunWriter(self, run_id, every=every)
