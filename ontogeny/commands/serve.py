"""``ontogeny serve``: the knowledge base as read-only web pages (datasette with ontogeny's plugin)."""

from __future__ import annotations

from typing import Annotated

import typer

from kb.store import DEFAULT_URL
from ontogeny.options import DbOption, OptionError


def register(app: typer.Typer) -> None:
    """Add ``serve`` to ``app``."""

    @app.command()
    def serve(
        db: DbOption = DEFAULT_URL,
        port: Annotated[int, typer.Option(help="The TCP port to listen on.")] = 8001,
        host: Annotated[
            str,
            typer.Option(help="The address to listen on (loopback: this machine only)."),
        ] = "127.0.0.1",
    ) -> None:
        """Browse the knowledge base in a web browser (read-only).

        Tables and views (filter, facet, JSON), each plan's trace tree and Figure 7 drawing,
        each concept's shape, each action's deltas and context, and a read-only SQL box. SQLite
        knowledge bases only (datasette's); needs the web extra (pip install 'ontogeny[web]').
        """
        if not 0 <= port <= 65535:
            raise OptionError(f"--port must be from 0 to 65535, actual value: {port}")
        from ontogeny.serve import build

        ds = build(db)  # every refusal (URL, file, schema, extra) before the server starts
        import uvicorn

        typer.echo(f"serving {db} read-only on http://{host}:{port}/-/ontogeny (Ctrl-C stops)")
        uvicorn.run(ds.app(), host=host, port=port, log_level="warning")
