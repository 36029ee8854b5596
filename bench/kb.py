"""Benchmark of the knowledge base: bulk percept assertion into SQLite, and one tracker's series fetch.

A synthetic run like the perceiver's: per tick (10 Hz) rho's loc and head, and supp, angle and dist
of each live tracker (``--alive`` at a time, each living ``--life`` ticks). It is recorded in batches
of ``--batch-ticks`` ticks (one transaction each) into a fresh SQLite file until it holds ``--rows``
percept rows; then one tracker's dist series is fetched ``--repeats`` times (the median is reported).

    python bench/kb.py            # figures as text
    python bench/kb.py --json     # one JSON object: percept_rows_per_s, series_fetch_ms, ...
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from kb.ontology import EndReason, Percept, Run, Tracker  # noqa: E402
from kb.store import KnowledgeBase  # noqa: E402


def _batches(rows: int, batch_ticks: int, alive: int, life: int):
    """Yield (trackers, percepts) per batch until ``rows`` percept rows are made."""
    made, tick = 0, 0
    stagger = max(1, life // alive)
    while made < rows:
        trackers: dict[int, Tracker] = {}
        percepts: list[Percept] = []
        for _ in range(batch_ticks):
            t = tick / 10
            percepts.append(Percept(None, t, "loc", (1.0 + 1e-3 * tick, 2.0)))
            percepts.append(Percept(None, t, "head", 0.25))
            first = max(1, (tick - life) // stagger + 2)
            for k in range(first, tick // stagger + 2):
                start = (k - 1) * stagger
                if tick == start + life - 1:
                    trackers[k] = Tracker(k, start / 10, t, EndReason.NO_SUCCESSOR)
                else:
                    trackers.setdefault(k, Tracker(k, start / 10))
                percepts.append(Percept(k, t, "supp", (40 + k % 50, 41 + k % 50, 42 + k % 50)))
                percepts.append(Percept(k, t, "angle", 60.0 + (tick - start) * 0.1))
                percepts.append(Percept(k, t, "dist", 2.0 - (tick - start) * 1e-3))
            tick += 1
        made += len(percepts)
        yield list(trackers.values()), percepts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--rows", type=int, default=1_000_000)
    parser.add_argument("--batch-ticks", type=int, default=100)
    parser.add_argument("--alive", type=int, default=5)
    parser.add_argument("--life", type=int, default=600)
    parser.add_argument("--repeats", type=int, default=51)
    parser.add_argument(
        "--url", help="an empty database to use instead of a fresh SQLite file (e.g. PostgreSQL)"
    )
    args = parser.parse_args(argv)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {0})

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "bench.db"
        kb = KnowledgeBase.open(args.url or f"sqlite:///{path}")
        run = kb.begin_run(Run("bench", seed=0))
        wall = cpu = 0.0
        rows = batches = 0
        for trackers, percepts in _batches(args.rows, args.batch_ticks, args.alive, args.life):
            w0, c0 = time.perf_counter(), time.process_time()
            rows += kb.record_batch(run, trackers=trackers, percepts=percepts)
            wall += time.perf_counter() - w0
            cpu += time.process_time() - c0
            batches += 1

        tracker = kb.trackers(run)[len(kb.trackers(run)) // 2].id
        times = []
        for _ in range(args.repeats):
            w0 = time.perf_counter()
            series = kb.percept_series(run, tracker, "dist")
            times.append(time.perf_counter() - w0)
        w0 = time.perf_counter()
        rho = kb.percept_series(run, None, "loc")
        rho_ms = (time.perf_counter() - w0) * 1e3
        size = sum(p.stat().st_size for p in Path(folder).iterdir())
        kb.close()

    figures = {
        "percept_rows_per_s": round(rows / wall),
        "percept_rows_per_cpu_s": round(rows / cpu),
        "rows": rows,
        "batches": batches,
        "rows_per_batch": round(rows / batches),
        "series_fetch_ms": round(statistics.median(times) * 1e3, 3),
        "series_rows": len(series),
        "rho_loc_fetch_ms": round(rho_ms, 1),
        "rho_loc_rows": len(rho),
        "db_bytes": size if not args.url else None,
        "backend": kb.engine.dialect.name,
    }
    if args.json:
        print(json.dumps(figures))
    else:
        print(
            f"bulk assertion: {figures['percept_rows_per_s']:,} percept rows/s "
            f"({figures['percept_rows_per_cpu_s']:,} per CPU second), {rows:,} rows in {batches} "
            f"batches of ~{figures['rows_per_batch']} rows (one transaction each)"
        )
        print(f"series fetch: {figures['series_fetch_ms']} ms median for one tracker's dist "
              f"({len(series)} rows of {rows:,}); rho's loc ({len(rho):,} rows): {rho_ms:.1f} ms")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
