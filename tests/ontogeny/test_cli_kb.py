"""``ontogeny sql`` and ``ontogeny kb info`` on a small knowledge base."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest
from sqlalchemy import create_engine, text

from kb.ontology import Percept, Run, Tracker
from kb.schema import SCHEMA_VERSION
from kb.store import KnowledgeBase
from ontogeny.cli import main


@pytest.fixture
def db(tmp_path: Path) -> str:
    url = f"sqlite:///{tmp_path / 'kb.db'}"
    with KnowledgeBase.open(url) as kb:
        run = kb.begin_run(Run("recycle-bin", seed=1))
        kb.record_batch(
            run,
            trackers=[Tracker(1, 0.0), Tracker(2, 0.1)],
            percepts=[Percept(1, 0.0, "dist", 1.5), Percept(1, 0.1, "dist", 1.25),
                      Percept(2, 0.1, "dist", 3.0), Percept(None, 0.1, "loc", (1.0, 2.0))],
        )  # fmt: skip
    return url


SERIES = "SELECT t, value FROM v_percepts WHERE tracker = 1 AND name = 'dist' ORDER BY t"


def test_sql_prints_square_brackets_as_text(db: str, capsys: pytest.CaptureFixture[str]) -> None:
    """A cell such as the push's description, ``dir[head(rho)]``, is text, not rich markup."""
    assert main(["sql", "SELECT 'loc(tau) dir[head(rho)]' AS d, '[bold]x' AS e", "--db", db]) == 0
    out = capsys.readouterr().out
    assert "dir[head(rho)]" in out and "[bold]x" in out


def test_sql_prints_a_table(db: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sql", SERIES, "--db", db]) == 0
    out = capsys.readouterr().out
    assert "1.25" in out and "1.5" in out and "2 rows" in out


def test_sql_json_and_csv(db: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sql", SERIES, "--db", db, "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == [
        {"t": 0.0, "value": 1.5},
        {"t": 0.1, "value": 1.25},
    ]
    assert (
        main(
            [
                "sql",
                "SELECT tracker, subject, x, y FROM v_percepts WHERE name = 'loc'",
                "--db",
                db,
                "--csv",
            ]
        )
        == 0
    )
    assert list(csv.reader(io.StringIO(capsys.readouterr().out))) == [
        ["tracker", "subject", "x", "y"],
        ["", "rho", "1.0", "2.0"],
    ]


@pytest.mark.parametrize(
    ("statement", "message"),
    [
        (
            "DELETE FROM percepts",
            "error: user SQL is read-only, and this statement writes: attempt to write a readonly database\n",
        ),
        ("SELEC 1", 'error: invalid SQL: near "SELEC": syntax error\n'),
        (
            "COMMIT; DELETE FROM percepts",
            "error: user SQL must be one statement, actual value: 2 statements\n",
        ),
        (
            "PRAGMA query_only = OFF",
            "error: user SQL is read-only, and this statement would change the connection: "
            "PRAGMA query_only = OFF is refused\n",
        ),
    ],
)
def test_bad_sql_is_one_line_and_exit_2(
    db: str, capsys: pytest.CaptureFixture[str], statement: str, message: str
) -> None:
    assert main(["sql", statement, "--db", db]) == 2
    captured = capsys.readouterr()
    assert captured.err == message
    with KnowledgeBase.open(db) as kb:
        assert kb.counts()["percepts"] == 4


def test_kb_info_counts_tables(db: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["kb", "info", "--db", db, "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["schema_version"] == SCHEMA_VERSION
    assert (info["counts"]["runs"], info["counts"]["trackers"], info["counts"]["percepts"]) == (
        1,
        2,
        4,
    )
    assert main(["kb", "info", "--db", db]) == 0
    out = capsys.readouterr().out
    assert f"schema version {SCHEMA_VERSION}" in out and "percepts" in out


def test_missing_or_foreign_version_kb_is_exit_2(
    db: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = tmp_path / "none.db"
    assert main(["kb", "info", "--db", f"sqlite:///{missing}"]) == 2
    assert (
        capsys.readouterr().err
        == f"error: no knowledge base at {missing} (the file does not exist)\n"
    )
    assert not missing.exists()
    assert main(["kb", "info", "--db", f"sqlite:///{tmp_path}"]) == 2
    assert (
        capsys.readouterr().err
        == f"error: no knowledge base at {tmp_path} (it is a directory, not a file)\n"
    )
    engine = create_engine(db)
    with engine.begin() as conn:
        conn.execute(text("UPDATE meta SET value = '0' WHERE key = 'schema_version'"))
    engine.dispose()
    assert main(["sql", "SELECT 1", "--db", db]) == 2
    err = capsys.readouterr().err
    assert (
        err.count("\n") == 1
        and f"schema version 0, this program reads version {SCHEMA_VERSION}" in err
    )
