"""Fixtures of the knowledge base tests: the same suite on SQLite and, when given, PostgreSQL."""

from __future__ import annotations

import os
import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import create_engine
from sqlalchemy.engine import make_url

from kb.store import KnowledgeBase

PG_URL = os.environ.get("ONTOGENY_TEST_PG_URL")


@pytest.fixture(params=["sqlite", "postgresql"])
def kb_url(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[str]:
    """A fresh, empty database: a SQLite file, or a new schema on ONTOGENY_TEST_PG_URL's server."""
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'kb.db'}"
        return
    if not PG_URL:
        pytest.skip(
            "PostgreSQL not tested: set ONTOGENY_TEST_PG_URL "
            "(e.g. postgresql+psycopg://user@localhost/test) to run the suite there too"
        )
    schema = f"ontogeny_test_{uuid.uuid4().hex[:12]}"
    admin = create_engine(PG_URL)
    with admin.begin() as conn:
        conn.exec_driver_sql(f"CREATE SCHEMA {schema}")
    url = make_url(PG_URL).update_query_dict({"options": f"-csearch_path={schema}"})
    try:
        yield url.render_as_string(hide_password=False)
    finally:
        with admin.begin() as conn:
            conn.exec_driver_sql(f"DROP SCHEMA {schema} CASCADE")
        admin.dispose()


@pytest.fixture
def kb(kb_url: str) -> Iterator[KnowledgeBase]:
    """An open, empty knowledge base (closed after the test)."""
    base = KnowledgeBase.open(kb_url)
    try:
        yield base
    finally:
        base.close()
