"""Every command refuses bad options the same way: one line naming the rule, exit 2, nothing written."""

from __future__ import annotations

from pathlib import Path

import pytest

from ontogeny.cli import main

COMMANDS = ("sim", "perceive", "learn", "demo")


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize(
    ("option", "message"),
    [
        (
            ["--seconds", "nan"],
            "--seconds must be a positive number of seconds up to 1e+06, actual value: nan",
        ),
        (
            ["--seconds", "1e308"],
            "--seconds must be a positive number of seconds up to 1e+06, actual value: 1e+308",
        ),
        (["--seed", "-1"], "--seed must be a whole number from 0 to 2**63 - 1, actual value: -1"),
        (
            ["--seed", "99999999999999999999999"],
            "--seed must be a whole number from 0 to 2**63 - 1, actual value: 99999999999999999999999",
        ),
    ],
)
def test_bad_numbers_are_refused_before_any_work(command, option, message, tmp_path: Path, capsys):
    db = tmp_path / "kb.db"
    if command == "demo" and option[0] == "--seconds":  # the demo's length is its --minutes
        option = ["--minutes", option[1]]
        message = message.replace("--seconds", "--minutes").replace(
            "seconds up to 1e+06", "minutes up to 1440"
        )
    extra = ["--db", f"sqlite:///{db}"] if command in ("learn", "demo") else []
    out = [] if command == "learn" else ["--out", str(tmp_path / "out")]
    assert main([command, *option, *extra, *out]) == 2
    err = capsys.readouterr().err
    assert err == f"error: {message}\n"
    assert not db.exists() and not (tmp_path / "out").exists(), "nothing is written"


@pytest.mark.parametrize("command", ("sim", "perceive", "demo"))
def test_an_out_that_is_a_file_is_refused(command, tmp_path: Path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("keep me")
    length = ["--minutes", "1"] if command == "demo" else ["--seconds", "1"]
    assert main([command, *length, "--out", str(afile)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(
        f"error: --out must name a folder that can be made or written, actual value: '{afile}'"
    )
    assert afile.read_text() == "keep me"
