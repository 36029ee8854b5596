"""``ontogeny perceive``: babbling run or log, summary table or JSON, PNGs; bad input exits 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ontogeny.cli import main

PNG = b"\x89PNG\r\n\x1a\n"


def test_perceive_json_scores_the_default_scenario(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["perceive", "--seconds", "20", "--out", str(tmp_path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)  # one JSON object, nothing else on stdout
    assert summary["source"] == "recycle-bin" and summary["scans"] == 201
    # The bin placed at 10 s in view is found at once and tracked while in view.
    assert summary["placements"] == 1 and summary["placement_latency_max_ticks"] <= 2
    assert summary["trackers"] >= 1 and summary["spurious_trackers"] == 0
    assert summary["detection_recall"] >= 0.99
    assert summary["loc_err_median_m"] < 0.05
    assert 0 < summary["dist_range_m"]["min"] <= summary["dist_range_m"]["max"] < 8.0
    assert set(summary["stage_us_per_scan"]) == {
        "clean", "localize", "snapshots", "trackers", "percepts", "map"
    }  # fmt: skip
    for picture in summary["pictures"]:
        assert Path(picture).read_bytes()[:8] == PNG
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "perceive-recycle-bin-frame.png",
        "perceive-recycle-bin-map.png",
    ]


def test_perceive_prints_a_summary_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert (
        main(["perceive", "--scenario", "empty-room", "--seconds", "3", "--out", str(tmp_path)])
        == 0
    )
    out = capsys.readouterr().out
    assert "ontogeny perceive: empty-room" in out
    assert "31 (3 s)" in out and "localization error" in out and "trackers" in out


def test_perceive_runs_on_the_real_log(
    loop5_path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(
        ["perceive", "--log", str(loop5_path), "--seconds", "20", "--out", str(tmp_path), "--json"]
    )
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["scans"] == 201 and summary["seed"] is None
    assert "loc_err_median_m" not in summary  # no truth on a log
    # A sanity bound: the 1% goal on the whole log is tests/grounding/test_loop5.py's.
    assert summary["dynamic_share"] < 0.05
    assert 0.5 < summary["map_consistency"] <= 1.0
    assert (tmp_path / "perceive-loop5-map.png").read_bytes()[:8] == PNG


def test_bad_input_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["perceive", "--seconds", "0", "--out", str(tmp_path)]) == 2
    assert (
        capsys.readouterr().err
        == "error: --seconds must be a positive number of seconds up to 1e+06, actual value: 0\n"
    )
    bad = tmp_path / "bad.log"
    bad.write_text("Odometry 0 0 0\nLaser 181 1 2 x\n")
    assert main(["perceive", "--log", str(bad), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "line 2" in err and err.count("\n") == 1
    assert main(["perceive", "--scenario", "no-such-place", "--out", str(tmp_path)]) == 2
    assert "no-such-place" in capsys.readouterr().err
