"""``ontogeny learn``: a run's perception stream lands in the knowledge base, and survives a kill."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from kb.errors import KnowledgeBaseError
from kb.store import KnowledgeBase
from ontogeny.cli import main
from ontogeny.experience import Experience
from ontogeny.learning import learn_run


def test_a_learned_run_holds_what_perception_saw(tmp_path: Path):
    url = f"sqlite:///{tmp_path / 'kb.db'}"
    reference = Experience.in_world("recycle-bin", seed=3)
    seen = {}
    for _frame, percepts, _truth in reference.run(14.0):
        for tracker in percepts.trackers:
            seen.setdefault(tracker.id, percepts.of(tracker.id).get("dist"))
    assert seen, "the recycle bin placed at t = 10 s is tracked"

    with KnowledgeBase.open(url) as kb:
        summary = learn_run(kb, Experience.in_world("recycle-bin", seed=3), 14.0, every=7)
        stored = kb.trackers(summary["run"])
        assert {t.id for t in stored} == set(seen)
        assert all(t.end_reason is not None for t in stored), (
            "every tracker ends, at the latest with the run"
        )
        first = min(seen)
        series = kb.percept_series(summary["run"], first, "dist")
        assert series.values[0] == pytest.approx(seen[first])
        assert kb.place("center").x == pytest.approx(summary["center"][0])
    assert summary["ticks"] == 141


def test_a_learned_run_holds_every_ticks_motor_command_without_its_scans(tmp_path: Path):
    url = f"sqlite:///{tmp_path / 'kb.db'}"
    experience = Experience.in_world("recycle-bin", seed=4)
    commands = [(f.t, f.command.drive, f.command.turn) for f, _p, _t in experience.run(5.0)]
    with KnowledgeBase.open(url) as kb:
        summary = learn_run(kb, Experience.in_world("recycle-bin", seed=4), 5.0)
        frames = kb.frames(summary["run"])
    assert [(f.t, f.drive, f.turn) for f in frames] == commands
    assert len({(d, w) for _t, d, w in commands}) > 1, "babbling changed the command"
    assert all(f.ranges == b"" for f in frames), "scans are stored only with --frames"


def test_learn_prints_a_summary_and_refuses_bad_input(tmp_path: Path, capsys):
    url = f"sqlite:///{tmp_path / 'kb.db'}"
    assert main(["learn", "--scenario", "empty-room", "--seconds", "2", "--db", url]) == 0
    assert "run 1: 21 ticks of empty-room" in capsys.readouterr().out
    assert main(["learn", "--scenario", "no-such-room", "--db", url]) == 2
    assert "no-such-room: no such scenario" in capsys.readouterr().err
    assert main(["learn", "--seconds", "0", "--db", url]) == 2
    message = "error: --seconds must be a positive number of seconds up to 1e+06, actual value: 0"
    assert capsys.readouterr().err.strip() == message
    for bad in (["--seconds", "nan"], ["--seed", "-1"], ["--every", "0"]):
        assert main(["learn", *bad, "--db", url]) == 2
        assert capsys.readouterr().err.startswith(f"error: {bad[0]} must be")
    with KnowledgeBase.open(url, create=False) as kb:
        assert len(kb.runs()) == 1, "bad options are refused before a run is begun"


@pytest.mark.slow
def test_a_run_killed_mid_way_keeps_every_committed_batch(tmp_path: Path):
    db = tmp_path / "kb.db"
    url = f"sqlite:///{db}"
    every = 10
    writer = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ontogeny",
            "learn",
            "--seconds",
            "3000",
            "--every",
            str(every),
            "--db",
            url,
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "COLUMNS": "80"},
    )
    try:
        deadline = time.monotonic() + 120
        committed = 0
        while committed < 5 * every and time.monotonic() < deadline:
            time.sleep(0.5)
            try:
                with KnowledgeBase.open(url, create=False) as reader:  # reads while it writes
                    committed = reader.query(
                        "SELECT count(*) FROM percepts WHERE tracker_id IS NULL AND name = 'head'"
                    )[1][0][0]
            except KnowledgeBaseError:  # not there yet, or its schema is being created
                continue
        assert committed >= 5 * every, "the writer committed batches while the reader read"
        os.kill(writer.pid, signal.SIGKILL)
    finally:
        writer.kill()
        writer.wait()

    with KnowledgeBase.open(url, create=False) as kb:
        assert kb.query("PRAGMA integrity_check")[1] == [("ok",)]
        heads = kb.query(
            "SELECT count(*) FROM percepts WHERE tracker_id IS NULL AND name = 'head'"
        )[1][0][0]
        ticks = kb.query("SELECT count(DISTINCT t) FROM percepts WHERE tracker_id IS NULL")[1][0][0]
    # One head percept of the robot per tick, committed in whole batches of `every` ticks.
    assert heads >= committed and heads == ticks and heads % every == 0
