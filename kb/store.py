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

import dataclasses
import difflib
import json
import math
import operator
import re
import sqlite3
import threading
from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Protocol
from urllib.parse import quote

import numpy as np
from sqlalchemy import (
    Connection,
    Engine,
    create_engine,
    delete,
    event,
    func,
    insert,
    inspect,
    select,
    text,
    update,
)
from sqlalchemy.engine import URL, make_url
from sqlalchemy.exc import DBAPIError, SQLAlchemyError
from sqlalchemy.pool import StaticPool

from kb.errors import KnowledgeBaseError, ReadOnlyError, SchemaVersionError, UnknownNameError
from kb.ontology import (
    OPERATORS,
    PERCEPT_NAMES,
    SCALAR_PERCEPTS,
    Action,
    Behaviour,
    Concept,
    Constraint,
    Context,
    ControlLaw,
    Description,
    EndReason,
    FrameRecord,
    Label,
    Membership,
    Percept,
    PerceptGoal,
    Place,
    Plan,
    PlanStatus,
    PlanStep,
    Run,
    Shape,
    SituatedView,
    Snapshot,
    Tracker,
)
from kb.pushability import Pushability, insert_pushability, pushable, select_pushability
from kb.schema import (
    SCHEMA_VERSION,
    TABLES,
    ActionRow,
    Base,
    ConceptRow,
    ConstraintRow,
    FrameRow,
    GoalRow,
    LabelRow,
    MembershipRow,
    Meta,
    PerceptRow,
    PlaceRow,
    PlanRow,
    PlanStepRow,
    RunRow,
    ShapeRow,
    SituatedViewRow,
    SnapshotRow,
    TrackerRow,
    view_ddl,
)

DEFAULT_URL = "sqlite:///ontogeny.db"
BUSY_TIMEOUT_S = 30.0
"""How long a SQLite connection waits for another's write lock before giving up, s."""

_isfinite = math.isfinite
_SCALARS = frozenset(SCALAR_PERCEPTS)

_T = TrackerRow.__table__
_P = PerceptRow.__table__
_S = SnapshotRow.__table__
_F = FrameRow.__table__
_MAX_ORDER = 2**31 - 1  # a step's order: a 32-bit INTEGER on every backend; 10 digits in the trace
_ROWS_PER_STATEMENT = 200  # x 4 columns stays far below SQLite's 32766 bound variables


@dataclass(frozen=True)
class _Layout:
    """The bound columns of one kind of percept row, and the constants the others take."""

    columns: tuple[str, ...]
    constants: Mapping[str, object]

    def sql(self, run_id: int, rows: int) -> str:
        constants = "".join(f", {v!r}" for v in self.constants.values())
        one = f"({int(run_id)}, {', '.join('?' * len(self.columns))}{constants})"
        names = ", ".join(("run_id", *self.columns, *self.constants))
        return f"INSERT INTO percepts ({names}) VALUES {', '.join([one] * rows)}"


_LAYOUTS = (
    _Layout(("tracker_id", "t", "name", "value"), {}),
    _Layout(("tracker_id", "t", "x", "y"), {"name": "loc"}),
    _Layout(("tracker_id", "t", "supp"), {"name": "supp"}),
)


@dataclass
class _PerceptGroups:
    scalars: list[Any]
    locs: list[Any]
    supps: list[Any]
    count: int


# --- connections ----------------------------------------------------------------------------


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


# --- read results ---------------------------------------------------------------------------


@dataclass(frozen=True)
class PerceptSeries:
    """One percept of one subject over a run, in time order.

    ``values`` is float64 (n,) for a scalar percept, (n, 2) for ``loc``, and an object array of
    index tuples for ``supp``.
    """

    run_id: int
    subject: int | None
    name: str
    t: np.ndarray
    values: np.ndarray

    def __len__(self) -> int:
        return len(self.t)

    def percepts(self) -> Iterator[Percept]:
        """The series as ``Percept`` records."""
        for t, v in zip(self.t.tolist(), self.values.tolist(), strict=True):
            yield Percept(self.subject, t, self.name, tuple(v) if isinstance(v, list) else v)


@dataclass(frozen=True)
class StoredGoal:
    """A goal as stored: the user's text and its compiled form (percept goals where it is those)."""

    id: int
    text: str
    compiled: tuple[PerceptGoal, ...] | Any
    created: datetime


class PerceptsLike(Protocol):
    """What ``RunWriter.add_tick`` reads of one tick of perception (``grounding.pipeline.Percepts``)."""

    t: float
    trackers: Sequence[Tracker]
    ended: Sequence[Tracker]
    snapshots: Sequence[Snapshot]
    percepts: Sequence[Percept]


# --- validation helpers ---------------------------------------------------------------------


def _finite(value: object, what: str, record: object) -> float:
    try:
        if isinstance(value, str | bytes | bytearray | bool):
            raise TypeError(value)
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise KnowledgeBaseError(
            f"{what} must be a number, actual value: {value!r} in {record}"
        ) from None
    except OverflowError:
        number = math.inf  # an integer beyond float: not finite either
    if not _isfinite(number):
        raise KnowledgeBaseError(f"{what} must be finite, actual value: {value!r} in {record}")
    return number


class _BadValue(Exception):
    """A percept's part that is not a finite number: what it is, and the value to show."""

    def __init__(self, what: str, value: object) -> None:
        super().__init__(what)
        self.what = what
        self.value = value


def _number(value: object, what: str, shown: object = None) -> float:
    """``value`` as a float; ``_BadValue`` for text, booleans, None and numbers beyond float."""
    if isinstance(value, str | bytes | bytearray | bool) or value is None:
        raise _BadValue(what, value if shown is None else shown)
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        raise _BadValue(what, value if shown is None else shown) from None


def _index(value: object) -> int:
    """A beam index: an integer (numpy's too), never a float or a boolean."""
    if value.__class__ is bool:
        raise TypeError("a boolean is not a beam index")
    return operator.index(value)  # type: ignore[arg-type]


def _tracker_number(value: object, record: str) -> int:
    """A tracker's number in its run: an integer, not a boolean or a float that equals one."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise KnowledgeBaseError(
            f"a tracker's id must be an integer, actual value: {value!r} in {record}"
        )
    return int(value)


def _shown(record: object) -> str:
    """A record as an error message names it: its ``__str__``, or its repr if that fails."""
    try:
        return str(record)
    except Exception:  # a bad field (a string time) must not hide the error being reported
        return repr(record)


MAX_BEAMS = 10_000
"""The bound of beam indices where the record gives none: a run without ``n_beams`` in its params."""


@dataclass(frozen=True)
class _Beams:
    """The beam count beam indices of a record must stay below, and where it comes from."""

    count: int
    source: str

    def rule(self, what: str) -> str:
        return f"{what} must be in 0..{self.count - 1} ({self.source})"


def _json(data: Any, what: str) -> Any:
    """``data`` as stored JSON (a copy); NaN and infinity are refused, naming where they are."""
    try:
        return json.loads(json.dumps(data, allow_nan=False))
    except ValueError:
        where = _non_finite(data, "")
        raise KnowledgeBaseError(
            f"{what} must be JSON without NaN or infinity, actual value: {where or repr(data)}"
        ) from None
    except TypeError as error:
        raise KnowledgeBaseError(f"{what} must be JSON, {error}: {data!r}") from None


def _non_finite(data: Any, path: str) -> str | None:
    """The first place in ``data`` that holds a NaN or an infinity, as ``['key'][0] = nan``."""
    if isinstance(data, float) and not math.isfinite(data):
        return f"{path or 'the value'} = {data!r}"
    if isinstance(data, Mapping):
        items: Iterable[tuple[Any, Any]] = data.items()
    elif isinstance(data, list | tuple):
        items = enumerate(data)
    else:
        return None
    for key, item in items:
        found = _non_finite(item, f"{path}[{key!r}]")
        if found:
            return found
    return None


def _optional_finite(value: object, what: str, record: object) -> float | None:
    return None if value is None else _finite(value, what, record)


def _indices(values: Iterable[object], what: str, record: object, beams: _Beams) -> list[int]:
    try:
        indices = [_index(v) for v in values]
    except (TypeError, ValueError):
        raise KnowledgeBaseError(
            f"{what} must be integer beam indices, actual value: {values!r} in {record}"
        ) from None
    if indices and (min(indices) < 0 or max(indices) >= beams.count):
        raise KnowledgeBaseError(f"{beams.rule(what)}, actual value: {values!r} in {record}")
    return indices


def _blob(values: Iterable[float] | bytes) -> bytes:
    if isinstance(values, bytes | bytearray | memoryview):
        return bytes(values)
    return np.asarray(values, dtype="<f4").tobytes()


def _percept_goal_json(goal: PerceptGoal) -> dict[str, Any]:
    data = dataclasses.asdict(goal)
    if isinstance(goal.target, tuple):
        data["target"] = list(goal.target)
    return data


def _percept_goal_from(data: Any) -> PerceptGoal | None:
    fields = {f.name for f in dataclasses.fields(PerceptGoal)}
    if not isinstance(data, dict) or set(data) != fields:
        return None
    target = data["target"]
    return PerceptGoal(**{**data, "target": tuple(target) if isinstance(target, list) else target})


def _did_you_mean(name: str, known: Iterable[str]) -> str:
    close = difflib.get_close_matches(name, list(known), n=1)
    return f"; did you mean {close[0]}?" if close else ""


# --- the store ------------------------------------------------------------------------------


class KnowledgeBase:
    """The robot's knowledge base over one SQLAlchemy engine. Open it with ``KnowledgeBase.open``."""

    def __init__(self, engine: Engine, url: str) -> None:
        self._engine = engine
        self.url = url
        self._readonly: Engine | None = None
        # run -> tracker number (the perceiver's id) -> key; and the last state written of each.
        self._keys: dict[int, dict[int, int]] = {}
        self._written: dict[int, dict[int, tuple[float, float | None, str | None]]] = {}
        self._beams: dict[int, _Beams] = {}  # run -> the bound of its beam indices

    # -- opening ------------------------------------------------------------------------------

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
        kb = cls(engine, shown)
        try:
            kb._prepare(create)
        except BaseException:
            engine.dispose()
            raise
        return kb

    def _prepare(self, create: bool) -> None:
        try:
            # Look first under a read lock only: opening must not stall a writer at work.
            with self._engine.connect() as conn, conn.begin():
                version = self._version(conn)
            if version is None:
                if not create:
                    raise KnowledgeBaseError(
                        f"no knowledge base at {self.url} (the database is empty)"
                    )
                with self._write() as conn:
                    version = self._version(conn)  # another process may have been quicker
                    if version is None:
                        Base.metadata.create_all(conn)
                        for ddl in view_ddl(conn.dialect.name).values():
                            conn.exec_driver_sql(ddl)
                        conn.execute(
                            insert(Meta.__table__),
                            [
                                {"key": "schema_version", "value": str(SCHEMA_VERSION)},
                                {"key": "created", "value": datetime.now(UTC).isoformat()},
                            ],
                        )
                        version = str(SCHEMA_VERSION)
        except SQLAlchemyError as error:
            raise KnowledgeBaseError(
                f"cannot open the knowledge base at {self.url}: {_one_line(error)}"
            ) from None
        if version != str(SCHEMA_VERSION):
            raise SchemaVersionError(
                f"the knowledge base at {self.url} has schema version {version}, this program reads "
                f"version {SCHEMA_VERSION}; it is never migrated silently: open another file or "
                f"rebuild it with this version"
            )

    def _version(self, conn: Connection) -> str | None:
        """The recorded schema version; None for an empty database; an error for a foreign one."""
        names = set(inspect(conn).get_table_names())
        if "meta" in names:
            found = conn.scalar(select(Meta.value).where(Meta.key == "schema_version"))
            return "(none)" if found is None else found
        _refuse_foreign(names, self.url)
        return None

    def close(self) -> None:
        """Release every connection.

        The read-only ones go first: SQLite removes the WAL files only when the last connection
        to close can write (it checkpoints), so the file is left whole and alone on disk.
        """
        if self._readonly is not None:
            self._readonly.dispose()
        self._engine.dispose()

    def __enter__(self) -> KnowledgeBase:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"KnowledgeBase({self.url!r})"

    @property
    def engine(self) -> Engine:
        """The SQLAlchemy engine (for tools; write through the methods, not through it)."""
        return self._engine

    @property
    def schema_version(self) -> int:
        """The schema version recorded in the knowledge base."""
        with self._engine.connect() as conn:
            return int(conn.scalar(select(Meta.value).where(Meta.key == "schema_version")) or 0)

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

    # -- runs ---------------------------------------------------------------------------------

    def begin_run(self, run: Run) -> int:
        """Record the start of a run; return its id."""
        if not run.source:
            raise KnowledgeBaseError(
                f"a run's source must not be empty, actual value: {run.source!r}"
            )
        params = _json(dict(run.params), "a run's params")
        beams = params.get("n_beams")
        if beams is not None and (
            isinstance(beams, bool) or not isinstance(beams, int) or beams < 1
        ):
            raise KnowledgeBaseError(
                f"a run's n_beams must be a positive integer, actual value: {beams!r}"
            )
        with self._writing("the run") as conn:
            row = {
                "source": run.source,
                "seed": run.seed,
                "params": params,
                "began": datetime.now(UTC),
            }
            if run.id is not None:
                row["id"] = run.id
            run_id = int(conn.execute(insert(RunRow.__table__), row).inserted_primary_key[0])
        self._keys[run_id] = {}
        self._written[run_id] = {}
        self._beams[run_id] = self._beams_of(params)
        return run_id

    def end_run(self, run_id: int) -> None:
        """Record that a run ended now."""
        with self._writing("the run's end") as conn:
            done = conn.execute(
                update(RunRow.__table__).where(RunRow.id == run_id).values(ended=datetime.now(UTC))
            )
            if done.rowcount == 0:
                raise UnknownNameError(f"no run {run_id} in the knowledge base")

    def runs(self) -> tuple[Run, ...]:
        """Every run, in order."""
        with self._engine.connect() as conn:
            rows = conn.execute(
                select(RunRow.id, RunRow.source, RunRow.seed, RunRow.params).order_by(RunRow.id)
            )
            return tuple(
                Run(source, seed, params or {}, id=run_id) for run_id, source, seed, params in rows
            )

    def run(self, run_id: int) -> Run:
        """The run ``run_id``; ``UnknownNameError`` if there is none."""
        for run in self.runs():
            if run.id == run_id:
                return run
        raise UnknownNameError(f"no run {run_id} in the knowledge base")

    # -- the perception stream ----------------------------------------------------------------

    def record_batch(
        self,
        run_id: int,
        *,
        trackers: Iterable[Tracker] = (),
        snapshots: Iterable[Snapshot] = (),
        percepts: Iterable[Percept] = (),
        frames: Iterable[FrameRecord] = (),
    ) -> int:
        """Assert one batch of a run's stream in ONE transaction; return the percept rows written.

        Trackers are inserted or updated (end, end reason) first, so the batch's percepts and
        snapshots may name trackers that it introduces. A record that breaks a rule is a
        ``KnowledgeBaseError`` naming it, and nothing of the batch is written.
        """
        keys = dict(self._tracker_keys(run_id))
        written = dict(self._written.setdefault(run_id, {}))
        with self._writing(f"a batch of run {run_id}") as conn:
            self._upsert_trackers(conn, run_id, trackers, keys, written)
            groups = self._percept_rows(run_id, percepts, keys)
            snapshot_rows = self._snapshot_rows(run_id, snapshots, keys)
            frame_rows = self._frame_rows(run_id, frames)
            self._insert_percepts(conn, run_id, groups)
            if snapshot_rows:
                conn.execute(insert(_S), snapshot_rows)
            if frame_rows:
                conn.execute(insert(_F), frame_rows)
        self._keys[run_id] = keys
        self._written[run_id] = written
        return groups.count

    def assert_trackers(self, run_id: int, trackers: Iterable[Tracker]) -> None:
        """Insert new trackers of a run, or update the end and end reason of known ones."""
        self.record_batch(run_id, trackers=trackers)

    def assert_snapshots(self, run_id: int, snapshots: Iterable[Snapshot]) -> None:
        """Insert snapshots; ``Snapshot.tracker`` is the run's tracker number (or None)."""
        self.record_batch(run_id, snapshots=snapshots)

    def assert_percepts(self, run_id: int, percepts: Iterable[Percept]) -> int:
        """Bulk-insert percepts (one transaction); return the number of rows written."""
        return self.record_batch(run_id, percepts=percepts)

    def assert_frames(self, run_id: int, frames: Iterable[FrameRecord]) -> None:
        """Insert ticks of the raw sensorimotor trace."""
        self.record_batch(run_id, frames=frames)

    def writer(self, run_id: int, *, every: int = 100) -> RunWriter:
        """A ``RunWriter`` for run ``run_id`` that commits every ``every`` ticks."""
        return RunWriter(self, run_id, every=every)

    @staticmethod
    def _beams_of(params: Mapping[str, Any] | None) -> _Beams:
        beams = (params or {}).get("n_beams")
        if isinstance(beams, int) and not isinstance(beams, bool) and beams > 0:
            return _Beams(beams, f"the run's n_beams is {beams}")
        return _Beams(
            MAX_BEAMS, f"the run's params give no n_beams: the store's bound, {MAX_BEAMS}"
        )

    def _beam_bound(self, run_id: int) -> _Beams:
        """The beam count of a run's laser: its params' ``n_beams``, else ``MAX_BEAMS``."""
        beams = self._beams.get(run_id)
        if beams is None:
            with self._engine.connect() as conn:
                params = conn.scalar(select(RunRow.params).where(RunRow.id == run_id))
            beams = self._beams[run_id] = self._beams_of(params)
        return beams

    def _tracker_keys(self, run_id: int) -> dict[int, int]:
        keys = self._keys.get(run_id)
        if keys is None:
            with self._engine.connect() as conn:
                if conn.scalar(select(RunRow.id).where(RunRow.id == run_id)) is None:
                    raise UnknownNameError(f"no run {run_id} in the knowledge base")
                rows = conn.execute(
                    select(
                        TrackerRow.number,
                        TrackerRow.id,
                        TrackerRow.started,
                        TrackerRow.ended,
                        TrackerRow.end_reason,
                    ).where(TrackerRow.run_id == run_id)
                ).all()
            keys = {number: key for number, key, *_ in rows}
            self._keys[run_id] = keys
            self._written[run_id] = {number: (s, e, r) for number, _, s, e, r in rows}
        return keys

    def _upsert_trackers(
        self,
        conn: Connection,
        run_id: int,
        trackers: Iterable[Tracker],
        keys: dict[int, int],
        written: dict[int, tuple[float, float | None, str | None]],
    ) -> None:
        for tracker in trackers:
            record = f"tracker {_shown(tracker)} of run {run_id}"
            number = _tracker_number(tracker.id, record)
            started = _finite(tracker.started, "a tracker's start", record)
            ended = _optional_finite(tracker.ended, "a tracker's end", record)
            reason = None if tracker.end_reason is None else str(tracker.end_reason)
            if reason is not None and reason not in set(EndReason):
                raise KnowledgeBaseError(
                    f"a tracker's end reason must be one of {[str(r) for r in EndReason]}, actual value: {reason!r} in {record}"
                )
            if ended is not None and ended < started:
                raise KnowledgeBaseError(
                    f"a tracker cannot end before it starts, actual values: started={started}, ended={ended} in {record}"
                )
            if ended is None and reason is not None:
                raise KnowledgeBaseError(
                    f"a tracker has an end reason only once it has ended, actual value: {reason!r} in {record}"
                )
            state = (started, ended, reason)
            if written.get(number) == state:
                continue
            key = keys.get(number)
            if key is None:
                result = conn.execute(
                    insert(_T),
                    {
                        "run_id": run_id,
                        "number": number,
                        "started": started,
                        "ended": ended,
                        "end_reason": reason,
                    },
                )
                keys[number] = int(result.inserted_primary_key[0])
            else:
                conn.execute(
                    update(_T)
                    .where(_T.c.id == key)
                    .values(started=started, ended=ended, end_reason=reason)
                )
            written[number] = state

    @staticmethod
    def _unknown_tracker(
        run_id: int, index: int, record: object, number: object
    ) -> KnowledgeBaseError:
        return KnowledgeBaseError(
            f"record {index} of the batch, {record}: tracker {number} does not exist in run {run_id} "
            f"(assert it first)"
        )

    def _percept_rows(
        self, run_id: int, percepts: Iterable[Percept], keys: dict[int, int]
    ) -> _PerceptGroups:
        """Validate percepts into flat insert values, one group per column layout.

        This is the hot loop of a run's recording: flat lists, and three layouts (scalar, loc,
        supp) that bind only the columns they fill, halve SQLite's binding work.
        """
        scalars: list[Any] = []  # key, t, name, value
        locs: list[Any] = []  # key, t, x, y
        supps: list[Any] = []  # key, t, supp
        add_scalar, add_loc, add_supp = scalars.extend, locs.extend, supps.extend
        get = keys.get
        as_index = operator.index
        beams = self._beam_bound(run_id)
        limit = beams.count
        index = -1
        for index, p in enumerate(percepts):  # noqa: B007 (index names the bad record)
            subject = p.subject
            if subject is None:
                key = None
            else:
                if subject.__class__ is not int:  # True would find tracker 1, 1.0 too
                    subject = _tracker_number(subject, f"record {index} of the batch, {_shown(p)}")
                key = get(subject)
                if key is None:
                    raise self._unknown_tracker(run_id, index, p, subject)
            t = p.t
            name = p.name
            value = p.value
            try:
                if t.__class__ is not float:
                    t = _number(t, "its time")
                if not _isfinite(t):
                    raise _BadValue("its time", t)
                if name in _SCALARS:
                    if value.__class__ is not float:
                        value = _number(value, "its value")
                    if not _isfinite(value):
                        raise _BadValue("its value", value)
                    add_scalar((key, t, name, value))
                elif name == "loc":
                    x, y = value
                    if x.__class__ is not float:
                        x = _number(x, "its point", value)
                    if y.__class__ is not float:
                        y = _number(y, "its point", value)
                    if not (_isfinite(x) and _isfinite(y)):
                        raise _BadValue("its point", value)
                    add_loc((key, t, x, y))
                elif name == "supp":
                    indices = list(map(as_index, value))  # C speed; True passes as 1
                    if indices and (min(indices) < 0 or max(indices) >= limit):
                        raise KnowledgeBaseError(
                            f"record {index} of the batch, {_shown(p)}: {beams.rule('its beam indices')}, "
                            f"actual value: {value!r}"
                        )
                    add_supp((key, t, "[" + ",".join(map(str, indices)) + "]"))
                else:
                    raise KnowledgeBaseError(
                        f"record {index} of the batch, {_shown(p)}: a percept's name must be one of "
                        f"{PERCEPT_NAMES}, actual value: {name!r}"
                    )
            except KnowledgeBaseError:
                raise
            except _BadValue as error:
                raise KnowledgeBaseError(
                    f"record {index} of the batch, {_shown(p)}: {error.what} must be finite numbers "
                    f"(no NaN where a value is required), actual value: {error.value!r}"
                ) from None
            except (TypeError, ValueError, OverflowError):
                rule = (
                    "its beam indices must be integers"
                    if name == "supp"
                    else "its value must be finite numbers (no NaN where a value is required)"
                )
                raise KnowledgeBaseError(
                    f"record {index} of the batch, {_shown(p)}: {rule}, actual value: {value!r}"
                ) from None
        return _PerceptGroups(scalars, locs, supps, index + 1)

    def _insert_percepts(self, conn: Connection, run_id: int, groups: _PerceptGroups) -> None:
        for layout, flat in zip(_LAYOUTS, (groups.scalars, groups.locs, groups.supps), strict=True):
            if not flat:
                continue
            width = len(layout.columns)
            if conn.dialect.name == "postgresql" and conn.dialect.driver == "psycopg":
                # COPY: PostgreSQL's bulk path, in the same transaction as the rest of the batch.
                names = ", ".join(("run_id", *layout.columns, *layout.constants))
                constants = tuple(layout.constants.values())
                raw = conn.connection.driver_connection
                try:
                    with (
                        raw.cursor() as cursor,
                        cursor.copy(f"COPY percepts ({names}) FROM STDIN") as copy,
                    ):
                        for row in zip(*[iter(flat)] * width, strict=True):
                            copy.write_row((run_id, *row, *constants))
                except conn.dialect.loaded_dbapi.Error as error:  # the driver's own, unwrapped
                    raise KnowledgeBaseError(
                        f"the knowledge base refused a batch of run {run_id}: {_one_line(error)}"
                    ) from None
                continue
            if conn.dialect.name != "sqlite":
                rows = [
                    {
                        "run_id": run_id,
                        **layout.constants,
                        **dict(zip(layout.columns, flat[i : i + width], strict=True)),
                    }
                    for i in range(0, len(flat), width)
                ]
                conn.execute(insert(_P), rows)
                continue
            # Many rows per statement: SQLite's per-statement cost dominates one-row inserts.
            step = _ROWS_PER_STATEMENT * width
            full = len(flat) // step * step
            if full:
                conn.exec_driver_sql(
                    layout.sql(run_id, _ROWS_PER_STATEMENT),
                    [tuple(flat[i : i + step]) for i in range(0, full, step)],
                )
            # The rest in power-of-two pieces, so that every statement text recurs (and stays
            # prepared in the connection's cache) instead of a new one per batch.
            rest = (len(flat) - full) // width
            start = full
            while rest:
                size = 1 << (rest.bit_length() - 1)
                conn.exec_driver_sql(
                    layout.sql(run_id, size), tuple(flat[start : start + size * width])
                )
                start += size * width
                rest -= size

    def _snapshot_rows(
        self, run_id: int, snapshots: Iterable[Snapshot], keys: dict[int, int]
    ) -> list[dict]:
        rows = []
        beams = self._beam_bound(run_id)
        for index, s in enumerate(snapshots):
            record = f"snapshot at t={s.t!r} ({index} of the batch)"
            key = None
            if s.tracker is not None:
                number = _tracker_number(s.tracker, record)
                key = keys.get(number)
                if key is None:
                    raise self._unknown_tracker(run_id, index, record, number)
            cx, cy = (_finite(c, "a snapshot's center", record) for c in s.center)
            radius = _finite(s.radius, "a snapshot's radius", record)
            if radius < 0:
                raise KnowledgeBaseError(
                    f"a snapshot's radius must not be negative, actual value: {radius} in {record}"
                )
            rows.append(
                {
                    "run_id": run_id,
                    "tracker_id": key,
                    "t": _finite(s.t, "a snapshot's time", record),
                    "cx": cx,
                    "cy": cy,
                    "radius": radius,
                    "support": _indices(s.support, "a snapshot's support", record, beams),
                    "points": [
                        [_finite(x, "a point", record), _finite(y, "a point", record)]
                        for x, y in s.points
                    ],
                }
            )
        return rows

    def _frame_rows(self, run_id: int, frames: Iterable[FrameRecord]) -> list[dict]:
        rows = []
        for index, f in enumerate(frames):
            record = f"frame at t={f.t!r} ({index} of the batch)"
            ranges = _blob(f.ranges)
            if len(ranges) % 4:
                raise KnowledgeBaseError(
                    f"a frame's ranges must be float32 bytes, actual length: {len(ranges)} in {record}"
                )
            ex, ey, eth = (_finite(v, "a frame's estimate", record) for v in f.estimate)
            ox, oy, oth = (_finite(v, "a frame's odometry", record) for v in f.odometry)
            rows.append(
                {
                    "run_id": run_id,
                    "t": _finite(f.t, "a frame's time", record),
                    "est_x": ex, "est_y": ey, "est_theta": eth,
                    "odo_x": ox, "odo_y": oy, "odo_theta": oth,
                    "drive": _finite(f.drive, "a frame's drive", record),
                    "turn": _finite(f.turn, "a frame's turn", record),
                    "ranges": ranges,
                }
            )  # fmt: skip
        return rows

    def trackers(self, run_id: int) -> tuple[Tracker, ...]:
        """The trackers of a run, by number."""
        with self._engine.connect() as conn:
            rows = conn.execute(
                select(
                    TrackerRow.number, TrackerRow.started, TrackerRow.ended, TrackerRow.end_reason
                )
                .where(TrackerRow.run_id == run_id)
                .order_by(TrackerRow.number)
            )
            return tuple(
                Tracker(number, started, ended, None if reason is None else EndReason(reason))
                for number, started, ended, reason in rows
            )

    def snapshots(self, run_id: int, tracker: int | None = None) -> tuple[Snapshot, ...]:
        """A run's snapshots in time order, or one tracker's."""
        query = (
            select(
                SnapshotRow.t,
                SnapshotRow.support,
                SnapshotRow.cx,
                SnapshotRow.cy,
                SnapshotRow.radius,
                SnapshotRow.points,
                TrackerRow.number,
            )
            .outerjoin(TrackerRow, TrackerRow.id == SnapshotRow.tracker_id)
            .where(SnapshotRow.run_id == run_id)
            .order_by(SnapshotRow.t, SnapshotRow.id)
        )
        if tracker is not None:
            query = query.where(TrackerRow.number == tracker)
        with self._engine.connect() as conn:
            return tuple(
                Snapshot(
                    t, tuple(support), (cx, cy), radius, tuple((x, y) for x, y in points), number
                )
                for t, support, cx, cy, radius, points, number in conn.execute(query)
            )

    def percept_series(self, run_id: int, tracker: int | None, name: str) -> PerceptSeries:
        """One percept of one tracker (its number in the run; None for the robot rho), in time order.

        Raises:
            UnknownNameError: the percept name or the tracker is not known.
        """
        if name not in PERCEPT_NAMES:
            raise UnknownNameError(
                f"no percept is called {name!r}{_did_you_mean(name, PERCEPT_NAMES)}"
            )
        key = None
        if tracker is not None:
            key = self._tracker_keys(run_id).get(tracker)
            if key is None:
                self._keys.pop(run_id, None)  # another process may have added it since
                key = self._tracker_keys(run_id).get(tracker)
            if key is None:
                raise UnknownNameError(f"no tracker {tracker} in run {run_id}")
        columns = {"loc": "x, y", "supp": "supp"}.get(name, "value")
        rows = self._series_rows(run_id, key, name, columns)
        if name == "supp":
            t = np.array([r[0] for r in rows], dtype=np.float64)
            values = np.empty(len(rows), dtype=object)
            for i, r in enumerate(rows):
                values[i] = tuple(json.loads(r[1]))
        else:
            width = 3 if name == "loc" else 2
            table = np.array(rows, dtype=np.float64).reshape(-1, width)
            t = np.ascontiguousarray(table[:, 0])
            values = np.ascontiguousarray(table[:, 1:] if name == "loc" else table[:, 1])
        return PerceptSeries(run_id, tracker, name, t, values)

    def _series_rows(self, run_id: int, key: int | None, name: str, columns: str) -> list[Any]:
        """The rows (t, columns...) of one series, in time order, off the series index."""
        who = "tracker_id IS NULL" if key is None else "tracker_id = {mark}"
        sql = f"SELECT t, {columns} FROM percepts WHERE run_id = {{mark}} AND {who} AND name = {{mark}} ORDER BY t"
        params = (run_id, name) if key is None else (run_id, key, name)
        style = self._engine.dialect.paramstyle
        with self._engine.connect() as conn:
            if style not in ("qmark", "format", "pyformat"):
                named = sql.replace("{mark}", ":p{}").format(*range(len(params)))
                return list(conn.execute(text(named), {f"p{i}": v for i, v in enumerate(params)}))
            # The driver's cursor: SQLAlchemy's rows cost as much as the query for long series.
            cursor = conn.connection.dbapi_connection.cursor()  # type: ignore[union-attr]
            try:
                cursor.execute(sql.format(mark="?" if style == "qmark" else "%s"), params)
                return cursor.fetchall()
            finally:
                cursor.close()

    def frames(self, run_id: int) -> tuple[FrameRecord, ...]:
        """A run's raw trace in time order (``ranges`` as little-endian float32 bytes)."""
        f = FrameRow
        with self._engine.connect() as conn:
            rows = conn.execute(
                select(
                    f.t,
                    f.est_x,
                    f.est_y,
                    f.est_theta,
                    f.odo_x,
                    f.odo_y,
                    f.odo_theta,
                    f.drive,
                    f.turn,
                    f.ranges,
                )
                .where(f.run_id == run_id)
                .order_by(f.t)
            )
            return tuple(
                FrameRecord(t, (ex, ey, eth), (ox, oy, oth), drive, turn, bytes(ranges))
                for t, ex, ey, eth, ox, oy, oth, drive, turn, ranges in rows
            )

    # -- shapes and concepts ------------------------------------------------------------------

    def assert_shapes(self, run_id: int, shapes: Iterable[Shape]) -> tuple[int, ...]:
        """Insert shapes with their situated views; return their ids. ``tracker`` is the run's number."""
        keys = self._tracker_keys(run_id)
        ids = []
        with self._writing("the shapes") as conn:
            for index, shape in enumerate(shapes):
                record = f"shape {index} of the batch (tracker {shape.tracker!r})"
                number = _tracker_number(shape.tracker, record)
                key = keys.get(number)
                if key is None:
                    raise self._unknown_tracker(run_id, index, record, number)
                mu = _finite(shape.inconsistency, "a shape's inconsistency", record)
                if mu < 0:
                    raise KnowledgeBaseError(
                        f"a shape's inconsistency must not be negative, actual value: {mu} in {record}"
                    )
                shape_id = int(
                    conn.execute(
                        insert(ShapeRow.__table__), {"tracker_id": key, "inconsistency": mu}
                    ).inserted_primary_key[0]
                )
                views = []
                for view in shape.views:
                    if _tracker_number(view.tracker, f"a view of {record}") != number:
                        raise KnowledgeBaseError(
                            f"a shape's views must be of its own tracker, actual value: tracker {view.tracker} in {record}"
                        )
                    ranges = np.asarray(view.ranges, dtype=np.float64)
                    # A view's support indexes its own scan.
                    view_beams = (
                        _Beams(len(ranges), f"the view's scan has {len(ranges)} beams")
                        if len(ranges)
                        else self._beam_bound(run_id)
                    )
                    if not np.isfinite(ranges).all():
                        raise KnowledgeBaseError(
                            f"a situated view's ranges must be finite, in {record} at t={view.t}"
                        )
                    views.append(
                        {
                            "shape_id": shape_id,
                            "tracker_id": key,
                            "t": _finite(view.t, "a view's time", record),
                            "x": _finite(view.loc[0], "a view's loc", record),
                            "y": _finite(view.loc[1], "a view's loc", record),
                            "head": _finite(view.head, "a view's head", record),
                            "support": _indices(
                                view.support, "a view's support", record, view_beams
                            ),
                            "ranges": _blob(ranges),
                        }
                    )
                if views:
                    conn.execute(insert(SituatedViewRow.__table__), views)
                ids.append(shape_id)
        return tuple(ids)

    def shapes(self, run_id: int | None = None) -> tuple[Shape, ...]:
        """Stored shapes with their views (``tracker`` as the run's number), by id."""
        query = (
            select(ShapeRow.id, ShapeRow.inconsistency, TrackerRow.number)
            .join(TrackerRow)
            .order_by(ShapeRow.id)
        )
        if run_id is not None:
            query = query.where(TrackerRow.run_id == run_id)
        v = SituatedViewRow
        with self._engine.connect() as conn:
            shapes = conn.execute(query).all()
            views: dict[int, list[SituatedView]] = {shape_id: [] for shape_id, _, _ in shapes}
            numbers = {shape_id: number for shape_id, _, number in shapes}
            view_query = select(v.shape_id, v.t, v.x, v.y, v.head, v.support, v.ranges).order_by(
                v.shape_id, v.t, v.id
            )
            if run_id is not None:
                view_query = view_query.where(v.shape_id.in_(list(views)))
            for shape_id, t, x, y, head, support, ranges in conn.execute(view_query):
                if shape_id in views:
                    views[shape_id].append(
                        SituatedView(
                            numbers[shape_id], t, (x, y), head, tuple(support),
                            tuple(np.frombuffer(ranges, dtype="<f4").astype(np.float64).tolist()),
                        )
                    )  # fmt: skip
        return tuple(
            Shape(number, tuple(views[shape_id]), mu, id=shape_id)
            for shape_id, mu, number in shapes
        )

    def assert_concepts(self, concepts: Iterable[Concept]) -> tuple[int, ...]:
        """Insert concepts (their prototypes must be stored shapes); return their ids."""
        ids = []
        with self._writing("the concepts") as conn:
            for index, concept in enumerate(concepts):
                record = f"concept {index} of the batch ({concept.percept}, prototype {concept.prototype})"
                eta = _finite(concept.eta, "a concept's eta", record)
                if eta <= 0:
                    raise KnowledgeBaseError(
                        f"a concept's eta must be positive, actual value: {eta} in {record}"
                    )
                if conn.scalar(select(ShapeRow.id).where(ShapeRow.id == concept.prototype)) is None:
                    raise KnowledgeBaseError(
                        f"a concept's prototype must be a stored shape, actual value: {concept.prototype} in {record}"
                    )
                row = {"percept": concept.percept, "prototype_id": concept.prototype, "eta": eta}
                if concept.id is not None:
                    row["id"] = concept.id
                ids.append(
                    int(conn.execute(insert(ConceptRow.__table__), row).inserted_primary_key[0])
                )
        return tuple(ids)

    def concepts(self) -> tuple[Concept, ...]:
        """Every concept, by id."""
        c = ConceptRow
        with self._engine.connect() as conn:
            rows = conn.execute(select(c.percept, c.prototype_id, c.eta, c.id).order_by(c.id))
            return tuple(Concept(p, proto, eta, id=cid) for p, proto, eta, cid in rows)

    def assert_memberships(self, memberships: Iterable[Membership]) -> None:
        """Insert memberships (or update the distance of a known shape-concept pair)."""
        m = MembershipRow.__table__
        with self._writing("the memberships") as conn:
            for index, ms in enumerate(memberships):
                record = (
                    f"membership {index} of the batch (shape {ms.shape} in concept {ms.concept})"
                )
                distance = _finite(ms.distance, "a membership's distance", record)
                if distance < 0:
                    raise KnowledgeBaseError(
                        f"a membership's distance must not be negative, actual value: {distance} in {record}"
                    )
                if conn.scalar(select(ShapeRow.id).where(ShapeRow.id == ms.shape)) is None:
                    raise KnowledgeBaseError(
                        f"a membership's shape must be stored, actual value: {ms.shape} in {record}"
                    )
                if conn.scalar(select(ConceptRow.id).where(ConceptRow.id == ms.concept)) is None:
                    raise KnowledgeBaseError(
                        f"a membership's concept must be stored, actual value: {ms.concept} in {record}"
                    )
                conn.execute(
                    delete(m).where(m.c.shape_id == ms.shape, m.c.concept_id == ms.concept)
                )
                conn.execute(
                    insert(m),
                    {"shape_id": ms.shape, "concept_id": ms.concept, "distance": distance},
                )

    def memberships(self, concept: int | None = None) -> tuple[Membership, ...]:
        """Memberships by concept and distance, or one concept's."""
        m = MembershipRow
        query = select(m.shape_id, m.concept_id, m.distance).order_by(
            m.concept_id, m.distance, m.shape_id
        )
        if concept is not None:
            query = query.where(m.concept_id == concept)
        with self._engine.connect() as conn:
            return tuple(Membership(s, c, d) for s, c, d in conn.execute(query))

    def assert_labels(self, labels: Iterable[Label]) -> None:
        """Give concepts names; naming a name again moves it to the new concept."""
        table = LabelRow.__table__
        with self._writing("the labels") as conn:
            for label in labels:
                if not label.name or not label.name.strip():
                    raise KnowledgeBaseError(
                        f"a label's name must not be empty, actual value: {label.name!r}"
                    )
                if conn.scalar(select(ConceptRow.id).where(ConceptRow.id == label.concept)) is None:
                    raise KnowledgeBaseError(
                        f"a label must name a stored concept, actual value: concept {label.concept} for label {label.name!r}"
                    )
                conn.execute(delete(table).where(table.c.name == label.name))
                conn.execute(insert(table), {"name": label.name, "concept_id": label.concept})

    def labels(self) -> tuple[Label, ...]:
        """Every label, by name."""
        with self._engine.connect() as conn:
            rows = conn.execute(select(LabelRow.name, LabelRow.concept_id).order_by(LabelRow.name))
            return tuple(Label(name, concept) for name, concept in rows)

    def label(self, name: str) -> Label:
        """The label ``name``; ``UnknownNameError`` (with a suggestion) if there is none."""
        labels = {label.name: label for label in self.labels()}
        if name not in labels:
            raise UnknownNameError(f"no concept is labelled {name}{_did_you_mean(name, labels)}")
        return labels[name]

    def assert_places(self, places: Iterable[Place]) -> None:
        """Name points of the room; naming a name again moves it."""
        table = PlaceRow.__table__
        with self._writing("the places") as conn:
            for place in places:
                record = f"place {place.name!r}"
                if not place.name or not place.name.strip():
                    raise KnowledgeBaseError(
                        f"a place's name must not be empty, actual value: {place.name!r}"
                    )
                x = _finite(place.x, "a place's x", record)
                y = _finite(place.y, "a place's y", record)
                conn.execute(delete(table).where(table.c.name == place.name))
                conn.execute(insert(table), {"name": place.name, "x": x, "y": y})

    def places(self) -> tuple[Place, ...]:
        """Every place, by name."""
        with self._engine.connect() as conn:
            rows = conn.execute(
                select(PlaceRow.name, PlaceRow.x, PlaceRow.y).order_by(PlaceRow.name)
            )
            return tuple(Place(name, x, y) for name, x, y in rows)

    def place(self, name: str) -> Place:
        """The place ``name``; ``UnknownNameError`` (with a suggestion) if there is none."""
        places = {place.name: place for place in self.places()}
        if name not in places:
            raise UnknownNameError(f"no place is called {name}{_did_you_mean(name, places)}")
        return places[name]

    # -- actions ------------------------------------------------------------------------------

    def assert_actions(
        self, actions: Iterable[Action], *, run_id: int | None = None
    ) -> tuple[int, ...]:
        """Insert learned actions with their contexts; return their ids."""
        ids = []
        with self._writing("the actions") as conn:
            for index, action in enumerate(actions):
                row, constraints = self._action_row(index, action, run_id)
                if action.id is not None:
                    row["id"] = action.id
                action_id = int(
                    conn.execute(insert(ActionRow.__table__), row).inserted_primary_key[0]
                )
                if constraints:
                    conn.execute(
                        insert(ConstraintRow.__table__),
                        [{**c, "action_id": action_id} for c in constraints],
                    )
                ids.append(action_id)
        return tuple(ids)

    @staticmethod
    def _action_row(index: int, action: Action, run_id: int | None) -> tuple[dict, list[dict]]:
        d, h = action.description, action.control_law
        record = f"action {index} of the batch ({d.percept} {d.behaviour})"
        if str(d.behaviour) not in set(Behaviour):
            raise KnowledgeBaseError(
                f"a description's behaviour must be one of {[str(b) for b in Behaviour]}, actual value: {d.behaviour!r} in {record}"
            )
        if d.percept not in PERCEPT_NAMES:
            raise KnowledgeBaseError(
                f"a description's percept must be one of {PERCEPT_NAMES}, actual value: {d.percept!r} in {record}"
            )
        constraints = []
        for position, c in enumerate(action.context.constraints):
            if c.op not in OPERATORS:
                raise KnowledgeBaseError(
                    f"a constraint's operator must be one of {OPERATORS}, actual value: {c.op!r} in constraint {position} of {record}"
                )
            if c.percept not in SCALAR_PERCEPTS:  # a context bounds scalar percepts (Eq 18)
                raise KnowledgeBaseError(
                    f"a constraint's percept must be a scalar percept, one of {SCALAR_PERCEPTS}, actual value: {c.percept!r} in constraint {position} of {record}"
                )
            constraints.append(
                {
                    "position": position,
                    "percept": c.percept,
                    "op": c.op,
                    "value": _finite(
                        c.value, "a constraint's value", f"constraint {position} of {record}"
                    ),
                }
            )
        figures = {
            name: _finite(getattr(action, name), f"an action's {name}", record)
            for name in ("precision", "recall", "repeatability")
        }
        row = {
            "run_id": run_id,
            "percept": d.percept,
            "behaviour": str(d.behaviour),
            "epsilon": _finite(d.epsilon, "a description's epsilon", record),
            "direction": d.direction,
            "epsilon_prime": _optional_finite(d.epsilon_prime, "a description's epsilon'", record),
            "drive": _finite(h.drive, "a control law's drive", record),
            "turn": _finite(h.turn, "a control law's turn", record),
            **figures,
            "utility": _finite(action.utility, "an action's utility", record),
            "description": str(d),
            "context": str(action.context),
            "control_law": str(h),
        }
        return row, constraints

    def actions(self, percept: str | None = None) -> tuple[Action, ...]:
        """Stored actions by id, or those whose description is on ``percept``."""
        a, c = ActionRow, ConstraintRow
        query = select(
            a.id,
            a.percept,
            a.behaviour,
            a.epsilon,
            a.direction,
            a.epsilon_prime,
            a.drive,
            a.turn,
            a.precision,
            a.recall,
            a.repeatability,
        ).order_by(a.id)
        if percept is not None:
            query = query.where(a.percept == percept)
        with self._engine.connect() as conn:
            rows = conn.execute(query).all()
            contexts: dict[int, list[Constraint]] = {row[0]: [] for row in rows}
            constraint_query = select(c.action_id, c.percept, c.op, c.value).order_by(
                c.action_id, c.position
            )
            if percept is not None:
                constraint_query = constraint_query.where(c.action_id.in_(list(contexts)))
            for action_id, p, op, value in conn.execute(constraint_query):
                contexts[action_id].append(Constraint(p, op, value))
        return tuple(
            Action(
                Description(p, Behaviour(b), eps, direction, eps_prime),
                Context(tuple(contexts[action_id])),
                ControlLaw(drive, turn),
                precision,
                recall,
                repeatability,
                id=action_id,
            )  # fmt: skip
            for action_id, p, b, eps, direction, eps_prime, drive, turn, precision, recall, repeatability in rows
        )

    # -- pushability (kb.pushability) ---------------------------------------------------------

    def assert_pushability(
        self,
        records: Iterable[Pushability],
        *,
        run_id: int | None = None,
        action_id: int | None = None,
    ) -> int:
        """Record the push action's tries and successes per concept (or label); return how many."""
        with self._writing("the pushability records") as conn:
            return insert_pushability(conn, records, run_id=run_id, action_id=action_id)

    def pushability(self) -> tuple[Pushability, ...]:
        """Every concept's (or label's) push record, summed."""
        with self._engine.connect() as conn:
            return select_pushability(conn)

    def pushable(self, concept: int | str) -> tuple[int, float | None]:
        """(pushes, moved_share) of a concept id or label; (0, None) when never pushed."""
        with self._engine.connect() as conn:
            return pushable(conn, concept)

    # -- goals and plans ----------------------------------------------------------------------

    def assert_goal(self, text_: str, compiled: PerceptGoal | Sequence[PerceptGoal] | Any) -> int:
        """Store a goal's text and its compiled form (percept goals, or any JSON); return its id."""
        if isinstance(compiled, PerceptGoal):
            compiled = [compiled]
        if (
            isinstance(compiled, Sequence)
            and not isinstance(compiled, str)
            and all(isinstance(g, PerceptGoal) for g in compiled)
        ):
            compiled = [_percept_goal_json(g) for g in compiled]
        compiled = _json(compiled, "a goal's compiled form")
        with self._writing("the goal") as conn:
            return int(
                conn.execute(
                    insert(GoalRow.__table__), {"text": text_, "compiled": compiled}
                ).inserted_primary_key[0]
            )

    def goal(self, goal_id: int) -> StoredGoal:
        """The goal ``goal_id``; ``UnknownNameError`` if there is none."""
        with self._engine.connect() as conn:
            row = conn.execute(
                select(GoalRow.text, GoalRow.compiled, GoalRow.created).where(GoalRow.id == goal_id)
            ).first()
        if row is None:
            raise UnknownNameError(f"no goal {goal_id} in the knowledge base")
        text_, compiled, created = row
        goals = [_percept_goal_from(g) for g in compiled] if isinstance(compiled, list) else [None]
        if goals and all(g is not None for g in goals):
            compiled = tuple(goals)
        return StoredGoal(goal_id, text_, compiled, created)

    def assert_plan(self, plan: Plan, *, goal_id: int | None = None) -> int:
        """Store a plan with its explanation trace; return its id."""
        status = self._status(plan.status)
        with self._writing("the plan") as conn:
            row = {
                "goal_id": goal_id,
                "goal": plan.goal,
                "status": status,
                "reason": plan.reason,
                "created": datetime.now(UTC),
            }
            if plan.id is not None:
                row["id"] = plan.id
            plan_id = int(conn.execute(insert(PlanRow.__table__), row).inserted_primary_key[0])
            self._insert_steps(conn, plan_id, 0, plan.steps)
        return plan_id

    def update_plan(
        self,
        plan_id: int,
        *,
        status: PlanStatus | None = None,
        reason: str | None = None,
        steps: Sequence[PlanStep] = (),
    ) -> None:
        """Change a plan's status or reason and append steps (their ``parent`` indexes the whole plan)."""
        values: dict[str, Any] = {}
        if status is not None:
            values["status"] = self._status(status)
        if reason is not None:
            values["reason"] = reason
        with self._writing("the plan's update") as conn:
            if conn.scalar(select(PlanRow.id).where(PlanRow.id == plan_id)) is None:
                raise UnknownNameError(f"no plan {plan_id} in the knowledge base")
            if values:
                conn.execute(
                    update(PlanRow.__table__).where(PlanRow.id == plan_id).values(**values)
                )
            first = (
                conn.scalar(
                    select(func.count())
                    .select_from(PlanStepRow)
                    .where(PlanStepRow.plan_id == plan_id)
                )
                or 0
            )
            self._insert_steps(conn, plan_id, int(first), steps)

    @staticmethod
    def _status(status: object) -> str:
        if str(status) not in set(PlanStatus):
            raise KnowledgeBaseError(
                f"a plan's status must be one of {[str(s) for s in PlanStatus]}, actual value: {status!r}"
            )
        return str(status)

    @staticmethod
    def _insert_steps(
        conn: Connection, plan_id: int, first: int, steps: Sequence[PlanStep]
    ) -> None:
        count = first + len(steps)
        rows = []
        for i, step in enumerate(steps):
            position = first + i
            record = f"step {position} of plan {plan_id} ({step.kind}: {step.summary})"
            if step.parent is not None and not (
                0 <= step.parent < count and step.parent != position
            ):
                raise KnowledgeBaseError(
                    f"a step's parent must be another step of the plan (0..{count - 1}), actual value: {step.parent} in {record}"
                )
            if not step.kind:
                raise KnowledgeBaseError(f"a step's kind must not be empty in {record}")
            data = _json(dict(step.data), f"the data of {record}")
            try:
                order = _index(step.order)
            except TypeError:
                order = -1
            if not 0 <= order <= _MAX_ORDER:
                raise KnowledgeBaseError(
                    f"a step's order must be an integer in 0..{_MAX_ORDER}, actual value: {step.order!r} in {record}"
                )
            rows.append(
                {
                    "plan_id": plan_id,
                    "position": position,
                    "parent": step.parent,
                    "order": order,
                    "kind": step.kind,
                    "summary": step.summary,
                    "data": data,
                    "t_start": _optional_finite(step.t_start, "a step's start", record),
                    "t_end": _optional_finite(step.t_end, "a step's end", record),
                }
            )
        # Parents before children: the tree's foreign key is checked row by row.
        placed: set[int] = set(range(first))
        ordered: list[dict] = []
        pending = rows
        while pending:
            ready = [r for r in pending if r["parent"] is None or r["parent"] in placed]
            if not ready:
                raise KnowledgeBaseError(
                    f"a plan's steps must form a tree, actual cycle through steps {sorted(r['position'] for r in pending)}"
                )
            ordered.extend(ready)
            placed.update(r["position"] for r in ready)
            pending = [r for r in pending if r["position"] not in placed]
        if ordered:
            conn.execute(insert(PlanStepRow.__table__), ordered)

    def plan(self, plan_id: int) -> Plan:
        """The plan ``plan_id`` with its steps; ``UnknownNameError`` if there is none."""
        s = PlanStepRow
        with self._engine.connect() as conn:
            row = conn.execute(
                select(PlanRow.goal, PlanRow.status, PlanRow.reason).where(PlanRow.id == plan_id)
            ).first()
            if row is None:
                raise UnknownNameError(f"no plan {plan_id} in the knowledge base")
            steps = conn.execute(
                select(s.kind, s.summary, s.parent, s.order, s.data, s.t_start, s.t_end)
                .where(s.plan_id == plan_id)
                .order_by(s.position)
            )
            trace = tuple(
                PlanStep(k, summary, parent, order, data or {}, t0, t1)
                for k, summary, parent, order, data, t0, t1 in steps
            )
        goal, status, reason = row
        return Plan(goal, PlanStatus(status), trace, reason, id=plan_id)

    def plans(self) -> tuple[Plan, ...]:
        """Every plan with its steps, by id."""
        with self._engine.connect() as conn:
            ids = conn.scalars(select(PlanRow.id).order_by(PlanRow.id)).all()
        return tuple(self.plan(plan_id) for plan_id in ids)

    # -- for users ----------------------------------------------------------------------------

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


class RunWriter:
    """Buffers a run's perception stream tick by tick and commits it in batches.

    Each ``add`` is one tick; every ``every`` ticks the buffered trackers (their latest state),
    snapshots, percepts and frames go to the knowledge base in ONE transaction. ``close``
    commits what is left. Used as a context manager it closes even when the loop fails, so
    nothing perceived before the failure is lost.

    >>> with KnowledgeBase.open("sqlite://") as kb:
    ...     run = kb.begin_run(Run("empty-room"))
    ...     with kb.writer(run, every=10) as writer:
    ...         for i in range(25):
    ...             _ = writer.add(i * 0.1, trackers=[Tracker(1, 0.0)], percepts=[Percept(1, i * 0.1, "dist", 2.0)])
    ...     (writer.batches, writer.rows)
    (3, 25)
    """

    def __init__(self, kb: KnowledgeBase, run_id: int, *, every: int = 100) -> None:
        if every < 1:
            raise KnowledgeBaseError(
                f"a writer's batch size (ticks) must be positive, actual value: {every}"
            )
        self.kb = kb
        self.run_id = run_id
        self.every = every
        self.batches = 0
        """Batches committed so far."""
        self.rows = 0
        """Percept rows committed so far."""
        self._ticks = 0
        self._trackers: dict[int, Tracker] = {}
        self._snapshots: list[Snapshot] = []
        self._percepts: list[Percept] = []
        self._frames: list[FrameRecord] = []

    def add(
        self,
        t: float,
        *,
        trackers: Iterable[Tracker] = (),
        ended: Iterable[Tracker] = (),
        snapshots: Iterable[Snapshot] = (),
        percepts: Iterable[Percept] = (),
        frame: FrameRecord | None = None,
    ) -> int | None:
        """Buffer one tick at time ``t``; return the batch number if this tick committed a batch."""
        for tracker in trackers:
            self._trackers[tracker.id] = tracker
        for tracker in ended:
            self._trackers[tracker.id] = tracker
        self._snapshots.extend(snapshots)
        self._percepts.extend(percepts)
        if frame is not None:
            self._frames.append(frame)
        self._ticks += 1
        return self.flush() if self._ticks >= self.every else None

    def add_tick(self, tick: PerceptsLike, *, frame: FrameRecord | None = None) -> int | None:
        """Buffer one tick of perception (``grounding.pipeline.Percepts`` or alike)."""
        return self.add(
            tick.t,
            trackers=tick.trackers,
            ended=tick.ended,
            snapshots=tick.snapshots,
            percepts=tick.percepts,
            frame=frame,
        )

    def flush(self) -> int | None:
        """Commit the buffer as one batch; return its number (1, 2, ...), None if it was empty.

        A batch the knowledge base refuses is dropped whole (nothing of it is written) and the
        ``KnowledgeBaseError`` naming the bad record is raised.
        """
        if not (self._trackers or self._snapshots or self._percepts or self._frames):
            self._ticks = 0
            return None
        trackers, snapshots = list(self._trackers.values()), self._snapshots
        percepts, frames = self._percepts, self._frames
        self._trackers, self._snapshots, self._percepts, self._frames = {}, [], [], []
        self._ticks = 0
        self.rows += self.kb.record_batch(
            self.run_id, trackers=trackers, snapshots=snapshots, percepts=percepts, frames=frames
        )
        self.batches += 1
        return self.batches

    def close(self, *, end_run: bool = False) -> None:
        """Commit what is buffered; with ``end_run`` also record the run's end."""
        self.flush()
        if end_run:
            self.kb.end_run(self.run_id)

    def __enter__(self) -> RunWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
