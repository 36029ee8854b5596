"""Fixtures shared by the whole suite: where ../shared is, and the real laser log in it."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
LOOP5 = SHARED / "data" / "loop5.log"


@pytest.fixture(scope="session")
def loop5_path() -> Path:
    """The DP-SLAM loop5 log; tests that need it skip, saying so, where ../shared is absent."""
    if not LOOP5.is_file():
        pytest.skip(f"real sensor data not found at {LOOP5} (../shared is absent)")
    return LOOP5
