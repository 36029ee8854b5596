"""The command line introduces itself: --version, one help line per command, and a short README."""

from __future__ import annotations

import inspect
import re
from importlib.metadata import version
from pathlib import Path

import pytest
import typer

from ontogeny.cli import app, main

ROOT = Path(__file__).resolve().parents[2]
SHORT_HELP_MAX = 62
"""A command's one-line help fits the listing of an 80-column terminal without wrapping."""
BANNED = re.compile(r"\b(sessions?|engineers?|teams?|issues?|branch(es)?)\b", re.IGNORECASE)
"""Words about how the work was organised, not about the software: none in the user's pages."""


def _commands(group, prefix=()):
    """Every command and group under ``group``, as (path of names, click command)."""
    for name, command in sorted(group.commands.items()):
        path = (*prefix, name)
        yield path, command
        if hasattr(command, "commands"):
            yield from _commands(command, path)


COMMANDS = list(_commands(typer.main.get_command(app)))


def _first_paragraph(command) -> str:
    return inspect.cleandoc(command.help or "").split("\n\n")[0].strip()


def _user_pages() -> list[Path]:
    return [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").glob("*.md"))]


def test_version_prints_the_package_metadata_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"ontogeny {version('ontogeny')}"
    assert version("ontogeny") == "0.1.0"


def test_help_names_every_registered_command(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    top = [path[0] for path, _ in COMMANDS if len(path) == 1]
    expected = {"sim", "perceive", "learn", "sql", "label", "parse", "demo", "goal", "trace"}
    assert expected | {"kb", "eval"} <= set(top)
    for name in top:
        assert re.search(rf"^\W*{name}\s+\S", out, re.MULTILINE), name
        assert _first_paragraph(dict(COMMANDS)[(name,)]).split()[0] in out


@pytest.mark.parametrize("path", [path for path, _ in COMMANDS], ids=" ".join)
def test_every_command_has_a_one_line_help(path):
    line = _first_paragraph(dict(COMMANDS)[path])
    assert line, f"{' '.join(path)} has no help"
    assert "\n" not in line, f"{' '.join(path)}'s help's first paragraph is several lines"
    assert len(line) <= SHORT_HELP_MAX, f"{' '.join(path)}: {len(line)} characters: {line!r}"


def test_groups_list_their_commands(capsys):
    for group in ("eval", "kb"):
        assert main([group, "--help"]) == 0
        out = capsys.readouterr().out
        for path, _ in COMMANDS:
            if len(path) == 2 and path[0] == group:
                assert path[1] in out


def test_readme_is_short_and_keeps_the_two_commands():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 220
    assert re.search(r"^make demo\b", text, re.MULTILINE)
    assert re.search(r"^make test\b", text, re.MULTILINE)


def test_the_user_pages_exist_and_speak_of_the_software():
    for page in _user_pages():
        assert page.is_file(), page
        hits = [
            f"{page.name}:{number}: {m.group(0)}"
            for number, line in enumerate(page.read_text(encoding="utf-8").splitlines(), 1)
            for m in BANNED.finditer(line)
        ]
        assert hits == []


def test_every_linked_page_and_picture_exists():
    for page in _user_pages():
        for target in re.findall(r"\]\(([^)#\s]+)", page.read_text(encoding="utf-8")):
            if "://" in target:
                continue
            assert (page.parent / target).exists(), f"{page.name} links to missing {target}"


@pytest.mark.parametrize(
    ("argv", "shown"),
    [
        (["eval", "tasks", "--help"], "ontogeny[cluster]"),
        (["eval", "classify", "--help"], "[[kinds]]"),
        (["serve", "--help"], "ontogeny[web]"),
    ],
)
def test_square_brackets_in_help_are_shown_not_read_as_markup(argv, shown, capsys, monkeypatch):
    """rich reads ``[word]`` as markup and drops it unless escaped: the extras' names survive."""
    monkeypatch.setenv("COLUMNS", "200")
    assert main(argv) == 0
    assert shown in capsys.readouterr().out
