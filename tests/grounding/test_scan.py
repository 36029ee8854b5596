"""The scan cleaning rule (REP 117's range semantics) and the layout check."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.scan import INVALID, ScanSpec, clean_ranges, clean_scan
from kb.errors import ConfigurationError, PerceptionError
from sim.sensors import LaserScan


def test_cleaning_rule_maps_each_kind_of_bad_reading() -> None:
    # REP 117: +inf and readings at or beyond range_max are "no return" (range_max); NaN,
    # -inf, readings at most 0 and below range_min are invalid (INVALID, 0.0).
    raw = np.array([np.nan, np.inf, -np.inf, -0.5, 0.0, 0.01, 0.02, 1.25, 8.0, 8.2, 1e9])
    out = clean_ranges(raw, 0.02, 8.0)
    assert out.dtype == np.float64
    assert INVALID == 0.0
    assert out.tolist() == [0.0, 8.0, 0.0, 0.0, 0.0, 0.0, 0.02, 1.25, 8.0, 8.0, 8.0]
    assert np.isnan(raw[0])  # the input is left alone


def test_clean_scan_uses_the_layouts_limits() -> None:
    scan = LaserScan(0.0, np.array([np.nan, 8.1, 3.0]), 0.0, 0.1, range_min=0.1, range_max=8.183)
    spec = ScanSpec.of(scan)
    assert (spec.n_beams, spec.range_min, spec.range_max) == (3, 0.1, 8.183)
    out = clean_scan(scan, spec)
    assert out.tolist() == pytest.approx([INVALID, 8.1, 3.0])


def test_range_max_rounded_to_float32_is_still_no_return() -> None:
    # The log's saturated 8.183 becomes 8.1829996 in a float32 scan.
    scan = LaserScan(0.0, np.array([8.183, 8.183001, 8.165, 8.18]), 0.0, 0.1, range_max=8.183)
    assert float(scan.ranges[0]) < 8.183
    out = clean_scan(scan, ScanSpec(4, 0.0, 0.1, range_max=8.183))
    assert out.tolist() == [8.183, 8.183, pytest.approx(8.165), pytest.approx(8.18)]
    assert (out < 8.183).tolist() == [False, False, True, True]


def test_a_zero_reading_is_invalid_even_where_range_min_is_zero() -> None:
    # Drivers that send 0 for a beam they could not measure often say range_min = 0 as well:
    # the 0 says nothing about free space (a beam on the robot's own frame reads it too).
    out = clean_ranges(np.array([0.0, -0.0, 1e-3, 2.0, np.inf]), 0.0, 12.0)
    assert out.tolist() == [INVALID, INVALID, 1e-3, 2.0, 12.0]


def test_default_spec_accepts_the_default_scan() -> None:
    ScanSpec().check(LaserScan(0.0, np.ones(181)))


def test_wrong_beam_count_names_both_layouts() -> None:
    with pytest.raises(PerceptionError) as info:
        ScanSpec().check(LaserScan(0.0, np.ones(360), -math.pi, math.pi / 180))
    assert str(info.value) == (
        "the scan at t = 0 s must have the layout the perceiver works with "
        "(181 beams from -90 to 90 degrees, 1 degree(s) apart, ranges 0.02 to 8 m), "
        "actual layout: 360 beams from -180 to 179 degrees, 1 degree(s) apart, "
        "ranges 0.02 to 8 m"
    )


def test_wrong_field_of_view_is_an_error() -> None:
    with pytest.raises(PerceptionError, match="actual layout: 181 beams from -45 to 45 degrees"):
        ScanSpec().check(LaserScan(0.0, np.ones(181), -math.pi / 4, math.pi / 360))


def test_tiny_rounding_of_the_field_of_view_is_accepted() -> None:
    ScanSpec().check(LaserScan(0.0, np.ones(181), -math.pi / 2 + 1e-9, math.pi / 180 + 1e-12))


def test_other_range_limits_are_another_layout() -> None:
    with pytest.raises(PerceptionError, match=r"actual layout: .* ranges 0.02 to 11 m$"):
        ScanSpec().check(LaserScan(0.0, np.ones(181), range_max=11.0))
    with pytest.raises(PerceptionError, match=r"actual layout: .* ranges 0.1 to 8 m$"):
        ScanSpec().check(LaserScan(0.0, np.ones(181), range_min=0.1))
    # float32 messages round the limits: that is the same layout
    ScanSpec().check(LaserScan(0.0, np.ones(181), range_max=float(np.float32(8.0 + 1e-7))))


def test_any_layout_maps_indices_to_bearing_degrees() -> None:
    wide = ScanSpec(768, -math.radians(135), math.radians(270) / 767, 0.05, 11.0)
    assert wide.angle_degrees(0) == pytest.approx(-45.0)
    assert wide.angle_degrees(767) == pytest.approx(225.0)
    assert wide.angle_degrees(383.5) == pytest.approx(90.0)
    default = ScanSpec()
    for index in (0, 0.5, 33.25, 90, 179.75, 180):  # the default laser: the index, bit for bit
        assert default.angle_degrees(index) == index


def test_bad_spec_is_rejected() -> None:
    with pytest.raises(ConfigurationError, match="at least one beam, actual value: 0"):
        ScanSpec(0)
    with pytest.raises(ConfigurationError, match="angle_increment must be positive"):
        ScanSpec(10, 0.0, -0.1)
    with pytest.raises(ConfigurationError, match="less than a full turn, actual span: 718 degrees"):
        ScanSpec(360, -math.pi, math.radians(2))
    with pytest.raises(ConfigurationError, match="range_min=1.0, range_max=0.5"):
        ScanSpec(range_min=1.0, range_max=0.5)
