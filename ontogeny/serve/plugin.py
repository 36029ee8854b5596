"""The datasette plugin: the plan, concept, action and SQL pages, and links to them from tables.

Registered by ``ontogeny.serve.app.build`` on the one datasette instance it makes; the pages
read the knowledge base through ``ontogeny.serve.pages`` (the store's API and its read-only
guard), one call at a time in a worker thread, so the server's loop is never blocked by a
drawing. Pictures are cached per (page, id) until the database file changes.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from datasette import hookimpl
from datasette.utils.asgi import Response
from markupsafe import Markup, escape

from kb.errors import OntogenyError, UnknownNameError
from kb.store import KnowledgeBase
from ontogeny.serve import pages

PREFIX = "/-/ontogeny"
ROW_LIMIT = 1000
"""Rows of a query's answer the SQL page shows at most (the rest is counted, not shown)."""


class Site:
    """The state the pages share: the open knowledge base, a lock, and the picture cache."""

    def __init__(self, url: str, path: Path) -> None:
        self.kb = KnowledgeBase.open(url, create=False)
        self.path = path
        self.lock = threading.Lock()
        self.pictures: dict[tuple[str, int], tuple[float, bytes | None]] = {}
        # The pages' libraries (matplotlib, the planner's trace) load now, not at a first visit.
        import ontogeny.pictures.actions
        import ontogeny.pictures.plan
        import ontogeny.pictures.shapes  # noqa: F401

    async def call(self, fn: Callable[..., Any], *args: Any) -> Any:
        def locked() -> Any:
            with self.lock:
                return fn(self.kb, *args)

        return await asyncio.to_thread(locked)

    async def picture(self, kind: str, key: int, fn: Callable[..., Any]) -> bytes | None:
        stamp = self.path.stat().st_mtime
        cached = self.pictures.get((kind, key))
        if cached is not None and cached[0] == stamp:
            return cached[1]
        data = await self.call(fn, key)
        self.pictures[(kind, key)] = (stamp, data)
        return data


SITE: dict[str, Site] = {}
"""The site of the running server (one per process: datasette's plugins are process-wide)."""


def _site() -> Site:
    return SITE["site"]


async def _render(datasette: Any, request: Any, template: str, context: dict) -> Response:
    html = await datasette.render_template(template, context | {"prefix": PREFIX}, request=request)
    return Response.html(html)


async def _error(datasette: Any, request: Any, error: OntogenyError, status: int) -> Response:
    html = await datasette.render_template(
        "ontogeny_error.html", {"prefix": PREFIX, "message": str(error)}, request=request
    )
    return Response.html(html, status=status)


def _page(template: str, fn: Callable[..., dict]) -> Callable:
    async def view(datasette: Any, request: Any) -> Response:
        key = int(request.url_vars["id"])
        try:
            context = await _site().call(fn, key)
        except UnknownNameError as error:
            return await _error(datasette, request, error, 404)
        return await _render(datasette, request, template, context)

    return view


def _png(kind: str, fn: Callable[..., bytes | None]) -> Callable:
    async def view(request: Any) -> Response:
        key = int(request.url_vars["id"])
        try:
            data = await _site().picture(kind, key, fn)
        except UnknownNameError as error:
            return Response.text(str(error), status=404)
        if data is None:
            return Response.text(f"the knowledge base keeps no picture of {kind} {key}", status=404)
        return Response(data, content_type="image/png")

    return view


async def index(datasette: Any, request: Any) -> Response:
    return await _render(
        datasette, request, "ontogeny_index.html", await _site().call(pages.index_page)
    )


async def sql(datasette: Any, request: Any) -> Response:
    """The SQL box: the statement runs through ``KnowledgeBase.query``, the read-only guard of
    ``ontogeny sql``; a refusal shows the guard's message (status 400)."""
    statement = request.args.get("sql") or ""
    context: dict[str, Any] = {"sql": statement, "columns": [], "rows": [], "error": None}
    status = 200
    if statement.strip():
        try:
            columns, rows = await _site().call(lambda kb, s: kb.query(s), statement)
        except OntogenyError as error:
            context["error"] = f"error: {error}"
            status = 400
        else:
            context |= {"columns": columns, "rows": rows[:ROW_LIMIT], "total": len(rows)}
    html = await datasette.render_template(
        "ontogeny_sql.html", context | {"prefix": PREFIX, "limit": ROW_LIMIT}, request=request
    )
    return Response.html(html, status=status)


@hookimpl
def register_routes(datasette: Any) -> list:
    return [
        (rf"^{PREFIX}/?$", index),
        (rf"^{PREFIX}/sql$", sql),
        (rf"^{PREFIX}/plan/(?P<id>\d+)$", _page("ontogeny_plan.html", pages.plan_page)),
        (rf"^{PREFIX}/plan/(?P<id>\d+)\.png$", _png("plan", pages.plan_png)),
        (rf"^{PREFIX}/concept/(?P<id>\d+)$", _page("ontogeny_concept.html", pages.concept_page)),
        (rf"^{PREFIX}/concept/(?P<id>\d+)\.png$", _png("concept", pages.concept_png)),
        (rf"^{PREFIX}/action/(?P<id>\d+)$", _page("ontogeny_action.html", pages.action_page)),
        (rf"^{PREFIX}/action/(?P<id>\d+)\.png$", _png("action", pages.action_png)),
    ]


LINKED = {
    ("plans", "id"): "plan",
    ("concepts", "id"): "concept",
    ("actions", "id"): "action",
    (None, "plan_id"): "plan",
    (None, "concept_id"): "concept",
    (None, "action_id"): "action",
}
"""Cells of datasette's table pages that link to the plugin's pages: (table or any, column)."""


@hookimpl
def render_cell(value: Any, column: str, table: str | None) -> Markup | None:
    page = LINKED.get((table, column)) or LINKED.get((None, column))
    if page is None or isinstance(value, bool) or not isinstance(value, int):
        return None
    return Markup(f'<a href="{PREFIX}/{page}/{value}">{escape(str(value))}</a>')


@hookimpl
def menu_links() -> list[dict]:
    return [
        {"href": f"{PREFIX}", "label": "Plans, concepts, actions"},
        {"href": f"{PREFIX}/sql", "label": "Read-only SQL"},
    ]
