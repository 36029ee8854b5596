"""A writer for the durability tests: records a synthetic run batch after batch, forever.

``python tests/kb/kb_writer.py URL TICKS_PER_BATCH TRACKERS [MAX_BATCHES]`` prints each committed
batch's number on its own line, flushed, after the commit returns; the tests kill it with SIGKILL.
Tick i is at t = i / 10; each tick has rho's loc and head and each tracker's angle and dist, so a
batch holds TICKS_PER_BATCH * (2 + 2 * TRACKERS) percept rows.
"""

from __future__ import annotations

import sys

from kb.ontology import Percept, Run, Tracker
from kb.store import KnowledgeBase


def main(argv: list[str]) -> int:
    url, every, n_trackers = argv[0], int(argv[1]), int(argv[2])
    max_batches = int(argv[3]) if len(argv) > 3 else 10**9
    with KnowledgeBase.open(url) as kb:
        run = kb.begin_run(Run("kb-writer", seed=0))
        trackers = [Tracker(k, 0.0) for k in range(1, n_trackers + 1)]
        writer = kb.writer(run, every=every)
        tick = 0
        while writer.batches < max_batches:
            t = tick / 10
            percepts = [Percept(None, t, "loc", (t, -t)), Percept(None, t, "head", 0.5)]
            for tracker in trackers:
                percepts.append(Percept(tracker.id, t, "angle", 90.0))
                percepts.append(Percept(tracker.id, t, "dist", float(tick)))
            batch = writer.add(t, trackers=trackers, percepts=percepts)
            if batch is not None:
                print(batch, flush=True)
            tick += 1
        writer.close(end_run=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
