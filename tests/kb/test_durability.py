"""Nothing lost: a writer killed mid-run leaves every committed batch; readers never block it."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from kb.store import KnowledgeBase

WRITER = Path(__file__).with_name("kb_writer.py")
TICKS, TRACKERS = 50, 5
ROWS_PER_BATCH = TICKS * (2 + 2 * TRACKERS)
PATIENCE_S = 120.0  # a liveness bound for a loaded machine, not a timing assertion


class Writer:
    """The writer subprocess, and the batch numbers it has reported committed."""

    def __init__(self, db: Path) -> None:
        root = Path(__file__).resolve().parents[2]
        env = {**os.environ, "PYTHONPATH": str(root)}
        self.process = subprocess.Popen(
            [sys.executable, str(WRITER), f"sqlite:///{db}", str(TICKS), str(TRACKERS)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        self.committed: list[int] = []

    def wait_for(self, batches: int) -> None:
        """Read reports until ``batches`` batches are committed (in all)."""
        deadline = time.monotonic() + PATIENCE_S
        assert self.process.stdout is not None
        while len(self.committed) < batches:
            line = self.process.stdout.readline()
            if not line:
                raise AssertionError(f"the writer stopped: {self.process.stderr.read()}")  # type: ignore[union-attr]
            self.committed.append(int(line))
            assert time.monotonic() < deadline, "the writer made no progress"

    def kill(self) -> None:
        self.process.send_signal(signal.SIGKILL)
        self.process.wait()
        # reports printed before the kill but not read yet are commits too
        assert self.process.stdout is not None
        self.committed += [int(line) for line in self.process.stdout.read().split()]


def _batch_counts(db: Path) -> dict[int, int]:
    """Percept rows per batch, from the stored times (tick i is at t = i / 10)."""
    with KnowledgeBase.open(f"sqlite:///{db}", create=False) as kb:
        _, rows = kb.query(
            "SELECT CAST(ROUND(t * 10) AS INTEGER) / :ticks + 1 AS batch, COUNT(*) "
            "FROM percepts GROUP BY batch",
            {"ticks": TICKS},
        )
    return dict(rows)


def test_sigkill_mid_run_loses_no_committed_batch(tmp_path: Path) -> None:
    db = tmp_path / "kb.db"
    writer = Writer(db)
    try:
        writer.wait_for(6)
    finally:
        writer.kill()
    assert writer.process.returncode == -signal.SIGKILL
    with sqlite3.connect(db) as conn:
        assert conn.execute("PRAGMA integrity_check").fetchall() == [("ok",)]
        assert conn.execute("PRAGMA foreign_key_check").fetchall() == []
    counts = _batch_counts(db)
    assert writer.committed == list(range(1, len(writer.committed) + 1))
    for batch in writer.committed:
        assert counts.get(batch) == ROWS_PER_BATCH, f"batch {batch} is missing or partial"
    # the batch in flight at the kill is there whole or not at all
    assert set(counts.values()) == {ROWS_PER_BATCH}
    assert max(counts) <= len(writer.committed) + 1


def test_a_reader_sees_whole_batches_and_does_not_block_the_writer(tmp_path: Path) -> None:
    db = tmp_path / "kb.db"
    writer = Writer(db)
    try:
        writer.wait_for(2)
        with KnowledgeBase.open(f"sqlite:///{db}", create=False) as kb:
            for _ in range(20):
                ((count,),) = kb.query("SELECT COUNT(*) FROM percepts")[1]
                assert count % ROWS_PER_BATCH == 0, f"a reader saw part of a batch: {count} rows"
        reader = sqlite3.connect(f"file:{db}?mode=ro", uri=True, isolation_level=None)
        reader.execute("BEGIN")
        held = reader.execute("SELECT COUNT(*) FROM percepts").fetchone()[0]
        # Reports may lag in the pipe: count from the batches the snapshot holds, not those read.
        writer.wait_for(held // ROWS_PER_BATCH + 3)  # the writer goes on under the snapshot
        assert reader.execute("SELECT COUNT(*) FROM percepts").fetchone()[0] == held
        reader.execute("COMMIT")
        assert reader.execute("SELECT COUNT(*) FROM percepts").fetchone()[0] > held
        reader.close()
    finally:
        writer.kill()


@pytest.mark.parametrize("batches", [3])
def test_the_writer_finishes_cleanly(tmp_path: Path, batches: int) -> None:
    db = tmp_path / "kb.db"
    root = Path(__file__).resolve().parents[2]
    done = subprocess.run(
        [sys.executable, str(WRITER), f"sqlite:///{db}", str(TICKS), str(TRACKERS), str(batches)],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(root)},
        check=True,
    )
    assert done.stdout.split() == [str(b) for b in range(1, batches + 1)]
    assert _batch_counts(db) == dict.fromkeys(range(1, batches + 1), ROWS_PER_BATCH)
