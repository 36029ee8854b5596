"""Borrowed arrays for compiled kernels: the same array without numba's reference count.

numba counts references to every array a kernel binds to a variable, and an inlined helper
binds its array arguments anew on every call: in a loop over a scan's readings that is an
atomic increment and decrement per array per reading, which the reference-count pruning
leaves wherever the helper has more than one way out. Measured on the localizer's surface
lookups, the counting took two thirds of the loop's time (a view of four map arrays, 181
readings: 11 us of counting against 2 us of lookups), and about half of the shape search's.

``borrowed(a)`` is ``a``'s data, shape and strides with no owner (a null meminfo), so numba's
increments and decrements of it are a null test and nothing else: the arithmetic is untouched,
so a kernel gives the same bits. A kernel borrows its arguments at its top and must not let a
borrowed array outlive the call: never return one, store it in a container that outlives the
call, or hand it to Python (the caller's array keeps the memory alive while the kernel runs).
"""

from __future__ import annotations

import numba
from numba.core import cgutils
from numba.extending import intrinsic

from grounding.map.static_map import FieldView, SurfaceView

__all__ = ["borrowed", "borrowed_field", "borrowed_surfaces"]


@intrinsic
def borrowed(typingctx, array):  # pragma: no cover - compiled
    """The array itself without an owner (module doc); a kernel-local view, never returned."""

    def codegen(context, builder, signature, args):
        view = context.make_array(signature.args[0])(context, builder, value=args[0])
        view.meminfo = cgutils.get_null_value(view.meminfo.type)
        view.parent = cgutils.get_null_value(view.parent.type)
        return view._getvalue()

    return array(array), codegen


@numba.njit(cache=True, inline="always")
def borrowed_surfaces(view: SurfaceView) -> SurfaceView:  # pragma: no cover - compiled
    """The surface view with its four arrays borrowed (``borrowed``)."""
    return SurfaceView(
        borrowed(view.log_odds), borrowed(view.moments), borrowed(view.surfaces),
        borrowed(view.dirty), view.occ_thr, view.planar, view.xmin, view.ymin, view.res,
        view.pinned_var,
    )  # fmt: skip


@numba.njit(cache=True, inline="always")
def borrowed_field(view: FieldView) -> FieldView:  # pragma: no cover - compiled
    """The field view with its array borrowed (``borrowed``)."""
    return FieldView(borrowed(view.field), view.xmin, view.ymin, view.res, view.dmax)
