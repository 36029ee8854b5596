"""The store's rooms behind the KnowledgeBase façade: the same API, each room small, examples run."""

from __future__ import annotations

import doctest
import importlib
import inspect
import pkgutil
from pathlib import Path

import kb.store
from kb.store import KnowledgeBase

PUBLIC = [
    "open",
    "close",
    "engine",
    "schema_version",
    "begin_run",
    "end_run",
    "runs",
    "run",
    "record_batch",
    "assert_trackers",
    "assert_snapshots",
    "assert_percepts",
    "assert_frames",
    "writer",
    "trackers",
    "snapshots",
    "percept_series",
    "frames",
    "assert_shapes",
    "shapes",
    "assert_concepts",
    "concepts",
    "assert_memberships",
    "memberships",
    "assert_labels",
    "labels",
    "label",
    "assert_places",
    "places",
    "place",
    "assert_actions",
    "actions",
    "assert_goal",
    "goal",
    "assert_plan",
    "update_plan",
    "plan",
    "plans",
    "counts",
    "query",
]
"""The façade's public names as kb/store.py had them before it became rooms."""

ROOMS = [
    importlib.import_module(f"kb.store.{info.name}")
    for info in pkgutil.iter_modules(kb.store.__path__)
]


def test_the_facade_keeps_the_api() -> None:
    assert set(PUBLIC) <= set(dir(KnowledgeBase))
    params = inspect.signature(KnowledgeBase.assert_actions).parameters
    assert list(params) == ["self", "actions", "run_id"]
    from kb.store import DEFAULT_URL, PerceptSeries, RunWriter, StoredGoal  # noqa: F401

    assert DEFAULT_URL == "sqlite:///ontogeny.db"


def test_each_room_is_small_and_says_what_it_is() -> None:
    assert len(ROOMS) >= 10
    for room in ROOMS:
        lines = len(Path(room.__file__).read_text().splitlines())  # type: ignore[arg-type]
        assert lines < 800, room.__name__
        assert room.__doc__ and "\n" not in room.__doc__.strip(), room.__name__


def test_every_rooms_examples_run() -> None:
    for room in ROOMS:
        assert doctest.testmod(room).failed == 0, room.__name__
