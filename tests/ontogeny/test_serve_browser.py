"""``ontogeny serve`` in a real browser: headless Chromium opens a plan's page, runs a query, and a
writing query is refused with the guard's message, nothing written."""

from __future__ import annotations

import hashlib
import importlib.util
import os
from pathlib import Path

import pytest

from kb.store import KnowledgeBase
from ontogeny.serve.browser import CHROMIUM, INSTALL_HINT, chromium, serving
from tests.ontogeny.serve_kb import build

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        not CHROMIUM.exists() or importlib.util.find_spec("playwright") is None,
        reason=f"the browser test {INSTALL_HINT}",
    ),
    pytest.mark.skipif(
        importlib.util.find_spec("datasette") is None, reason="pip install datasette"
    ),
]


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_a_plan_page_a_query_and_a_refused_write_in_chromium(tmp_path: Path):
    path = tmp_path / "kb.db"
    url = f"sqlite:///{path}"
    ids = build(url)
    before = digest(path)
    shots = Path(os.environ.get("ONTOGENY_SERVE_SCREENSHOTS", tmp_path))
    with serving(url) as base, chromium() as browser:
        page = browser.new_page(viewport={"width": 1280, "height": 900})

        # the plan's page: the tree, its picture drawn, the links to what it names
        page.goto(f"{base}/-/ontogeny/plan/{ids['plan']}")
        tree = page.locator("ul.trace-tree")
        assert tree.locator("li.step").count() == 6
        assert tree.locator("li.step-goal > ul > li").count() == 3  # bind, decide, outcome
        assert "dist(tau) down" in tree.locator("li.step-action").inner_text()
        picture = page.locator("#plan-picture")
        picture.wait_for()
        page.wait_for_function("document.getElementById('plan-picture').complete")
        assert page.evaluate("document.getElementById('plan-picture').naturalWidth") > 500
        assert page.locator("a.tracker").get_attribute("href") == "/kb/v_trackers?tracker=7"
        page.screenshot(path=str(shots / "serve-plan.png"), full_page=True)

        # follow the concept it names: the prototype's picture is there
        page.locator("a.concept").click()
        page.wait_for_url(f"**/concept/{ids['concept']}")
        page.wait_for_function("document.getElementById('concept-picture').complete")
        assert page.evaluate("document.getElementById('concept-picture').naturalWidth") > 100

        # a query from the SQL box
        page.fill("#sql-editor", "SELECT plan_id, kind FROM v_plan_trace ORDER BY path")
        page.click("input[type=submit]")
        page.wait_for_selector("#sql-result")
        cells = page.locator("#sql-result tbody tr td:nth-child(2)").all_inner_texts()
        assert cells == ["goal", "bind", "decide", "action", "check", "outcome"]

        # a writing query: refused with the guard's message, nothing written
        page.fill("#sql-editor", "DELETE FROM plans")
        page.click("input[type=submit]")
        error = page.locator("#sql-error").inner_text()
        assert error.startswith("error: user SQL is read-only, and this statement writes")
        page.fill("#sql-editor", "ATTACH DATABASE 'x.db' AS x")
        page.click("input[type=submit]")
        assert (
            "ATTACH (or VACUUM INTO) of 'x.db' is refused"
            in page.locator("#sql-error").inner_text()
        )
        page.screenshot(path=str(shots / "serve-sql-refused.png"))

        # datasette's own SQL is off (a read refused too): every statement goes through the guard
        response = page.goto(f"{base}/kb?sql=SELECT+1")
        assert response is not None and response.status == 403
        response = page.goto(f"{base}/kb?sql=DELETE+FROM+plans")
        assert response is not None and response.status == 400
    assert digest(path) == before
    assert not (tmp_path / "x.db").exists()
    with KnowledgeBase.open(url, create=False) as kb:
        assert len(kb.plans()) == 1
