"""The user-SQL guard: ONE statement of a user's SQL, on a connection that cannot write."""

from __future__ import annotations

import re
import sqlite3
import threading
from collections.abc import Iterator, Mapping
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any
from urllib.parse import quote

from sqlalchemy import Connection, create_engine, event, text
from sqlalchemy.engine import URL
from sqlalchemy.exc import DBAPIError, SQLAlchemyError

from kb.errors import KnowledgeBaseError, ReadOnlyError
from kb.schema import TABLES
from kb.store.engines import BUSY_TIMEOUT_S, Engines, _one_line, _sqlite_begin


def _sqlite_connect_readonly(dbapi_connection: sqlite3.Connection, _record: object) -> None:
    dbapi_connection.isolation_level = None
    cursor = dbapi_connection.cursor()
    cursor.execute(f"PRAGMA busy_timeout = {int(BUSY_TIMEOUT_S * 1000)}")
    cursor.execute("PRAGMA query_only = ON")  # a second lock besides mode=ro (temp tables)
    cursor.close()
    # mode=ro and query_only guard the database, not the connection: ATTACH (and VACUUM INTO)
    # would create files anywhere, and a PRAGMA could switch query_only off for good.
    dbapi_connection.set_authorizer(_authorize_read_only)


READ_PRAGMAS = frozenset(
    (
        "collation_list", "compile_options", "database_list", "foreign_key_check",
        "foreign_key_list", "function_list", "index_info", "index_list", "index_xinfo",
        "integrity_check", "module_list", "pragma_list", "quick_check", "table_info",
        "table_list", "table_xinfo",
    )
)  # fmt: skip
"""PRAGMAs user SQL may run with an argument: it names a table or index, or bounds a check."""

READ_ONLY_WITHOUT_ARGUMENT = frozenset(
    (
        "application_id", "auto_vacuum", "busy_timeout", "cache_size", "data_version",
        "encoding", "foreign_keys", "freelist_count", "journal_mode", "page_count",
        "page_size", "query_only", "read_uncommitted", "schema_version", "synchronous",
        "user_version",
    )
)  # fmt: skip
"""PRAGMAs user SQL may read (no argument) but not set."""

_denied = threading.local()


def _authorize_read_only(
    action: int, arg1: str | None, arg2: str | None, _db: str | None, _trigger: str | None
) -> int:
    """sqlite3's authorizer of the read-only connection: no ATTACH, DETACH or setting PRAGMA."""
    if action == sqlite3.SQLITE_ATTACH:
        _denied.what = f"ATTACH (or VACUUM INTO) of {arg1!r}"
    elif action == sqlite3.SQLITE_DETACH:
        _denied.what = f"DETACH of {arg1!r}"
    elif action == sqlite3.SQLITE_PRAGMA:
        name = (arg1 or "").lower()
        if name in READ_PRAGMAS or (name in READ_ONLY_WITHOUT_ARGUMENT and arg2 is None):
            return sqlite3.SQLITE_OK
        _denied.what = f"PRAGMA {arg1}" + ("" if arg2 is None else f" = {arg2}")
    else:
        return sqlite3.SQLITE_OK
    return sqlite3.SQLITE_DENY


def _postgresql_connect_readonly(dbapi_connection: Any, _record: object) -> None:
    # The session's default, besides SET TRANSACTION READ ONLY in each transaction: a statement
    # that ends our transaction (COMMIT) leaves the next one read-only too.
    cursor = dbapi_connection.cursor()
    cursor.execute("SET SESSION CHARACTERISTICS AS TRANSACTION READ ONLY")
    cursor.close()
    dbapi_connection.commit()


def _is_read_only_violation(orig: BaseException) -> bool:
    if getattr(orig, "sqlstate", None) == "25006":  # PostgreSQL: read_only_sql_transaction
        return True
    message = str(orig).lower()
    return "readonly" in message or "read-only" in message or "read only" in message


def _is_several_statements(orig: BaseException) -> bool:
    """The driver's or server's refusal of several statements in one call."""
    message = str(orig)
    return (
        "You can only execute one statement at a time" in message  # sqlite3
        or "cannot insert multiple commands into a prepared statement" in message  # PostgreSQL
    )


def _statement_count(sql: str, dialect: str) -> int:
    """How many statements ``sql`` holds: the ``;`` outside strings, quoted names and comments.

    A plain lexer, not a parser, in front of the drivers' own one-statement rule (sqlite3's
    ``execute``, PostgreSQL's prepared statements) so the refusal reads the same everywhere.
    PostgreSQL's dollar quotes, E'' strings and nested comments are recognised there only.
    """
    postgres = dialect == "postgresql"
    count = 0
    pending = False  # text since the last ';' that is not blank or a comment
    i, n = 0, len(sql)
    while i < n:
        c = sql[i]
        if c == ";":
            count += pending
            pending = False
            i += 1
        elif c.isspace():
            i += 1
        elif sql.startswith("--", i):
            end = sql.find("\n", i)
            i = n if end < 0 else end + 1
        elif sql.startswith("/*", i):
            depth, i = 1, i + 2
            while i < n and depth:
                if postgres and sql.startswith("/*", i):
                    depth, i = depth + 1, i + 2
                elif sql.startswith("*/", i):
                    depth, i = depth - 1, i + 2
                else:
                    i += 1
        else:
            pending = True
            if c in "'\"`" or (c == "[" and not postgres):
                close = "]" if c == "[" else c
                escaped = (
                    postgres and c == "'" and i > 0 and sql[i - 1] in "eE"
                    and (i == 1 or not (sql[i - 2].isalnum() or sql[i - 2] == "_"))
                )  # fmt: skip
                i += 1
                while i < n:
                    if escaped and sql[i] == "\\":
                        i += 2
                    elif sql[i] == close:
                        if sql.startswith(close * 2, i) and close != "]":
                            i += 2
                        else:
                            i += 1
                            break
                    else:
                        i += 1
            elif postgres and c == "$":
                tag = re.match(r"\$(?:[A-Za-z_][A-Za-z_0-9]*)?\$", sql[i:])
                if tag and not (i > 0 and (sql[i - 1].isalnum() or sql[i - 1] == "_")):
                    end = sql.find(tag.group(), i + len(tag.group()))
                    i = n if end < 0 else end + len(tag.group())
                else:
                    i += 1
            else:
                i += 1
    return count + pending


class UserSql(Engines):
    """Reads for users: row counts and read-only SQL."""

    def counts(self) -> dict[str, int]:
        """The number of rows of every table."""
        with self._engine.connect() as conn, conn.begin():
            return {
                name: int(conn.scalar(text(f"SELECT COUNT(*) FROM {name}")) or 0) for name in TABLES
            }

    def query(
        self, sql: str, params: Mapping[str, Any] | None = None
    ) -> tuple[list[str], list[tuple]]:
        """Run a user's SQL read-only; return its column names and rows.

        ``sql`` is ONE statement (a trailing ``;`` is fine); ``params`` binds ``:name``
        placeholders. The statement sees one consistent snapshot and never blocks a writer. It
        runs on a connection that cannot write: on SQLite a ``mode=ro`` file with ``query_only``
        on, and an authorizer that refuses ATTACH, DETACH and PRAGMAs that set something (those
        of ``READ_PRAGMAS``, and those of ``READ_ONLY_WITHOUT_ARGUMENT`` without an argument, may
        be read); on PostgreSQL a session whose transactions are read-only by default, in a
        ``READ ONLY`` transaction, the statement prepared on the server (which takes one only).

        Raises:
            ReadOnlyError: the statement tries to write; nothing is changed.
            KnowledgeBaseError: the SQL is not valid (the database's message, on one line), or
                holds several statements.
        """
        if not sql or not sql.strip():
            raise KnowledgeBaseError("the SQL must not be empty")
        count = _statement_count(sql, self._engine.dialect.name)
        if count != 1:
            raise KnowledgeBaseError(
                f"user SQL must be one statement, actual value: {count} statements"
            )
        _denied.what = None
        try:
            with self._read_only() as conn:
                if conn.dialect.name == "postgresql" and conn.dialect.driver == "psycopg":
                    return self._query_prepared(conn, sql, params)
                result = (
                    conn.execute(text(sql), dict(params)) if params else conn.exec_driver_sql(sql)
                )
                if not result.returns_rows:
                    return [], []
                return list(result.keys()), [tuple(row) for row in result.all()]
        except DBAPIError as error:
            raise self._query_error(error.orig) from None
        except _DriverError as error:
            raise self._query_error(error.orig) from None
        except SQLAlchemyError as error:  # a missing parameter, ...
            raise KnowledgeBaseError(f"invalid SQL: {_one_line(error)}") from None

    @staticmethod
    def _query_error(orig: BaseException) -> KnowledgeBaseError:
        denied = getattr(_denied, "what", None)
        _denied.what = None
        if denied is not None and "not authorized" in str(orig):
            return ReadOnlyError(
                f"user SQL is read-only, and this statement would change the connection: "
                f"{denied} is refused"
            )
        if _is_read_only_violation(orig):
            return ReadOnlyError(
                f"user SQL is read-only, and this statement writes: {_one_line(orig)}"
            )
        if _is_several_statements(orig):
            return KnowledgeBaseError(
                f"user SQL must be one statement, and the database refused several: {_one_line(orig)}"
            )
        return KnowledgeBaseError(f"invalid SQL: {_one_line(orig)}")

    @staticmethod
    def _query_prepared(
        conn: Connection, sql: str, params: Mapping[str, Any] | None
    ) -> tuple[list[str], list[tuple]]:
        """psycopg: the statement prepared on the server, which refuses several in one.

        Without ``prepare`` and without parameters psycopg sends the simple query protocol,
        which runs any number of statements (``COMMIT; DELETE ...``).
        """
        statement, bound = sql, None
        if params:
            compiled = text(sql).compile(dialect=conn.dialect)
            statement, bound = str(compiled), compiled.construct_params(dict(params))
        raw = conn.connection.driver_connection
        try:
            with raw.cursor() as cursor:  # type: ignore[union-attr]
                cursor.execute(statement, bound, prepare=True)
                if cursor.description is None:
                    return [], []
                return [d.name for d in cursor.description], [tuple(r) for r in cursor.fetchall()]
        except conn.dialect.loaded_dbapi.Error as error:  # the driver's own, unwrapped
            raise _DriverError(error) from None

    @contextmanager
    def _read_only(self) -> Iterator[Connection]:
        """A connection that cannot write, in a transaction that is always rolled back."""
        engine = self._engine
        if engine.dialect.name == "sqlite":
            database = engine.url.database or ""
            in_memory = database in ("", ":memory:") or engine.url.query.get("mode") == "memory"
            if in_memory:  # one shared connection: lock it for the statement's duration
                with engine.connect() as conn:
                    raw = conn.connection.driver_connection
                    raw.execute("PRAGMA query_only = ON")  # outside SQLAlchemy's transaction
                    raw.set_authorizer(_authorize_read_only)
                    try:
                        tx = conn.begin()
                        try:
                            yield conn
                        finally:
                            with suppress(SQLAlchemyError):
                                tx.rollback()
                    finally:
                        raw.set_authorizer(None)
                        raw.execute("PRAGMA query_only = OFF")
                return
            if self._readonly is None:
                path = Path(database).resolve()
                ro_url = URL.create(
                    "sqlite",
                    database=f"file:{quote(str(path))}",
                    query={"mode": "ro", "uri": "true"},
                )
                self._readonly = create_engine(
                    ro_url, connect_args={"timeout": BUSY_TIMEOUT_S, "check_same_thread": False}
                )
                event.listen(self._readonly, "connect", _sqlite_connect_readonly)
                event.listen(self._readonly, "begin", _sqlite_begin)
            engine = self._readonly
        elif engine.dialect.name == "postgresql":
            if self._readonly is None:
                self._readonly = create_engine(engine.url)
                event.listen(self._readonly, "connect", _postgresql_connect_readonly)
            engine = self._readonly
        with engine.connect() as conn:
            tx = conn.begin()
            try:
                if conn.dialect.name != "sqlite":
                    conn.exec_driver_sql("SET TRANSACTION READ ONLY")
                yield conn
            finally:
                with suppress(SQLAlchemyError):
                    tx.rollback()


class _DriverError(Exception):
    """A driver's error raised past SQLAlchemy (the raw psycopg cursor), carried as ``orig``."""

    def __init__(self, orig: BaseException) -> None:
        super().__init__(str(orig))
        self.orig = orig
