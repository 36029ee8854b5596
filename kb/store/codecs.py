"""Codecs: Python values to stored columns and back, each refusal naming the rule and the value."""

from __future__ import annotations

import dataclasses
import difflib
import json
import math
import operator
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from kb.errors import KnowledgeBaseError
from kb.ontology import PerceptGoal

_isfinite = math.isfinite


class _BadValue(Exception):
    """A percept's part that is not a finite number: what it is, and the value to show."""

    def __init__(self, what: str, value: object) -> None:
        super().__init__(what)
        self.what = what
        self.value = value


def _number(value: object, what: str, shown: object = None) -> float:
    """``value`` as a float; ``_BadValue`` for text, booleans, None and numbers beyond float."""
    if isinstance(value, str | bytes | bytearray | bool) or value is None:
        raise _BadValue(what, value if shown is None else shown)
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        raise _BadValue(what, value if shown is None else shown) from None


def _index(value: object) -> int:
    """A beam index: an integer (numpy's too), never a float or a boolean."""
    if value.__class__ is bool:
        raise TypeError("a boolean is not a beam index")
    return operator.index(value)  # type: ignore[arg-type]


def _tracker_number(value: object, record: str) -> int:
    """A tracker's number in its run: an integer, not a boolean or a float that equals one."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise KnowledgeBaseError(
            f"a tracker's id must be an integer, actual value: {value!r} in {record}"
        )
    return int(value)


def _shown(record: object) -> str:
    """A record as an error message names it: its ``__str__``, or its repr if that fails."""
    try:
        return str(record)
    except Exception:  # a bad field (a string time) must not hide the error being reported
        return repr(record)


MAX_BEAMS = 10_000
"""The bound of beam indices where the record gives none: a run without ``n_beams`` in its params."""


@dataclass(frozen=True)
class _Beams:
    """The beam count beam indices of a record must stay below, and where it comes from."""

    count: int
    source: str

    def rule(self, what: str) -> str:
        return f"{what} must be in 0..{self.count - 1} ({self.source})"


def _json(data: Any, what: str) -> Any:
    """``data`` as stored JSON (a copy); NaN and infinity are refused, naming where they are."""
    try:
        return json.loads(json.dumps(data, allow_nan=False))
    except ValueError:
        where = _non_finite(data, "")
        raise KnowledgeBaseError(
            f"{what} must be JSON without NaN or infinity, actual value: {where or repr(data)}"
        ) from None
    except TypeError as error:
        raise KnowledgeBaseError(f"{what} must be JSON, {error}: {data!r}") from None


def _non_finite(data: Any, path: str) -> str | None:
    """The first place in ``data`` that holds a NaN or an infinity, as ``['key'][0] = nan``."""
    if isinstance(data, float) and not math.isfinite(data):
        return f"{path or 'the value'} = {data!r}"
    if isinstance(data, Mapping):
        items: Iterable[tuple[Any, Any]] = data.items()
    elif isinstance(data, list | tuple):
        items = enumerate(data)
    else:
        return None
    for key, item in items:
        found = _non_finite(item, f"{path}[{key!r}]")
        if found:
            return found
    return None


def _indices(values: Iterable[object], what: str, record: object, beams: _Beams) -> list[int]:
    try:
        indices = [_index(v) for v in values]
    except (TypeError, ValueError):
        raise KnowledgeBaseError(
            f"{what} must be integer beam indices, actual value: {values!r} in {record}"
        ) from None
    if indices and (min(indices) < 0 or max(indices) >= beams.count):
        raise KnowledgeBaseError(f"{beams.rule(what)}, actual value: {values!r} in {record}")
    return indices


def _blob(values: Iterable[float] | bytes) -> bytes:
    if isinstance(values, bytes | bytearray | memoryview):
        return bytes(values)
    return np.asarray(values, dtype="<f4").tobytes()


def _percept_goal_json(goal: PerceptGoal) -> dict[str, Any]:
    data = dataclasses.asdict(goal)
    if isinstance(goal.target, tuple):
        data["target"] = list(goal.target)
    return data


def _percept_goal_from(data: Any) -> PerceptGoal | None:
    fields = {f.name for f in dataclasses.fields(PerceptGoal)}
    if not isinstance(data, dict) or set(data) != fields:
        return None
    target = data["target"]
    return PerceptGoal(**{**data, "target": tuple(target) if isinstance(target, list) else target})


def _did_you_mean(name: str, known: Iterable[str]) -> str:
    close = difflib.get_close_matches(name, list(known), n=1)
    return f"; did you mean {close[0]}?" if close else ""
