"""``ontogeny sql`` and ``ontogeny kb info``: read the knowledge base in plain SQL, and its size."""

from __future__ import annotations

import base64
import csv
import json
import math
import sys
from typing import Annotated, Any

import typer
from rich.markup import escape

from kb.errors import KnowledgeBaseError
from kb.store import DEFAULT_URL, KnowledgeBase
from ontogeny.options import DbOption


def _plain(value: Any) -> Any:
    """A cell as JSON or CSV can carry it: bytes as base64, non-finite floats as null."""
    if isinstance(value, bytes | bytearray | memoryview):
        return base64.b64encode(bytes(value)).decode("ascii")
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, "isoformat"):
        return value.isoformat()
    return value


def _shown(value: Any) -> str:
    """A cell as the table shows it."""
    if value is None:
        return "NULL"
    if isinstance(value, bytes | bytearray | memoryview):
        return f"<{len(bytes(value))} bytes>"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, dict | list):
        return json.dumps(value)
    return str(value)


def register(app: typer.Typer) -> None:
    """Add ``sql`` and the ``kb`` group (``kb info``) to ``app``."""

    @app.command()
    def sql(
        statement: Annotated[str, typer.Argument(help='The SQL, e.g. "SELECT * FROM v_actions".')],
        db: DbOption = DEFAULT_URL,
        as_json: Annotated[
            bool, typer.Option("--json", help="Print the rows as a JSON list of objects.")
        ] = False,
        as_csv: Annotated[
            bool, typer.Option("--csv", help="Print the rows as CSV with a header.")
        ] = False,
    ) -> None:
        """Run a read-only SQL query on the knowledge base."""
        if as_json and as_csv:
            raise KnowledgeBaseError("choose one output format: --json or --csv, not both")
        with KnowledgeBase.open(db, create=False) as kb:
            columns, rows = kb.query(statement)
        if as_json:
            records = [{c: _plain(v) for c, v in zip(columns, row, strict=True)} for row in rows]
            typer.echo(json.dumps(records, indent=None))
        elif as_csv:
            writer = csv.writer(sys.stdout, lineterminator="\n")
            writer.writerow(columns)
            writer.writerows([[_plain(v) for v in row] for row in rows])
        else:
            from rich.console import Console
            from rich.table import Table

            table = Table(*columns, caption=f"{len(rows)} row{'s' if len(rows) != 1 else ''}")
            for row in rows:
                table.add_row(*(escape(_shown(v)) for v in row))  # dir[head(rho)] is text
            Console().print(table)

    kb_app = typer.Typer(help="The knowledge base itself: kb info.", no_args_is_help=True)

    @kb_app.command()
    def info(
        db: DbOption = DEFAULT_URL,
        as_json: Annotated[bool, typer.Option("--json", help="Print as one JSON object.")] = False,
    ) -> None:
        """Print the schema version and each table's row count."""
        with KnowledgeBase.open(db, create=False) as kb:
            version, counts, url = kb.schema_version, kb.counts(), kb.url
        if as_json:
            typer.echo(json.dumps({"url": url, "schema_version": version, "counts": counts}))
            return
        from rich.console import Console
        from rich.table import Table

        table = Table("table", "rows", title=f"schema version {version}", caption=url)
        for name, count in counts.items():
            table.add_row(name, str(count))
        Console().print(table)

    app.add_typer(kb_app, name="kb")
