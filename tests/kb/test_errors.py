"""Bad input is one OntogenyError (and the builtin it resembles) naming the rule and the value."""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from kb.errors import OntogenyError, PerceptionError, RecordError, RoomError
from kb.ontology import (
    Action,
    Behaviour,
    Concept,
    Constraint,
    Context,
    ControlLaw,
    Description,
    FrameRecord,
    Label,
    Membership,
    Place,
    Plan,
    PlanStep,
    Run,
    Shape,
    SituatedView,
    Snapshot,
    Tracker,
)

ROOT = Path(__file__).resolve().parents[2]

BAD: list[tuple[Callable[[], object], str]] = [
    (lambda: Tracker(1, 2.0, 1.0), "cannot end before it starts, actual values: started=2.0"),
    (lambda: Tracker(1, 0.0, None, "split"), "an end reason only once it has ended"),  # type: ignore[arg-type]
    (lambda: Tracker(1, 0.0, 1.0, "lost"), "end reason must be one of"),  # type: ignore[arg-type]
    (lambda: Tracker(True, 0.0), "a tracker's id must be an integer, actual value: True"),  # type: ignore[arg-type]
    (lambda: Snapshot(0.0, (1,), (0.0, 0.0), -0.1), "radius must not be negative, actual value: -0.1"),
    (lambda: Snapshot(0.0, (1,), (math.nan, 0.0), 0.1), "center must be finite, actual value: nan"),
    (lambda: SituatedView(1, 0.0, (0.0, 0.0), 0.0, (0,), (math.inf,)), "ranges must be finite"),
    (lambda: Snapshot(0.0, (1,), (0.0, 0.0), 0.1, ((0.0, 1.0), (2.0, math.nan))), "a snapshot's points must be finite, actual value: nan"),
    (lambda: Snapshot(0.0, (1,), (0.0, 0.0), 0.1, ((0.0, "1"),)), "a snapshot's points must be a number, actual value: '1'"),
    (lambda: Shape(1, (SituatedView(2, 0.0, (0, 0), 0.0, (), ()),), 0.1), "views must be of its own tracker 1"),
    (lambda: Shape(1, (), -1.0), "inconsistency must not be negative, actual value: -1.0"),
    (lambda: Concept("shape", 1, math.inf), "a concept's eta must be finite, actual value: inf"),
    (lambda: Membership(1, 1, math.nan), "a membership's distance must be finite"),
    (lambda: Label(" ", 1), "a label's name must not be empty, actual value: ' '"),
    (lambda: Place("dock", "1", 2.0), "a place's x must be a number, actual value: '1'"),  # type: ignore[arg-type]
    (lambda: Description("size", Behaviour.UP, 0.1), "percept of a tracker, one of"),
    (lambda: Description("dist", "sideways", 0.1), "behaviour must be one of"),  # type: ignore[arg-type]
    (lambda: Description("dist", Behaviour.UP, 0.1).effect(1.0) and Description(
        "loc", Behaviour.DIR, 0.1, direction="head").effect((1.0, 0.0)), "needs the value of head"),
    (lambda: Constraint("dist", "<", 1.0), "operator must be one of ('<=', '>='), actual value: '<'"),  # type: ignore[arg-type]
    (lambda: ControlLaw(math.nan, 0.0), "a control law's drive must be finite, actual value: nan"),
    (lambda: Action(Description("dist", Behaviour.UP, 0.1), Context(), ControlLaw(0, 0), recall=math.inf), "an action's recall must be finite"),
    (lambda: Plan("g", "done"), "a plan's status must be one of"),  # type: ignore[arg-type]
    (lambda: PlanStep("", "g"), "a step's kind must not be empty, actual value: ''"),
    (lambda: PlanStep("goal", "g", t_end=math.nan), "a step's end must be finite, actual value: nan"),
    (lambda: Run(""), "a run's source must not be empty, actual value: ''"),
    (lambda: Run("a", params={"n_beams": 1.5}), "n_beams must be a positive integer, actual value: 1.5"),
    (lambda: FrameRecord(0.0, (0, 0, 0), (0, 0, 0), 0.0, 0.0, b"abcde"), "float32 bytes, actual length: 5"),
]  # fmt: skip


@pytest.mark.parametrize(("build", "message"), BAD)
def test_a_bad_record_is_a_record_error_naming_rule_and_value(
    build: Callable[[], object], message: str
) -> None:
    with pytest.raises(RecordError) as error:
        build()
    assert isinstance(error.value, OntogenyError) and isinstance(error.value, ValueError)
    assert message in str(error.value)


def test_good_records_keep_their_values() -> None:
    assert Tracker(np.int64(3), np.float32(0.5), 1, "split").end_reason == "split"  # type: ignore[arg-type]
    assert Plan("g", "solved").status.name == "SOLVED"  # type: ignore[arg-type]
    assert Description("dist", "up", 0.1).behaviour is Behaviour.UP  # type: ignore[arg-type]


def test_dsl_and_application_errors_are_ontogeny_errors() -> None:
    from dsl.compiler import _room
    from ontogeny.experiments.perception import _bearings

    with pytest.raises(RoomError, match=r"room must be \(width, height\)") as room:
        _room((1.0, 2.0, 3.0))
    with pytest.raises(
        PerceptionError, match=r"one entry per beam of the truth \(3\), actual count: 2"
    ) as beams:
        _bearings(3, np.zeros(2))
    for error in (room.value, beams.value):
        assert isinstance(error, OntogenyError) and isinstance(error, ValueError)


def test_no_bare_value_error_is_raised_in_kb_dsl_or_ontogeny() -> None:
    bare = re.compile(r"raise\s+ValueError\b")
    found = [
        f"{path.relative_to(ROOT)}:{number}"
        for package in ("kb", "dsl", "ontogeny")
        for path in sorted((ROOT / package).rglob("*.py"))
        for number, line in enumerate(path.read_text().splitlines(), 1)
        if bare.search(line)
    ]
    assert found == []
