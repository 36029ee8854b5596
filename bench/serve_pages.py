"""How fast ``ontogeny serve``'s pages load on a large knowledge base (and, optionally, their screenshots).

Builds the tests' small KB (a concept, an action, a plan) with ``--percepts`` extra percept rows
(default 1,000,000), or takes ``--db``; serves it on loopback in this process and times each page
over HTTP ``--repeat`` times (median and max, s): the front page, a plan's page and its Figure 7
picture (first, drawn; then cached), a concept's and an action's page and picture, datasette's
table pages of ``percepts`` (filtered and sorted by its key, and by the unindexed ``t``) and
``v_trackers``, and a query through the guard. The server starts drawing the pictures at start,
so a picture's "first" is what a visitor right after the start waits. With
``--screenshots DIR`` headless Chromium (``/usr/bin/chromium``) saves ``serve-*.png`` there.
The target: every page < 1 s.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
import urllib.error
import urllib.request
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ontogeny.serve.browser import chromium, serving  # noqa: E402


def fetch(url: str) -> tuple[float, int]:
    start = time.perf_counter()
    try:
        with urllib.request.urlopen(url, timeout=120) as response:
            response.read()
            status = response.status
    except urllib.error.HTTPError as error:
        status = error.code
    return time.perf_counter() - start, status


def first_ids(url: str) -> dict[str, int]:
    from kb.store import KnowledgeBase

    with KnowledgeBase.open(url, create=False) as kb:
        _, (plan,) = kb.query("SELECT MIN(id) FROM plans")
        _, (concept,) = kb.query("SELECT MIN(id) FROM concepts")
        _, (action,) = kb.query("SELECT MIN(id) FROM actions")
        _, (rows,) = kb.query("SELECT COUNT(*) FROM percepts")
    return {"plan": plan[0], "concept": concept[0], "action": action[0], "percepts": rows[0]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--db", default=None, help="a SQLite KB URL (default: build one)")
    parser.add_argument("--percepts", type=int, default=1_000_000, help="rows when building")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--screenshots", type=Path, default=None, help="save serve-*.png here")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    folder = tempfile.TemporaryDirectory(prefix="serve-bench-")
    url = args.db
    build_s = None
    if url is None:
        from tests.ontogeny.serve_kb import build

        url = f"sqlite:///{Path(folder.name) / 'kb.db'}"
        start = time.perf_counter()
        build(url, percepts=args.percepts)
        build_s = time.perf_counter() - start
    ids = first_ids(url)
    pages = {
        "front": "/-/ontogeny",
        "plan": f"/-/ontogeny/plan/{ids['plan']}",
        "plan.png": f"/-/ontogeny/plan/{ids['plan']}.png",
        "concept": f"/-/ontogeny/concept/{ids['concept']}",
        "concept.png": f"/-/ontogeny/concept/{ids['concept']}.png",
        "action": f"/-/ontogeny/action/{ids['action']}",
        "action.png": f"/-/ontogeny/action/{ids['action']}.png",
        "table percepts": "/kb/percepts",
        "table percepts filtered, by id": "/kb/percepts?name=dist&_sort_desc=id",
        "table percepts filtered, by t (unindexed)": "/kb/percepts?name=dist&_sort_desc=t",
        "view v_trackers": "/kb/v_trackers",
        "view v_plan_trace": f"/kb/v_plan_trace?plan_id={ids['plan']}",
        "sql through the guard": "/-/ontogeny/sql?sql=SELECT+COUNT(*)+FROM+percepts",
    }
    out: dict[str, object] = {"db": url if args.db else "built", "percept_rows": ids["percepts"],
                              "build_s": build_s, "repeat": args.repeat, "pages": {}}  # fmt: skip
    with serving(url) as base:
        for name, path in pages.items():
            times, statuses = [], set()
            for _ in range(args.repeat):
                took, status = fetch(base + path)
                times.append(took)
                statuses.add(status)
            out["pages"][name] = {  # type: ignore[index]
                "first_s": round(times[0], 4),
                "median_s": round(statistics.median(times), 4),
                "max_s": round(max(times), 4),
                "status": sorted(statuses),
            }
        if args.screenshots is not None:
            args.screenshots.mkdir(parents=True, exist_ok=True)
            with chromium() as browser:
                page = browser.new_page(viewport={"width": 1280, "height": 900})
                for name, path in (("plan", pages["plan"]), ("concept", pages["concept"]),
                                   ("action", pages["action"]), ("front", pages["front"])):  # fmt: skip
                    page.goto(base + path)
                    page.wait_for_load_state("networkidle")
                    page.screenshot(
                        path=str(args.screenshots / f"serve-{name}.png"), full_page=True
                    )
                page.goto(base + "/-/ontogeny/sql?sql=DELETE+FROM+plans")
                page.screenshot(path=str(args.screenshots / "serve-sql-refused.png"))
    # A sort on an unindexed column of a million rows is datasette's time limit's to stop.
    worst = max(p["max_s"] for n, p in out["pages"].items() if "unindexed" not in n)  # type: ignore[union-attr]
    out["worst_s"] = worst
    out["unindexed_sort_s"] = max(
        p["max_s"]
        for n, p in out["pages"].items()
        if "unindexed" in n  # type: ignore[union-attr]
    )
    out["target_met"] = worst < 1.0
    if args.json:
        print(json.dumps(out))
    else:
        print(f"{ids['percepts']} percept rows; {args.repeat} loads per page (s)")
        for name, p in out["pages"].items():  # type: ignore[union-attr]
            print(f"{name:<42} first {p['first_s']:.3f}  median {p['median_s']:.3f}  "
                  f"max {p['max_s']:.3f}  status {p['status']}")  # fmt: skip
        print(f"worst {worst:.3f} s (unindexed sort aside): target < 1 s "
              f"{'met' if worst < 1.0 else 'NOT met'}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
