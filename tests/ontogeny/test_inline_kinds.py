"""A scenario's own object kind end to end: ``ontogeny sim`` runs it or refuses it; it is tracked."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ontogeny.cli import main
from ontogeny.experiments.perception import object_ranges, run_perception
from sim.scenario import builtin_path, load_scenario


def test_sim_runs_a_scenario_with_its_own_kind_and_lists_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = str(builtin_path("custom-kind"))
    assert main(["sim", "--scenario", path, "--seconds", "4", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "sim-custom-kind.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    out = capsys.readouterr().out
    assert "hand-cart" in out  # the objects' table names its kind
    assert "place cart at 3 s" in out


def test_sim_with_a_bad_kind_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = builtin_path("custom-kind").read_text(encoding="utf-8")
    bad = text.replace(
        "[0.0, 0.12], [0.12, 0.12], [0.12, 0.52], [0.0, 0.52]",
        "[0.0, 0.12], [0.0, 0.52], [0.12, 0.52], [0.12, 0.12]",
    )
    assert bad != text
    path = tmp_path / "cart.toml"
    path.write_text(bad, encoding="utf-8")
    assert main(["sim", "--scenario", str(path), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(
        f"error: {path}: kinds[0].polygons[1]: is clockwise: list its vertices counter-clockwise"
    )
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not list(tmp_path.glob("*.png"))  # nothing written


def test_the_robot_perceives_and_tracks_an_object_of_the_files_own_kind() -> None:
    run = run_perception("custom-kind", 15.0, seed=0)
    score = run.score
    assert score is not None
    assert score.placements == 1  # the cart, wheeled in at 3 s
    assert score.placement_latency_max_ticks <= 2
    assert score.detection_pairs > 50  # in view most of the run: not vacuous
    assert score.detection_recall >= 0.95
    assert score.id_switches == 0 and score.spurious_trackers == 0
    assert run.scorer is not None and len(run.scorer.object_trackers["cart"]) == 1
    # Distances are scored against the cart's own outline, not a catalogue kind's.
    assert score.dist_within_2cm_share >= 0.9


def test_true_ranges_follow_the_kinds_own_outline() -> None:
    cart = load_scenario("custom-kind").kind("hand-cart")
    # From 2 m along the cart's -y axis, the beam straight ahead meets its platform's long edge.
    near = min(y for poly in cart.polygons for _, y in poly)
    ranges = object_ranges(cart, (3.0, 2.0, 0.0), (3.0, 0.0, np.pi / 2), np.array([0.0]))
    assert ranges[0] == pytest.approx(2.0 + near, abs=1e-9)
