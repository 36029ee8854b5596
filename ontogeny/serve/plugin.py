"""The datasette plugin: the plan, concept, action and SQL pages, and links to them from tables.

Registered by ``ontogeny.serve.app.build`` on the one datasette instance it makes; the pages
read the knowledge base through ``ontogeny.serve.pages`` (the store's API and its read-only
guard), one call at a time in a worker thread, so the server's loop is never blocked; the
pictures are drawn by a ``Painter`` in its own thread, most of them before they are asked for.
"""

from __future__ import annotations

import asyncio
import contextlib
import heapq
import itertools
import threading
from collections.abc import Callable
from concurrent.futures import Future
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
WARM_LIMIT = 100
"""Pictures drawn at start at most: the newest plans', then the concepts' and actions'."""
DRAW: dict[str, Callable[[KnowledgeBase, int], bytes | None]] = {
    "plan": pages.plan_png,
    "concept": pages.concept_png,
    "action": pages.action_png,
}


class Painter:
    """Draws the pictures in one background thread, the ones asked for first, and keeps them.

    At start it queues the newest plans' pictures, then the concepts' and the actions' (up to
    ``WARM_LIMIT`` in all) at a low priority, so the first visit finds them drawn; a page's
    visit queues its own picture ahead of them, and a picture asked for is awaited, never drawn
    twice. One thread, because matplotlib is not thread-safe; its own connection to the
    knowledge base, so drawing never holds the pages' lock. A picture is kept until the
    database file changes (its mtime).
    """

    URGENT, WARM = 0, 1

    def __init__(self, url: str, path: Path) -> None:
        self.url = url
        self.path = path
        self.pictures: dict[tuple[str, int], tuple[float, bytes | None]] = {}
        self.pending: dict[tuple[str, int], Future] = {}
        self.queue: list[tuple[int, int, tuple[str, int]]] = []
        self.count = itertools.count()
        self.ready = threading.Condition()
        self.stopped = False
        self.drawn = 0
        """Pictures drawn so far (each key once per version of the file)."""
        self.thread = threading.Thread(target=self._run, name="ontogeny-painter", daemon=True)
        self.thread.start()

    def request(self, kind: str, key: int, *, urgent: bool = True) -> Future:
        """The future bytes (or None) of ``kind`` ``key``'s picture; queued if not drawn yet."""
        stamp = self.path.stat().st_mtime
        with self.ready:
            cached = self.pictures.get((kind, key))
            if cached is not None and cached[0] == stamp:
                done: Future = Future()
                done.set_result(cached[1])
                return done
            future = self.pending.get((kind, key))
            if future is None:
                future = self.pending[(kind, key)] = Future()
            elif not urgent:
                return future
            # An urgent request of a queued key queues it again, ahead; the later pop skips it.
            priority = self.URGENT if urgent else self.WARM
            heapq.heappush(self.queue, (priority, next(self.count), (kind, key)))
            self.ready.notify()
            return future

    def stop(self) -> None:
        with self.ready:
            self.stopped = True
            self.ready.notify()

    def _warm(self, kb: KnowledgeBase) -> None:
        _, plans = kb.query(f"SELECT id FROM plans ORDER BY id DESC LIMIT {WARM_LIMIT}")
        _, concepts = kb.query(f"SELECT id FROM concepts ORDER BY id LIMIT {WARM_LIMIT}")
        _, actions = kb.query(f"SELECT id FROM actions ORDER BY id LIMIT {WARM_LIMIT}")
        keys = [("plan", r[0]) for r in plans] + [("concept", r[0]) for r in concepts]
        keys += [("action", r[0]) for r in actions]
        for kind, key in keys[:WARM_LIMIT]:
            self.request(kind, int(key), urgent=False)

    def _run(self) -> None:
        kb = KnowledgeBase.open(self.url, create=False)
        try:
            # A KB the warm-up cannot list is still drawn one asked-for picture at a time.
            with contextlib.suppress(OntogenyError):
                self._warm(kb)
            while True:
                with self.ready:
                    while not self.queue and not self.stopped:
                        self.ready.wait()
                    if self.stopped:
                        return
                    _, _, (kind, key) = heapq.heappop(self.queue)
                    future = self.pending.get((kind, key))
                if future is None or future.done():
                    continue
                stamp = self.path.stat().st_mtime
                try:
                    data = DRAW[kind](kb, key)
                except Exception as error:  # noqa: BLE001 - handed to the request that waits
                    with self.ready:
                        self.pending.pop((kind, key), None)
                    future.set_exception(error)
                    continue
                with self.ready:
                    self.pictures[(kind, key)] = (stamp, data)
                    self.pending.pop((kind, key), None)
                    self.drawn += 1
                future.set_result(data)
        finally:
            kb.close()


class Site:
    """The state the pages share: the open knowledge base, a lock, and the painter."""

    def __init__(self, url: str, path: Path) -> None:
        self.kb = KnowledgeBase.open(url, create=False)
        self.path = path
        self.lock = threading.Lock()
        # The pages' libraries (matplotlib, the planner's trace) load now, not at a first visit.
        import ontogeny.pictures.actions
        import ontogeny.pictures.plan
        import ontogeny.pictures.shapes  # noqa: F401

        self.painter = Painter(url, path)

    def close(self) -> None:
        self.painter.stop()
        self.kb.close()

    async def call(self, fn: Callable[..., Any], *args: Any) -> Any:
        def locked() -> Any:
            with self.lock:
                return fn(self.kb, *args)

        return await asyncio.to_thread(locked)

    async def picture(self, kind: str, key: int) -> bytes | None:
        return await asyncio.wrap_future(self.painter.request(kind, key))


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


def _page(template: str, fn: Callable[..., dict], kind: str) -> Callable:
    async def view(datasette: Any, request: Any) -> Response:
        key = int(request.url_vars["id"])
        try:
            context = await _site().call(fn, key)
        except UnknownNameError as error:
            return await _error(datasette, request, error, 404)
        _site().painter.request(kind, key)  # the picture the page shows, drawn while it loads
        return await _render(datasette, request, template, context)

    return view


def _png(kind: str) -> Callable:
    async def view(request: Any) -> Response:
        key = int(request.url_vars["id"])
        try:
            data = await _site().picture(kind, key)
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
        (rf"^{PREFIX}/plan/(?P<id>\d+)$", _page("ontogeny_plan.html", pages.plan_page, "plan")),
        (rf"^{PREFIX}/plan/(?P<id>\d+)\.png$", _png("plan")),
        (
            rf"^{PREFIX}/concept/(?P<id>\d+)$",
            _page("ontogeny_concept.html", pages.concept_page, "concept"),
        ),
        (rf"^{PREFIX}/concept/(?P<id>\d+)\.png$", _png("concept")),
        (
            rf"^{PREFIX}/action/(?P<id>\d+)$",
            _page("ontogeny_action.html", pages.action_page, "action"),
        ),
        (rf"^{PREFIX}/action/(?P<id>\d+)\.png$", _png("action")),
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
