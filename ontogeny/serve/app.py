"""The datasette instance over a knowledge base: read-only, its own SQL off, ontogeny's plugin on.

datasette reads SQLite files only, so a PostgreSQL (or in-memory) URL is refused with a
``ServeError`` naming the URL (the command line exits 2). Datasette's own SQL (the query box,
``?sql=`` and ``_where=``) is switched off (``default_allow_sql``), so every user statement goes
through the plugin's SQL page and ``KnowledgeBase.query``, the guard ``ontogeny sql`` uses.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from sqlalchemy.engine import make_url
from sqlalchemy.exc import ArgumentError

from kb.errors import OntogenyError
from kb.schema import VIEWS
from kb.store import KnowledgeBase

TEMPLATES = Path(__file__).parent / "templates"
DATABASE = "kb"
"""The database's name in datasette's URLs (``/kb/v_trackers``)."""
LOOPBACK = "127.0.0.1"


class ServeError(OntogenyError, ValueError):
    """Raised when ``ontogeny serve`` cannot serve what it was given (a URL, a missing extra)."""


def sqlite_path(url: str) -> Path:
    """The SQLite file a knowledge-base URL names.

    Raises:
        ServeError: the URL is not SQLite (datasette reads SQLite files only), is in memory, or
            names a file that does not exist.
    """
    try:
        parsed = make_url(url)
    except ArgumentError:
        raise ServeError(f"--db must be an SQLAlchemy URL, actual value: {url!r}") from None
    if parsed.get_backend_name() != "sqlite":
        raise ServeError(
            f"ontogeny serve reads SQLite knowledge bases only (it is built on datasette, which "
            f"is SQLite-only), actual URL: {parsed.render_as_string(hide_password=True)}; query "
            f"a PostgreSQL knowledge base with `ontogeny sql`, `ontogeny trace` and `ontogeny "
            f"kb info`, or serve a SQLite copy of it"
        )
    database = parsed.database or ""
    if database in ("", ":memory:") or parsed.query.get("mode") == "memory":
        raise ServeError(f"ontogeny serve needs a SQLite file, actual URL: {url!r} (in memory)")
    if database.startswith("file:"):
        database = database[len("file:") :]
    path = Path(database)
    if not path.is_file():
        raise ServeError(f"--db names no SQLite file, actual value: {url!r} ({path} is missing)")
    return path.resolve()


def build(url: str) -> Any:
    """The ``datasette.app.Datasette`` of the knowledge base at ``url`` (a SQLite file).

    Raises:
        ServeError: see ``sqlite_path``; or datasette is not installed (the ``web`` extra).
        KnowledgeBaseError: the file is not a knowledge base of this schema version.
    """
    path = sqlite_path(url)
    try:
        from datasette.app import Datasette
        from datasette.database import Database
        from datasette.plugins import pm
    except ImportError:
        raise ServeError("ontogeny serve needs datasette: pip install 'ontogeny[web]'") from None
    from ontogeny.serve import plugin

    KnowledgeBase.open(url, create=False).close()  # the schema version, checked before serving
    old = plugin.SITE.pop("site", None)
    if old is not None:
        old.close()
    plugin.SITE["site"] = plugin.Site(url, path)
    if not pm.is_registered(plugin):
        pm.register(plugin, name="ontogeny")
    tables = {view: {"description": f"The view {view} (kb.schema)."} for view in VIEWS}
    metadata = {
        "title": "Ontogeny knowledge base",
        "description": "Read-only. Plans, concepts and actions: /-/ontogeny; SQL: /-/ontogeny/sql",
        "databases": {DATABASE: {"tables": tables}},
    }
    # Counts and facet suggestions on a table of millions of percepts stop at the time limits.
    settings = {
        "default_allow_sql": False, "sql_time_limit_ms": 1000, "facet_time_limit_ms": 200,
        "suggest_facets": False, "max_returned_rows": 1000,
    }  # fmt: skip
    # datasette prints every error answered (a 404, a sort stopped at the time limit) as a rich
    # traceback with its locals when rich is installed; the page says it, so the console does
    # not (a 500 still prints its traceback).
    import datasette.handle_exception

    datasette.handle_exception.rich = None
    ds = Datasette(metadata=metadata, settings=settings, template_dir=str(TEMPLATES), cors=False)
    # Named "kb" in the URLs whatever the file is called; mutable: a run may still be writing.
    ds.add_database(Database(ds, path=str(path), is_mutable=True), name=DATABASE)
    return ds


def serve(url: str, host: str = LOOPBACK, port: int = 8001) -> None:
    """Serve the knowledge base at ``url`` on ``host:port`` until interrupted."""
    import uvicorn

    ds = build(url)
    uvicorn.run(ds.app(), host=host, port=port, log_level="warning")
