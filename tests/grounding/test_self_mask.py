"""Beams that keep reading the robot's own body are masked (``grounding.scan.SelfMask``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.scan import INVALID, ScanSpec, SelfMask, SelfMaskConfig
from kb.errors import ConfigurationError

SPEC = ScanSpec(181, -math.pi / 2, math.radians(1.0), 0.02, 8.0)
BODY = slice(0, 12)  # the first 12 beams see the robot's frame at 0.3 m


def room_scan(x: float, y: float, th: float) -> np.ndarray:
    """Ranges from (x, y, th) to the walls of a 10 x 10 m room centred on the origin, with the
    first beams on the robot's own body."""
    a = th + SPEC.bearings()
    c, s = np.cos(a), np.sin(a)
    with np.errstate(divide="ignore"):
        tx = np.where(c > 0, (5 - x) / c, np.where(c < 0, (-5 - x) / c, np.inf))
        ty = np.where(s > 0, (5 - y) / s, np.where(s < 0, (-5 - y) / s, np.inf))
    r = np.minimum(np.minimum(tx, ty), SPEC.range_max)
    r[BODY] = 0.3 + 0.003 * np.sin(np.arange(12))  # a little range noise
    return r


def drive(mask: SelfMask, poses) -> np.ndarray:  # noqa: ANN001
    out = None
    for k, (x, y, th) in enumerate(poses):
        out = mask.apply(0.1 * k, (x, y, th), room_scan(x, y, th))
    return out


def test_beams_on_the_body_are_learned_while_the_robot_moves_and_turns() -> None:
    mask = SelfMask(SelfMaskConfig(learn_s=30.0), SPEC)
    poses = [(0.02 * k, 0.0, math.radians(1.0) * k) for k in range(40)]  # 0.8 m, 39 degrees
    last = drive(mask, poses)
    assert mask.learned[BODY].all()
    assert not mask.learned[12:].any()  # the walls move past a moving robot
    assert (last[BODY] == INVALID).all() and (last[12:] > 0).all()
    # and from then on, whatever the body beams read
    scan = mask.apply(5.0, poses[-1], np.full(SPEC.n_beams, 0.5))
    assert (scan[BODY] == INVALID).all() and (scan[12:] == 0.5).all()


def test_driving_straight_along_a_wall_masks_nothing() -> None:
    # Beside a wall 1 m away, the side beam reads 1 m all along: without a turn it stays.
    mask = SelfMask(SelfMaskConfig(learn_s=30.0), SPEC)
    for k in range(60):
        r = room_scan(0.02 * k, 4.0, 0.0)
        r[BODY] = 2.0 + 0.1 * k  # no body in view this time
        mask.apply(0.1 * k, (0.02 * k, 4.0, 0.0), r)
    assert not mask.learned.any()


def test_a_robot_that_stands_still_learns_nothing() -> None:
    mask = SelfMask(SelfMaskConfig(learn_s=30.0), SPEC)
    drive(mask, [(0.0, 0.0, 0.0)] * 50)
    assert not mask.learned.any()


def test_learning_stops_after_its_window_and_can_be_off() -> None:
    late = SelfMask(SelfMaskConfig(learn_s=1.0), SPEC)
    for k in range(40):
        late.apply(2.0 + 0.1 * k if k else 0.0, (0.02 * k, 0.0, 0.02 * k), room_scan(0, 0, 0))
    assert not late.learned.any()  # the motion came after the first second
    off = SelfMask(SelfMaskConfig(learn_s=0.0), SPEC)
    drive(off, [(0.02 * k, 0.0, math.radians(1.0) * k) for k in range(40)])
    assert not off.learned.any()


def test_a_footprint_box_masks_readings_inside_it_on_every_scan() -> None:
    mask = SelfMask(SelfMaskConfig(footprint=(-0.5, -0.5, 0.5, 0.5), learn_s=0.0), SPEC)
    r = np.full(SPEC.n_beams, 3.0)
    r[90] = 0.4  # straight ahead, inside the box
    r[0] = 0.45  # to the right at 0.45 m: inside
    r[45] = 0.9  # 45 degrees right at 0.9 m: (0.64, -0.64), outside
    out = mask.apply(0.0, (0.0, 0.0, 0.0), r)
    assert out[90] == INVALID and out[0] == INVALID and out[45] == 0.9
    assert (out[1:45] == 3.0).all()
    r2 = np.full(SPEC.n_beams, 3.0)
    assert not (mask.apply(0.1, (0.0, 0.0, 0.0), r2) == INVALID).any()  # readings, not beams


@pytest.mark.parametrize(
    "box", [(0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 1.0), (0.0, float("nan"), 1.0, 1.0)]
)
def test_a_bad_footprint_is_one_error(box) -> None:  # noqa: ANN001
    with pytest.raises(ConfigurationError, match="footprint box"):
        SelfMaskConfig(footprint=box)


def test_a_beam_invalid_all_along_is_not_masked() -> None:
    # Outdoors a beam at the sky reads NaN (INVALID once cleaned) while the robot moves: it is
    # no body, and when it returns later its reading counts.
    mask = SelfMask(SelfMaskConfig(learn_s=30.0), SPEC)
    for k in range(40):
        r = room_scan(0.02 * k, 0.0, math.radians(1.0) * k)
        r[100:110] = INVALID
        mask.apply(0.1 * k, (0.02 * k, 0.0, math.radians(1.0) * k), r)
    assert mask.learned[BODY].all() and not mask.learned[100:110].any()


def test_learning_is_off_by_default() -> None:
    mask = SelfMask(SelfMaskConfig(), SPEC)
    drive(mask, [(0.02 * k, 0.0, math.radians(1.0) * k) for k in range(40)])
    assert not mask.learned.any()
