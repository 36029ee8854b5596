"""``ontogeny serve``'s refusals and pages, without a browser (datasette's own ASGI client)."""

from __future__ import annotations

import asyncio
import dataclasses
import importlib.util
from pathlib import Path

import pytest

from kb.errors import UnknownNameError
from kb.store import KnowledgeBase
from ontogeny.cli import main
from ontogeny.serve import pages
from tests.ontogeny.serve_kb import build

needs_datasette = pytest.mark.skipif(
    importlib.util.find_spec("datasette") is None, reason="pip install 'ontogeny[web]'"
)


def test_a_postgresql_url_is_refused_with_exit_2(capsys: pytest.CaptureFixture[str]):
    assert main(["serve", "--db", "postgresql+psycopg://me:secret@localhost/kb"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ontogeny serve reads SQLite knowledge bases only")
    assert "secret" not in err and err.count("\n") == 1


def test_a_missing_file_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    assert main(["serve", "--db", f"sqlite:///{tmp_path / 'none.db'}"]) == 2
    assert "names no SQLite file" in capsys.readouterr().err


def test_the_plan_page_holds_the_tree_and_what_it_names(tmp_path: Path):
    url = f"sqlite:///{tmp_path / 'kb.db'}"
    ids = build(url)
    with KnowledgeBase.open(url, create=False) as kb:
        page = pages.plan_page(kb, ids["plan"])
        (root,) = page["tree"]
        assert [c["kind"] for c in root["children"]] == ["bind", "decide", "outcome"]
        assert page["named"] == {
            "trackers": [7],
            "concepts": [ids["concept"]],
            "labels": ["recycle-bin"],
        }
        assert pages.concept_png(kb, ids["concept"]).startswith(b"\x89PNG")
        assert pages.action_png(kb, ids["action"]).startswith(b"\x89PNG")
        again = dataclasses.replace(kb.actions()[0], id=None)
        (other,) = kb.assert_actions([again], run_id=ids["run"])  # a run without deltas
        assert pages.action_png(kb, other) is None


@needs_datasette
def test_the_sql_page_runs_reads_and_refuses_writes(tmp_path: Path):
    from ontogeny.serve import build as build_app

    path = tmp_path / "kb.db"
    build(f"sqlite:///{path}")
    before = path.read_bytes()
    ds = build_app(f"sqlite:///{path}")

    async def get(url: str):  # noqa: ANN202
        return await ds.client.get(url)

    ok = asyncio.run(get("/-/ontogeny/sql?sql=SELECT+goal+FROM+plans"))
    assert ok.status_code == 200 and "approach recycle-bin" in ok.text
    for hostile in ("DROP TABLE plans", "UPDATE plans SET goal = 'x'", "PRAGMA query_only = OFF",
                    "SELECT 1; DELETE FROM plans"):  # fmt: skip
        refused = asyncio.run(get(f"/-/ontogeny/sql?sql={hostile}"))
        assert refused.status_code == 400, hostile
        assert 'id="sql-error">error: user SQL' in refused.text, hostile
    assert asyncio.run(get("/kb/v_plan_trace.json")).status_code == 200
    assert asyncio.run(get("/kb.json?sql=SELECT+1")).status_code == 403
    assert path.read_bytes() == before


@needs_datasette
def test_an_error_page_prints_no_traceback(tmp_path: Path, capfd: pytest.CaptureFixture[str]):
    from ontogeny.serve import build as build_app

    build(f"sqlite:///{tmp_path / 'kb.db'}")
    ds = build_app(f"sqlite:///{tmp_path / 'kb.db'}")
    capfd.readouterr()
    assert asyncio.run(ds.client.get("/kb/no_such_table")).status_code == 404
    out, err = capfd.readouterr()
    assert "Traceback" not in out + err


@needs_datasette
def test_the_pictures_are_drawn_before_they_are_asked_for_and_once(tmp_path: Path):
    import os
    import time

    from ontogeny.serve import build as build_app
    from ontogeny.serve import plugin

    path = tmp_path / "kb.db"
    ids = build(f"sqlite:///{path}")
    build_app(f"sqlite:///{path}")
    painter = plugin.SITE["site"].painter
    try:
        deadline = time.monotonic() + 60
        while painter.drawn < 3 and time.monotonic() < deadline:  # nobody has asked yet
            time.sleep(0.05)
        assert painter.drawn == 3
        for kind in ("plan", "concept", "action"):
            future = painter.request(kind, ids[kind])
            assert future.done() and future.result().startswith(b"\x89PNG")
        assert painter.drawn == 3  # answered from what was drawn, not drawn again
        stamp = path.stat().st_mtime
        os.utime(path, (stamp + 5, stamp + 5))  # the file changed: its pictures are stale
        first, second = painter.request("plan", ids["plan"]), painter.request("plan", ids["plan"])
        assert first is second
        assert first.result(timeout=60).startswith(b"\x89PNG")
        assert painter.drawn == 4
        with pytest.raises(UnknownNameError, match="no plan 999"):
            painter.request("plan", 999).result(timeout=60)
    finally:
        plugin.SITE.pop("site").close()
