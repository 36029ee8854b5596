"""Borrowed arrays: a kernel reads and writes the caller's data through them, and counts nothing."""

from __future__ import annotations

import numba
import numpy as np

from grounding.localization.borrowed import borrowed, borrowed_field, borrowed_surfaces
from grounding.map.static_map import FieldView, SurfaceView


@numba.njit
def _sum_and_mark(a):
    b = borrowed(a)
    total = 0.0
    for i in range(b.shape[0]):
        for j in range(b.shape[1]):
            total += b[i, j]
    b[0, 0] = -1.0  # written through to the caller's array
    return total


@numba.njit
def _views(sv, fv):
    s = borrowed_surfaces(sv)
    f = borrowed_field(fv)
    s.surfaces[1, 2, 3] = 7.0
    return s.log_odds.shape[0], s.res, f.field[2, 1], f.dmax, s.dirty[0, 0]


def test_a_borrowed_array_is_the_callers_data():
    a = np.arange(12, dtype=np.float64).reshape(3, 4)
    assert _sum_and_mark(a) == 66.0
    assert a[0, 0] == -1.0 and a[2, 3] == 11.0


def test_borrowed_views_keep_their_arrays_and_scalars():
    n = 4
    sv = SurfaceView(
        np.zeros((n, n), np.float32), np.zeros((n, n, 7), np.float32),
        np.zeros((n, n, 5), np.float32), np.ones((n, n), np.bool_), 0.5, 0.1, -1.0, -2.0,
        0.05, 1e-4,
    )  # fmt: skip
    field = np.arange(n * n, dtype=np.float32).reshape(n, n)
    fv = FieldView(field, -1.0, -2.0, 0.05, 0.3)
    rows, res, value, dmax, dirty = _views(sv, fv)
    assert (rows, res, value, dirty) == (n, 0.05, field[2, 1], True)
    assert np.isclose(dmax, 0.3)
    assert sv.surfaces[1, 2, 3] == 7.0
