"""Per-dialect bulk inserts of percept rows and series reads off the series index."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from sqlalchemy import Connection, Engine, insert, text

from kb.errors import KnowledgeBaseError
from kb.ontology import PerceptKind
from kb.schema import PerceptRow
from kb.store.engines import _one_line

_ROWS_PER_STATEMENT = 200  # x 4 columns stays far below SQLite's 32766 bound variables
_P = PerceptRow.__table__


@dataclass(frozen=True)
class Layout:
    """The bound columns of one kind of percept row, and the constants the others take."""

    columns: tuple[str, ...]
    constants: tuple[tuple[str, object], ...] = ()

    def sql(self, run_id: int, rows: int) -> str:
        constants = "".join(f", {v!r}" for _, v in self.constants)
        one = f"({int(run_id)}, {', '.join('?' * len(self.columns))}{constants})"
        names = ", ".join(("run_id", *self.columns, *(c for c, _ in self.constants)))
        return f"INSERT INTO percepts ({names}) VALUES {', '.join([one] * rows)}"


SCALAR, POINT, INDICES = "scalar", "point", "indices"
"""The forms of a percept's value: a float, a point (x, y), beam indices (JSON text)."""


def form_of(kind: PerceptKind) -> str:
    """How a percept kind's value is stored: ``SCALAR``, ``POINT`` or ``INDICES``."""
    if not kind.vector:
        return SCALAR
    return INDICES if kind.indices else POINT


_SCALAR_ROWS = Layout(("tracker_id", "t", "name", "value"))


def layout_of(kind: PerceptKind) -> Layout:
    """The row layout of a kind: scalars share one (the name bound); a vector kind has its own,
    binding only the columns it fills (halving SQLite's binding work) with its name constant."""
    form = form_of(kind)
    if form == SCALAR:
        return _SCALAR_ROWS
    columns = ("tracker_id", "t", "supp") if form == INDICES else ("tracker_id", "t", "x", "y")
    return Layout(columns, (("name", kind.name),))


SERIES_COLUMNS = {SCALAR: "value", POINT: "x, y", INDICES: "supp"}
"""The columns a series of each form is read from (after ``t``)."""


@dataclass
class PerceptGroups:
    """A batch's percept rows as flat insert values, one list per layout; ``count`` rows in all."""

    flat: dict[Layout, list[Any]] = field(default_factory=dict)
    count: int = 0


def insert_percepts(conn: Connection, run_id: int, groups: PerceptGroups) -> None:
    """Insert a batch's percept rows, layout by layout, by the dialect's fastest path."""
    for layout, flat in groups.flat.items():
        if not flat:
            continue
        width = len(layout.columns)
        if conn.dialect.name == "postgresql" and conn.dialect.driver == "psycopg":
            # COPY: PostgreSQL's bulk path, in the same transaction as the rest of the batch.
            names = ", ".join(("run_id", *layout.columns, *(c for c, _ in layout.constants)))
            constants = tuple(v for _, v in layout.constants)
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
                    **dict(layout.constants),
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


def series_rows(engine: Engine, run_id: int, key: int | None, name: str, columns: str) -> list[Any]:
    """The rows (t, columns...) of one series, in time order, off the series index."""
    who = "tracker_id IS NULL" if key is None else "tracker_id = {mark}"
    sql = f"SELECT t, {columns} FROM percepts WHERE run_id = {{mark}} AND {who} AND name = {{mark}} ORDER BY t"
    params = (run_id, name) if key is None else (run_id, key, name)
    style = engine.dialect.paramstyle
    with engine.connect() as conn:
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
