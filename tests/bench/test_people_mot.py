"""The people benchmark on the real leg_tracker bag: its selections and halves, scored by CLEAR MOT."""

from __future__ import annotations

import importlib.util
import math

import pytest

from tests.conftest import ROOT, SHARED

BAG = SHARED / "data" / "person_following_outdoor_1.bag"


def _bench():
    spec = importlib.util.spec_from_file_location("people_mot", ROOT / "bench" / "people_mot.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_the_bags_first_seconds_score_people_by_selection_and_half() -> None:
    if not BAG.is_file():
        pytest.skip(f"real annotated bag not found at {BAG} (../shared is absent)")
    out = _bench().run(BAG, gate=0.5, sync=0.06, seconds=8.0, min_readings=12)
    assert out["motion_prior"] == "constant-velocity" and out["map_rolls"] == 0
    assert out["annotated_scans"] > 60 and out["split_t_s"] == pytest.approx(4.0, abs=0.1)
    every, least = out["selections"]["every_tracked"], out["selections"]["min_readings"]
    assert every["all"]["recall"] == out["recall"]  # the headline is every tracked snapshot's
    for chosen in (every, least):  # the halves split the scored scans
        assert chosen["dev"]["frames"] + chosen["test"]["frames"] == chosen["all"]["frames"]
        assert chosen["dev"]["truth"] + chosen["test"]["truth"] == chosen["all"]["truth"]
    # the followed person is found, and the clutter of few readings is left out
    assert least["all"]["hypotheses"] < every["all"]["hypotheses"]
    assert least["all"]["precision"] > every["all"]["precision"]
    assert least["all"]["recall"] > 0.5 and math.isfinite(least["all"]["mota"])
