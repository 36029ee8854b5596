"""Engines and transactions: opening a URL, SQLite's connection settings, one write transaction."""

from __future__ import annotations

import sqlite3
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Self
from urllib.parse import quote

from sqlalchemy import Connection, Engine, create_engine, event
from sqlalchemy.engine import URL, make_url
from sqlalchemy.exc import DBAPIError, SQLAlchemyError
from sqlalchemy.pool import StaticPool

from kb.errors import KnowledgeBaseError
from kb.store.codecs import _Beams

DEFAULT_URL = "sqlite:///ontogeny.db"
BUSY_TIMEOUT_S = 30.0
"""How long a SQLite connection waits for another's write lock before giving up, s."""


def _sqlite_connect(dbapi_connection: sqlite3.Connection, _record: object) -> None:
    """Per connection: our own transactions (see ``_sqlite_begin``), WAL, foreign keys, busy timeout."""
    # pysqlite's own BEGIN handling defers it to the first write, which gives readers no
    # snapshot; SQLAlchemy's recipe is to switch it off and emit BEGIN ourselves.
    dbapi_connection.isolation_level = None
    cursor = dbapi_connection.cursor()
    cursor.execute(f"PRAGMA busy_timeout = {int(BUSY_TIMEOUT_S * 1000)}")
    cursor.execute("PRAGMA foreign_keys = ON")
    mode = cursor.execute("PRAGMA journal_mode = WAL").fetchone()[0]
    if mode not in ("wal", "memory"):
        raise KnowledgeBaseError(f"the SQLite journal must be in WAL mode, actual mode: {mode}")
    # NORMAL loses nothing committed when the process dies (only on power loss); FULL fsyncs every batch.
    cursor.execute("PRAGMA synchronous = NORMAL")
    # The percept index of a long run outgrows SQLite's 2 MiB default; re-reading it costs CPU.
    cursor.execute("PRAGMA cache_size = -65536")
    cursor.close()


def _sqlite_begin(conn: Connection) -> None:
    # A writer takes the write lock at BEGIN: upgrading a read lock later can fail at once with
    # SQLITE_BUSY, without the busy timeout.
    conn.exec_driver_sql(
        "BEGIN IMMEDIATE" if conn.get_execution_options().get("kb_write") else "BEGIN"
    )


def _one_line(error: BaseException) -> str:
    """The database's own message of an error, on one line."""
    orig = getattr(error, "orig", None) or error
    lines = [line.strip() for line in str(orig).strip().splitlines() if line.strip()]
    return lines[0] if lines else type(orig).__name__


def _refuse_foreign(tables: Iterable[str], url: str) -> None:
    names = sorted(tables)
    if names:
        raise KnowledgeBaseError(
            f"{url} holds tables ({', '.join(names[:5])}) but no meta "
            f"table: it is not an ontogeny knowledge base"
        )


def _look_read_only(path: Path, url: str) -> None:
    """Refuse a SQLite file that is not a knowledge base, reading it only (``mode=ro``)."""
    try:
        conn = sqlite3.connect(f"file:{quote(str(path.resolve()))}?mode=ro", uri=True)
    except sqlite3.Error as error:
        raise KnowledgeBaseError(f"cannot open the knowledge base at {url}: {error}") from None
    try:
        tables = [
            name for (name,) in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")
        ]
    except sqlite3.Error as error:
        raise KnowledgeBaseError(f"cannot open the knowledge base at {url}: {error}") from None
    finally:
        conn.close()
    if not tables:
        raise KnowledgeBaseError(f"no knowledge base at {url} (the database is empty)")
    if "meta" not in tables:
        _refuse_foreign(tables, url)


def open_engine(url: str | URL, create: bool) -> tuple[Engine, str]:
    """An engine for ``url`` with the dialect's connection settings, and the URL as shown.

    Raises:
        KnowledgeBaseError: ``url`` is not a database URL, names no file when ``create`` is
            False, or its driver cannot be loaded.
    """
    try:
        parsed = make_url(url)
    except SQLAlchemyError as error:
        raise KnowledgeBaseError(f"not a database URL: {url!r} ({_one_line(error)})") from None
    shown = parsed.render_as_string(hide_password=True)
    if parsed.get_backend_name() == "sqlite":
        database = parsed.database or ""
        in_memory = database in ("", ":memory:") or parsed.query.get("mode") == "memory"
        if not in_memory and Path(database).is_dir():
            raise KnowledgeBaseError(
                f"no knowledge base at {database} (it is a directory, not a file)"
            )
        if not in_memory and not create:
            if not Path(database).is_file():
                raise KnowledgeBaseError(
                    f"no knowledge base at {database} (the file does not exist)"
                )
            # Before the writable engine, which turns on WAL: reading writes no foreign file.
            _look_read_only(Path(database), shown)
        engine = create_engine(
            parsed,
            connect_args={
                "timeout": BUSY_TIMEOUT_S,
                "check_same_thread": False,
                "cached_statements": 256,
            },
            **({"poolclass": StaticPool} if in_memory else {}),
        )
        event.listen(engine, "connect", _sqlite_connect)
        event.listen(engine, "begin", _sqlite_begin)
    else:
        try:
            engine = create_engine(parsed)
        except (ImportError, SQLAlchemyError) as error:
            hint = (
                " (for PostgreSQL: pip install 'ontogeny[postgres]')"
                if parsed.get_backend_name() == "postgresql"
                else ""
            )
            raise KnowledgeBaseError(
                f"cannot open the knowledge base at {shown}: {_one_line(error)}{hint}"
            ) from None
    return engine, shown


class Engines:
    """The knowledge base's engine, its per-run caches and its write transactions."""

    def __init__(self, engine: Engine, url: str) -> None:
        self._engine = engine
        self.url = url
        self._readonly: Engine | None = None
        # run -> tracker number (the perceiver's id) -> key; and the last state written of each.
        self._keys: dict[int, dict[int, int]] = {}
        self._written: dict[int, dict[int, tuple[float, float | None, str | None]]] = {}
        self._beams: dict[int, _Beams] = {}  # run -> the bound of its beam indices
        # The ids given to shapes and concepts asserted as records, so others may name them so.
        self._shape_ids: dict[Any, int] = {}
        self._concept_ids: dict[Any, int] = {}

    def close(self) -> None:
        """Release every connection.

        The read-only ones go first: SQLite removes the WAL files only when the last connection
        to close can write (it checkpoints), so the file is left whole and alone on disk.
        """
        if self._readonly is not None:
            self._readonly.dispose()
        self._engine.dispose()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"KnowledgeBase({self.url!r})"

    @property
    def engine(self) -> Engine:
        """The SQLAlchemy engine (for tools; write through the methods, not through it)."""
        return self._engine

    @contextmanager
    def _write(self) -> Iterator[Connection]:
        """One write transaction: committed at the end, rolled back whole on any error."""
        with self._engine.connect() as conn:
            conn = conn.execution_options(kb_write=True)
            with conn.begin():
                yield conn

    @contextmanager
    def _writing(self, what: str) -> Iterator[Connection]:
        """``_write`` with the database's refusals turned into one-line ``KnowledgeBaseError``s."""
        try:
            with self._write() as conn:
                yield conn
        except DBAPIError as error:
            raise KnowledgeBaseError(
                f"the knowledge base refused {what}: {_one_line(error)}"
            ) from None
