"""The scan cleaning rule and the layout check."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.scan import ScanSpec, clean_ranges, clean_scan
from kb.errors import PerceptionError
from sim.sensors import LaserScan


def test_cleaning_rule_maps_each_kind_of_bad_reading() -> None:
    raw = np.array([np.nan, np.inf, -np.inf, -0.5, 0.0, 0.01, 0.02, 1.25, 8.0, 8.2, 1e9])
    out = clean_ranges(raw, 0.02, 8.0)
    assert out.dtype == np.float64
    assert out.tolist() == [8.0, 8.0, 8.0, 8.0, 8.0, 8.0, 0.02, 1.25, 8.0, 8.0, 8.0]
    assert np.isnan(raw[0])  # the input is left alone


def test_clean_scan_uses_the_scans_own_limits() -> None:
    scan = LaserScan(0.0, np.array([np.nan, 8.1, 3.0]), 0.0, 0.1, range_min=0.1, range_max=8.183)
    out = clean_scan(scan, ScanSpec(3, 0.0, 0.1))
    assert out.tolist() == pytest.approx([8.183, 8.1, 3.0])


def test_range_max_rounded_to_float32_is_still_no_return() -> None:
    # The log's saturated 8.183 becomes 8.1829996 in a float32 scan.
    scan = LaserScan(0.0, np.array([8.183, 8.183001, 8.165, 8.18]), 0.0, 0.1, range_max=8.183)
    assert float(scan.ranges[0]) < 8.183
    out = clean_scan(scan, ScanSpec(4, 0.0, 0.1))
    assert out.tolist() == [8.183, 8.183, pytest.approx(8.165), pytest.approx(8.18)]
    assert (out < 8.183).tolist() == [False, False, True, True]


def test_default_spec_accepts_the_default_scan() -> None:
    ScanSpec().check(LaserScan(0.0, np.ones(181)))


def test_wrong_beam_count_names_both_layouts() -> None:
    with pytest.raises(PerceptionError) as info:
        ScanSpec().check(LaserScan(0.0, np.ones(360), -math.pi, math.pi / 180))
    assert str(info.value) == (
        "the scan must have the layout the perceiver was built for "
        "(181 beams from -90 to 90 degrees, 1 degree(s) apart), "
        "actual layout: 360 beams from -180 to 179 degrees, 1 degree(s) apart"
    )


def test_wrong_field_of_view_is_an_error() -> None:
    with pytest.raises(PerceptionError, match="actual layout: 181 beams from -45 to 45 degrees"):
        ScanSpec().check(LaserScan(0.0, np.ones(181), -math.pi / 4, math.pi / 360))


def test_tiny_rounding_of_the_field_of_view_is_accepted() -> None:
    ScanSpec().check(LaserScan(0.0, np.ones(181), -math.pi / 2 + 1e-9, math.pi / 180 + 1e-12))


def test_bad_spec_is_rejected() -> None:
    with pytest.raises(ValueError, match="at least one beam, actual value: 0"):
        ScanSpec(0)
