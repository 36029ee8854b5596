"""``ontogeny sim``: runs a scenario, writes the picture, prints a summary; bad input exits 2."""

from __future__ import annotations

from pathlib import Path

import pytest

from grounding.actions.babbling import DRIVES, TURNS
from ontogeny.cli import main
from ontogeny.commands.simulate import random_walk


def test_sim_runs_the_default_scenario_and_draws_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["sim", "--seconds", "12", "--out", str(tmp_path)]) == 0
    picture = tmp_path / "sim-recycle-bin.png"
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    out = capsys.readouterr().out
    assert "recycle-bin" in out
    assert "place recycle-bin at 10 s" in out  # the experimenter's event fired
    assert "120 ticks" in out


def test_sim_drives_constantly_when_told(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(
        [
            "sim",
            "--scenario",
            "empty-room",
            "--seconds",
            "2",
            "--drive",
            "0.2",
            "--out",
            str(tmp_path),
        ]
    )
    assert code == 0
    out = capsys.readouterr().out
    assert "constant drive 0.2 m/s, turn 0 rad/s" in out
    assert "(1.00, 2.00) -> (1.40, 2.00)" in out  # 2 s at 0.2 m/s along +x


def test_sim_takes_a_random_scenario_and_names_the_picture_safely(tmp_path: Path) -> None:
    assert main(["sim", "--scenario", "random(3)", "--seconds", "1", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "sim-random-3.png").is_file()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["--scenario", "nowhere"],
            "error: nowhere: no such scenario: not a built-in name (empty-room, recycle-bin, "
            "clutter, push, custom-kind, hall, corridor, walking, l-room, pillars), nor "
            "random(SEED), nor a file",
        ),
        (
            ["--seconds", "0"],
            "error: --seconds must be a positive number of seconds up to 1e+06, actual value: 0",
        ),
        (
            ["--seconds", "-3"],
            "error: --seconds must be a positive number of seconds up to 1e+06, actual value: -3",
        ),
        (["--drive", "nan"], "error: --drive must be a finite number, actual value: nan"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["sim", *argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.strip() == message
    assert "Traceback" not in err


def test_a_bad_scenario_file_names_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "mine.toml"
    path.write_text("[room]\nwidth = 6\nheight = 4\n[robot]\nx = 0.1\ny = 2\n", encoding="utf-8")
    assert main(["sim", "--scenario", str(path), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {path}: robot: the robot (a disc of radius 0.2 m) at (0.1, 2)")
    assert "\n" not in err


def test_the_random_walk_is_seeded_and_uses_the_papers_commands() -> None:
    walk = random_walk(5, 95)
    assert len(walk) == 95
    assert walk == random_walk(5, 95) and walk != random_walk(6, 95)
    assert all(c.drive in DRIVES and c.turn in TURNS for c in walk)
    assert all(walk[i] == walk[i - i % 10] for i in range(95))  # held for 1 s
