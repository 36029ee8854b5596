"""User SQL cannot write: one statement only, a read-only session, and no side doors on SQLite."""

from __future__ import annotations

import sqlite3
from collections.abc import Iterator
from pathlib import Path

import pytest

from kb.errors import KnowledgeBaseError, ReadOnlyError
from kb.ontology import Percept, Run, Tracker
from kb.store import KnowledgeBase, _statement_count
from kb.store import guard as kb_store  # the guard room holds _statement_count

SEVERAL = (
    "COMMIT; DELETE FROM runs",
    "SELECT 1; DELETE FROM runs",
    "ROLLBACK; DROP TABLE percepts;",
    "SELECT ';' AS a; DELETE FROM runs -- and a comment",
)


def _filled(kb: KnowledgeBase) -> int:
    run = kb.begin_run(Run("a"))
    kb.record_batch(run, trackers=[Tracker(1, 0.0)], percepts=[Percept(1, 0.0, "dist", 1.0)])
    return run


@pytest.mark.parametrize("sql", SEVERAL)
def test_several_statements_are_refused(kb: KnowledgeBase, sql: str) -> None:
    _filled(kb)
    before = kb.counts()
    with pytest.raises(KnowledgeBaseError) as error:
        kb.query(sql)
    assert str(error.value) == "user SQL must be one statement, actual value: 2 statements"
    assert kb.counts() == before


@pytest.mark.parametrize("sql", ["COMMIT; DELETE FROM runs", "SELECT :a; DELETE FROM runs"])
def test_the_database_itself_runs_one_statement_only(
    kb: KnowledgeBase, sql: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Past the store's own count, the driver (sqlite3) or the server (a prepared statement)."""
    _filled(kb)
    monkeypatch.setattr(kb_store, "_statement_count", lambda *_: 1)
    with pytest.raises(KnowledgeBaseError) as error:
        kb.query(sql, {"a": 1} if ":a" in sql else None)
    refusal = (
        "You can only execute one statement at a time."
        if kb.engine.dialect.name == "sqlite"
        else "cannot insert multiple commands into a prepared statement"
    )
    assert str(error.value) == (
        f"user SQL must be one statement, and the database refused several: {refusal}"
    )
    assert kb.counts()["runs"] == 1


def test_one_statement_with_semicolons_in_text_runs(kb: KnowledgeBase) -> None:
    assert kb.query("SELECT ';' AS a; -- a comment; with a semicolon") == (["a"], [(";",)])
    assert kb.query('SELECT 1 AS "x;y" /* ; */;')[0] == ["x;y"]
    # psycopg's placeholders are %s: a literal % must survive with and without parameters
    assert kb.query("SELECT '50%' AS p") == (["p"], [("50%",)])
    assert kb.query("SELECT '50%' AS p, :a AS a", {"a": 7}) == (["p", "a"], [("50%", 7)])


def test_statement_count_knows_quotes_and_comments() -> None:
    assert _statement_count("SELECT 1", "sqlite") == 1
    assert _statement_count(";; ", "sqlite") == 0
    assert _statement_count("SELECT 'it''s; fine'; SELECT 2", "sqlite") == 2
    assert _statement_count("SELECT [a;b] FROM t", "sqlite") == 1
    assert _statement_count("SELECT $$;$$, $q$ ; $q$", "postgresql") == 1
    assert _statement_count(r"SELECT E'\';'", "postgresql") == 1
    assert _statement_count(r"SELECT '\'; SELECT 2", "postgresql") == 2  # no escape in ''
    assert _statement_count("/* /* */ ; */ SELECT 1", "postgresql") == 1  # comments nest
    assert _statement_count("SELECT $1; SELECT 2", "postgresql") == 2  # a parameter, no quote


def test_a_postgresql_session_stays_read_only_after_commit(kb: KnowledgeBase) -> None:
    if kb.engine.dialect.name != "postgresql":
        pytest.skip("PostgreSQL's session default; SQLite's connection is mode=ro")
    _filled(kb)
    # One statement at a time cannot leave the read-only transaction and write in the same call;
    # the session's default makes the transaction after a COMMIT read-only too.
    assert kb.query("COMMIT") == ([], [])
    assert kb.query("SET SESSION CHARACTERISTICS AS TRANSACTION READ WRITE") == ([], [])
    with kb._read_only() as conn:
        conn.exec_driver_sql("COMMIT")
        with pytest.raises(Exception, match="read-only transaction"):
            conn.exec_driver_sql("DELETE FROM runs")
    with pytest.raises(ReadOnlyError, match="cannot execute DELETE in a read-only transaction"):
        kb.query("DELETE FROM runs")
    assert kb.counts()["runs"] == 1


# --- SQLite: the authorizer of the read-only connection --------------------------------------


@pytest.fixture(params=["file", "memory"])
def sqlite_kb(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[KnowledgeBase]:
    url = f"sqlite:///{tmp_path / 'kb.db'}" if request.param == "file" else "sqlite://"
    with KnowledgeBase.open(url) as base:
        _filled(base)
        yield base


def test_attach_and_vacuum_into_create_no_file(sqlite_kb: KnowledgeBase, tmp_path: Path) -> None:
    other = tmp_path / "other.db"
    with pytest.raises(ReadOnlyError) as error:
        sqlite_kb.query(f"ATTACH '{other}' AS a")
    assert str(error.value) == (
        "user SQL is read-only, and this statement would change the connection: "
        f"ATTACH (or VACUUM INTO) of '{other}' is refused"
    )
    with pytest.raises(KnowledgeBaseError):
        sqlite_kb.query(f"VACUUM INTO '{other}'")
    with pytest.raises(ReadOnlyError, match="DETACH of 'main' is refused"):
        sqlite_kb.query("DETACH main")
    assert not other.exists()


def test_pragmas_may_read_but_not_set(sqlite_kb: KnowledgeBase) -> None:
    for pragma in (
        "query_only = OFF",
        "query_only = 0",
        "journal_mode = DELETE",
        "user_version = 7",
    ):
        with pytest.raises(ReadOnlyError) as error:
            sqlite_kb.query(f"PRAGMA {pragma}")
        assert str(error.value) == (
            "user SQL is read-only, and this statement would change the connection: "
            f"PRAGMA {pragma} is refused"
        )
    # The pooled read-only connection is still query_only, and still cannot write.
    assert sqlite_kb.query("PRAGMA query_only") == (["query_only"], [(1,)])
    with pytest.raises(ReadOnlyError, match="this statement writes"):
        sqlite_kb.query("DELETE FROM runs")
    assert sqlite_kb.query("PRAGMA integrity_check") == (["integrity_check"], [("ok",)])
    _, columns = sqlite_kb.query("PRAGMA table_info(runs)")
    assert [c[1] for c in columns][:2] == ["id", "source"]
    _, same = sqlite_kb.query("SELECT * FROM pragma_table_info('runs')")
    assert same == columns
    assert sqlite_kb.query("SELECT COUNT(*) FROM runs") == (["COUNT(*)"], [(1,)])
    sqlite_kb.assert_trackers(1, [Tracker(2, 0.5)])  # the writer's connection is untouched
    assert len(sqlite_kb.trackers(1)) == 2


def test_reading_an_empty_file_leaves_it_empty(tmp_path: Path) -> None:
    path = tmp_path / "empty.db"
    path.touch()
    with pytest.raises(KnowledgeBaseError) as error:
        KnowledgeBase.open(f"sqlite:///{path}", create=False)
    assert str(error.value) == f"no knowledge base at sqlite:///{path} (the database is empty)"
    assert path.stat().st_size == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty.db"]


def test_reading_a_foreign_file_does_not_switch_it_to_wal(tmp_path: Path) -> None:
    path = tmp_path / "foreign.db"
    conn = sqlite3.connect(path)
    conn.execute("CREATE TABLE customers (id INTEGER PRIMARY KEY)")
    conn.commit()
    conn.close()
    with pytest.raises(KnowledgeBaseError, match=r"holds tables \(customers\) but no meta table"):
        KnowledgeBase.open(f"sqlite:///{path}", create=False)
    conn = sqlite3.connect(path)
    assert conn.execute("PRAGMA journal_mode").fetchone() == ("delete",)
    conn.close()
    not_sqlite = tmp_path / "notes.txt"
    not_sqlite.write_text("not a database, but long enough to look like a header of one " * 2)
    with pytest.raises(KnowledgeBaseError, match="file is not a database"):
        KnowledgeBase.open(f"sqlite:///{not_sqlite}", create=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["foreign.db", "notes.txt"]


def test_a_directory_is_named_as_such(tmp_path: Path) -> None:
    for create in (False, True):
        with pytest.raises(KnowledgeBaseError) as error:
            KnowledgeBase.open(f"sqlite:///{tmp_path}", create=create)
        assert (
            str(error.value) == f"no knowledge base at {tmp_path} (it is a directory, not a file)"
        )
