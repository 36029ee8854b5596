"""Benchmark of the knowledge base: bulk percept assertion into SQLite, and one tracker's series fetch.

A synthetic run like the perceiver's: per tick (10 Hz) rho's loc and head, and supp, angle and dist
of each live tracker (``--alive`` at a time, each living ``--life`` ticks).

1. Bulk: the run is asserted in batches of ``--batch-ticks`` ticks (``record_batch``, one
   transaction each) into a fresh SQLite file until it holds ``--rows`` percept rows
   (``percept_rows_per_s``; ``percept_rows_per_cpu_s`` counts this process's CPU time only, steadier
   on a shared machine).
2. Series: one tracker's dist series is fetched from that knowledge base ``--repeats`` times
   (``series_fetch_ms``, the median), and rho's loc series once.
3. Loop: ``--writer-rows`` rows go tick by tick through a ``RunWriter`` with its default batch
   (``writer_rows_per_s``), as ``ontogeny learn`` records.

    python bench/bench_kb.py            # figures as text
    python bench/bench_kb.py --json     # one JSON object: percept_rows_per_s, series_fetch_ms, ...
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
from collections.abc import Iterator
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from kb.ontology import EndReason, Percept, Run, Tracker  # noqa: E402
from kb.store import KnowledgeBase  # noqa: E402


def _ticks(
    rows: int, alive: int, life: int
) -> Iterator[tuple[float, list[Tracker], list[Percept]]]:
    """Yield (t, trackers alive or ending now, percepts) per tick until ``rows`` percepts are made."""
    made, tick = 0, 0
    stagger = max(1, life // alive)
    while made < rows:
        t = tick / 10
        trackers = []
        percepts = [
            Percept(None, t, "loc", (1.0 + 1e-3 * tick, 2.0)),
            Percept(None, t, "head", 0.25),
        ]
        for k in range(max(1, (tick - life) // stagger + 2), tick // stagger + 2):
            start = (k - 1) * stagger
            ending = tick == start + life - 1
            trackers.append(
                Tracker(
                    k, start / 10, t if ending else None, EndReason.NO_SUCCESSOR if ending else None
                )
            )
            percepts.append(Percept(k, t, "supp", (40 + k % 50, 41 + k % 50, 42 + k % 50)))
            percepts.append(Percept(k, t, "angle", 60.0 + (tick - start) * 0.1))
            percepts.append(Percept(k, t, "dist", 2.0 - (tick - start) * 1e-3))
        made += len(percepts)
        tick += 1
        yield t, trackers, percepts


def _batches(
    rows: int, batch_ticks: int, alive: int, life: int
) -> Iterator[tuple[list[Tracker], list[Percept]]]:
    """The same run in batches of ``batch_ticks`` ticks: (latest tracker states, percepts)."""
    trackers: dict[int, Tracker] = {}
    percepts: list[Percept] = []
    for i, (_, alive_now, tick_percepts) in enumerate(_ticks(rows, alive, life), start=1):
        trackers.update((tr.id, tr) for tr in alive_now)
        percepts += tick_percepts
        if i % batch_ticks == 0:
            yield list(trackers.values()), percepts
            trackers, percepts = {}, []
    if percepts:
        yield list(trackers.values()), percepts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--rows", type=int, default=1_000_000)
    parser.add_argument("--batch-ticks", type=int, default=1000, help="ticks per bulk batch")
    parser.add_argument("--writer-rows", type=int, default=300_000)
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
        kb = KnowledgeBase.open(args.url or f"sqlite:///{Path(folder) / 'bulk.db'}")
        backend = kb.engine.dialect.name
        run = kb.begin_run(Run("bench-bulk", seed=0))
        wall = cpu = 0.0
        rows = batches = 0
        for trackers, percepts in _batches(args.rows, args.batch_ticks, args.alive, args.life):
            w0, c0 = time.perf_counter(), time.process_time()
            rows += kb.record_batch(run, trackers=trackers, percepts=percepts)
            wall += time.perf_counter() - w0
            cpu += time.process_time() - c0
            batches += 1

        known = kb.trackers(run)
        tracker = known[len(known) // 2].id
        times = []
        for _ in range(args.repeats):
            w0 = time.perf_counter()
            series = kb.percept_series(run, tracker, "dist")
            times.append(time.perf_counter() - w0)
        w0 = time.perf_counter()
        rho = kb.percept_series(run, None, "loc")
        rho_ms = (time.perf_counter() - w0) * 1e3
        size = sum(p.stat().st_size for p in Path(folder).iterdir())

        loop_run = kb.begin_run(Run("bench-loop", seed=0)) if args.url else None
        if not args.url:
            kb.close()
            kb = KnowledgeBase.open(f"sqlite:///{Path(folder) / 'loop.db'}")
            loop_run = kb.begin_run(Run("bench-loop", seed=0))
        ticks = list(_ticks(args.writer_rows, args.alive, args.life))
        w0 = time.perf_counter()
        with kb.writer(loop_run) as writer:
            for t, trackers, percepts in ticks:
                writer.add(t, trackers=trackers, percepts=percepts)
        loop_wall = time.perf_counter() - w0
        kb.close()

    figures = {
        "backend": backend,
        "percept_rows_per_s": round(rows / wall),
        "percept_rows_per_cpu_s": round(rows / cpu),
        "rows": rows,
        "rows_per_batch": round(rows / batches),
        "series_fetch_ms": round(statistics.median(times) * 1e3, 3),
        "series_rows": len(series),
        "rho_loc_fetch_ms": round(rho_ms, 1),
        "rho_loc_rows": len(rho),
        "db_bytes": None if args.url else size,
        "writer_rows_per_s": round(writer.rows / loop_wall),
        "writer_rows_per_batch": round(writer.rows / max(1, writer.batches)),
    }
    if args.json:
        print(json.dumps(figures))
    else:
        print(
            f"bulk assertion: {figures['percept_rows_per_s']:,} percept rows/s "
            f"({figures['percept_rows_per_cpu_s']:,} per CPU second), {rows:,} rows in {batches} "
            f"transactions of ~{figures['rows_per_batch']:,} rows"
        )
        print(
            f"series fetch: {figures['series_fetch_ms']} ms median for one tracker's dist "
            f"({len(series)} rows of {rows:,}); rho's loc ({len(rho):,} rows): {rho_ms:.1f} ms"
        )
        print(
            f"RunWriter (default batch, ~{figures['writer_rows_per_batch']:,} rows): "
            f"{figures['writer_rows_per_s']:,} rows/s, buffering included"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
