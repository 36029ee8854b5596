"""The rules a record's fields keep, checked where the record is built (``kb.ontology``).

Each check raises ``RecordError`` naming the field's rule and the value that broke it.
"""

from __future__ import annotations

import math
from itertools import chain

from kb.errors import RecordError


def finite(value: object, what: str) -> None:
    """Refuse ``value`` unless it is a finite number (not text, not a boolean)."""
    if value.__class__ is float and value - value == 0.0:  # type: ignore[operator]
        return  # the common case, cheaply: NaN and infinities give NaN here
    try:
        if isinstance(value, str | bytes | bytearray | bool) or value is None:
            raise TypeError(value)
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise RecordError(f"{what} must be a number, actual value: {value!r}") from None
    except OverflowError:
        number = math.inf  # an integer beyond float: not finite either
    if not math.isfinite(number):
        raise RecordError(f"{what} must be finite, actual value: {value!r}")


def all_finite(values: tuple, what: str) -> None:
    """Refuse a tuple of numbers (or of points) holding a NaN, an infinity or a non-number.

    One sum in C instead of a check per number: snapshots are built on the per-tick path.
    """
    try:
        total = sum(
            chain.from_iterable(values) if values and isinstance(values[0], tuple) else values
        )
        ok = math.isfinite(total)
    except (TypeError, OverflowError):
        ok = False
    if not ok:  # find the culprit only once something is wrong
        for value in values:
            for v in value if isinstance(value, tuple) else (value,):
                finite(v, what)
        raise RecordError(f"{what} must sum to a finite number, actual value: {values!r}")


def non_negative(value: object, what: str) -> None:
    """Refuse ``value`` unless it is a finite number at least 0."""
    finite(value, what)
    if float(value) < 0:  # type: ignore[arg-type]
        raise RecordError(f"{what} must not be negative, actual value: {value!r}")


def integer(value: object, what: str) -> None:
    """Refuse ``value`` unless it is an integer (numpy's too), not a boolean or a float."""
    if isinstance(value, bool) or not hasattr(type(value), "__index__"):
        raise RecordError(f"{what} must be an integer, actual value: {value!r}")


def name(value: object, what: str) -> None:
    """Refuse ``value`` unless it is text with something besides blanks."""
    if not isinstance(value, str) or not value.strip():
        raise RecordError(f"{what} must not be empty, actual value: {value!r}")


def ref_id(ref: object) -> int | None:
    """The database id a reference carries: an int as is, a record's ``id`` (None if unstored)."""
    if isinstance(ref, bool):
        return None
    if hasattr(type(ref), "__index__"):
        return int(ref)  # type: ignore[call-overload]
    found = getattr(ref, "id", None)
    return None if found is None else int(found)


def reference(value: object, kind: type, what: str) -> None:
    """A reference to another record: its database id, or the record itself (in memory)."""
    if isinstance(value, kind):
        return
    if isinstance(value, bool) or not hasattr(type(value), "__index__"):
        raise RecordError(f"{what} must be a {kind.__name__} or its id, actual value: {value!r}")
