"""The percept-kind registry is the one place a percept is declared: the store follows it."""

from __future__ import annotations

from types import MappingProxyType

import numpy as np
import pytest

from kb import ontology
from kb.errors import KnowledgeBaseError, RecordError, UnknownNameError
from kb.ontology import (
    PERCEPT_KINDS,
    PERCEPT_NAMES,
    ROBOT,
    SCALAR_PERCEPTS,
    VECTOR_PERCEPTS,
    Behaviour,
    Description,
    Percept,
    PerceptKind,
    Run,
    Tracker,
)
from kb.store import KnowledgeBase


def test_the_old_tuples_derive_from_the_registry() -> None:
    assert PERCEPT_NAMES == tuple(PERCEPT_KINDS) == ("supp", "angle", "dist", "loc", "head")
    assert SCALAR_PERCEPTS == ("angle", "dist", "head")
    assert VECTOR_PERCEPTS == ("supp", "loc")
    supp, loc, head = PERCEPT_KINDS["supp"], PERCEPT_KINDS["loc"], PERCEPT_KINDS["head"]
    assert supp.vector and supp.indices and supp.subjects == {"tracker"}
    assert loc.vector and not loc.indices and loc.subjects == {"robot", "tracker"}
    assert not head.vector and head.unit == "rad" and head.subjects == {"robot", "tracker"}
    assert PERCEPT_KINDS["angle"].unit == "deg" and PERCEPT_KINDS["dist"].unit == "m"
    assert loc.of(ROBOT) and loc.of(3) and supp.of(3) and not supp.of(ROBOT)
    with pytest.raises(TypeError):
        PERCEPT_KINDS["size"] = PERCEPT_KINDS["dist"]  # type: ignore[index]


def test_an_objects_loc_and_head_are_stored_and_read_back(kb: KnowledgeBase) -> None:
    """Eq 14: loc and head of a tracker, beside the robot's own."""
    run = kb.begin_run(Run("recycle-bin"))
    kb.assert_trackers(run, [Tracker(1, 0.0)])
    kb.assert_percepts(
        run,
        [
            Percept(1, 0.0, "loc", (3.0, 2.0)),
            Percept(1, 0.1, "loc", (3.1, 2.0)),
            Percept(1, 0.0, "head", 0.5),
            Percept(ROBOT, 0.0, "loc", (1.0, 1.0)),
            Percept(ROBOT, 0.0, "head", -0.25),
        ],
    )
    loc = kb.percept_series(run, 1, "loc")
    assert loc.values.shape == (2, 2) and loc.values.tolist() == [[3.0, 2.0], [3.1, 2.0]]
    assert kb.percept_series(run, 1, "head").values.tolist() == [0.5]
    assert kb.percept_series(run, ROBOT, "loc").values.tolist() == [[1.0, 1.0]]
    assert kb.percept_series(run, ROBOT, "head").values.tolist() == [-0.25]
    _, rows = kb.query(
        "SELECT subject, name, x, y, value FROM v_percepts WHERE t = 0 ORDER BY subject, name"
    )
    assert rows == [
        ("rho", "head", None, None, -0.25),
        ("rho", "loc", 1.0, 1.0, None),
        ("tau1", "head", None, None, 0.5),
        ("tau1", "loc", 3.0, 2.0, None),
    ]


@pytest.fixture
def wider(monkeypatch: pytest.MonkeyPatch) -> None:
    """The registry with two new kinds, and ``dist`` turned into a point: one edit, one place."""
    kinds = dict(PERCEPT_KINDS)
    kinds["size"] = PerceptKind("size", vector=False, unit="m", subjects=frozenset({"tracker"}))
    kinds["vel"] = PerceptKind("vel", vector=True, unit="m/s", subjects=frozenset({"robot"}))
    kinds["dist"] = PerceptKind("dist", vector=True, unit="m", subjects=frozenset({"tracker"}))
    monkeypatch.setattr(ontology, "PERCEPT_KINDS", MappingProxyType(kinds))


@pytest.mark.usefixtures("wider")
def test_a_new_kind_is_stored_and_read_by_its_form(kb: KnowledgeBase) -> None:
    run = kb.begin_run(Run("a"))
    kb.assert_trackers(run, [Tracker(1, 0.0)])
    kb.assert_percepts(
        run,
        [
            Percept(1, 0.0, "size", 0.4),
            Percept(ROBOT, 0.0, "vel", (0.2, 0.0)),
            Percept(1, 0.0, "dist", (1.0, 2.0)),  # a point now
        ],
    )
    size = kb.percept_series(run, 1, "size")
    assert size.values.dtype == np.float64 and size.values.tolist() == [0.4]
    assert kb.percept_series(run, ROBOT, "vel").values.tolist() == [[0.2, 0.0]]
    assert kb.percept_series(run, 1, "dist").values.tolist() == [[1.0, 2.0]]
    _, rows = kb.query("SELECT name, value, x, y FROM percepts ORDER BY name")
    assert rows == [("dist", None, 1.0, 2.0), ("size", 0.4, None, None), ("vel", None, 0.2, 0.0)]
    with pytest.raises(KnowledgeBaseError) as error:  # a scalar is not a point
        kb.assert_percepts(run, [Percept(1, 0.1, "dist", 1.5)])
    assert "its value must be finite numbers" in str(error.value)
    with pytest.raises(KnowledgeBaseError) as error:
        kb.assert_percepts(run, [Percept(1, 0.1, "mass", 1.5)])
    assert str(error.value).endswith(
        "a percept's name must be one of ('supp', 'angle', 'dist', 'loc', 'head', 'size', "
        "'vel'), actual value: 'mass'"
    )
    with pytest.raises(UnknownNameError, match="did you mean size"):
        kb.percept_series(run, 1, "sise")


@pytest.mark.usefixtures("wider")
def test_subjects_and_vector_ness_drive_descriptions_and_contexts(kb: KnowledgeBase) -> None:
    assert Description("size", Behaviour.UP, 0.1).percept == "size"  # a new tracker percept
    with pytest.raises(RecordError, match="a description's percept must be a percept of a tracker"):
        Description("vel", Behaviour.UP, 0.1)  # the robot's only
    assert Description("loc", Behaviour.DIR, 0.2, direction="vel").direction == "vel"
    with pytest.raises(RecordError, match="direction must be a percept of the robot"):
        Description("loc", Behaviour.DIR, 0.2, direction="size")
    from kb.ontology import Action, Constraint, Context, ControlLaw

    action = Action(
        Description("size", Behaviour.UP, 0.1),
        Context((Constraint("dist", "<=", 1.0),)),  # dist is a vector now: no context bounds it
        ControlLaw(0.1, 0.0),
    )
    with pytest.raises(KnowledgeBaseError) as error:
        kb.assert_actions([action])
    assert "must be a scalar percept, one of ('angle', 'head', 'size')" in str(error.value)


def test_a_kind_states_its_subjects() -> None:
    with pytest.raises(RecordError, match="subjects must be 'robot' and/or 'tracker'"):
        PerceptKind("x", vector=False, unit="m", subjects=frozenset({"object"}))  # type: ignore[arg-type]
    with pytest.raises(RecordError, match="beam indices must be a vector"):
        PerceptKind("x", vector=False, unit="", subjects=frozenset({"tracker"}), indices=True)
