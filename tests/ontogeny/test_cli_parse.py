"""Tests of ``ontogeny parse``: the tree and goals for good input, one clear message and exit 2 for bad."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ontogeny.cli import main


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["parse", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_json_prints_only_the_goals(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(
        capsys, "--json", "approach the recycle-bin within 50 cm then push tracker 7 to (1, 2)"
    )
    assert (code, err) == (0, "")
    assert json.loads(out) == [
        {
            "subject": "recycle-bin",
            "subject_kind": "label",
            "percept": "dist",
            "relation": "<=",
            "target": 0.5,
            "tolerance": 0.0,
        },
        {
            "subject": 7,
            "subject_kind": "tracker",
            "percept": "loc",
            "relation": "within",
            "target": [1.0, 2.0],
            "tolerance": 0.15,
        },
    ]


def test_plain_output_shows_the_tree_and_the_goals(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "place recycle-bin at center; face concept 3")
    assert code == 0
    assert "Place @1:1 verb='place' prep='at'" in out
    assert "LabelRef @1:7 name='recycle-bin'" in out
    assert "  1. loc(tau_recycle-bin) within 0.15 of (3, 2)\n" in out
    assert "  2. angle(tau_concept3) within 10 of 90\n" in out


def test_sentences_from_a_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "task.goals"
    path.write_text("define place dock at (1, 1)\n# then the bin\nplace recycle-bin at dock\n")
    code, out, _ = run(capsys, "--json", "-f", str(path))
    assert code == 0
    assert [g["target"] for g in json.loads(out)] == [[1.0, 1.0]]


def test_a_typo_is_one_message_and_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "plase recycle-bin at center")
    assert (code, out) == (2, "")
    assert err == (
        "error: line 1, column 1: unknown command 'plase'; did you mean 'place'?\n"
        "plase recycle-bin at center\n"
        "^\n"
    )
    assert "Traceback" not in err


def test_a_meaningless_goal_is_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "--json", "place recycle-bin at (9, 9)")
    assert code == 2
    assert err.startswith("error: line 1, column 22: point (9, 9) is outside the room")


def test_text_and_file_together_are_a_usage_error(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    path = tmp_path / "t.goals"
    path.write_text("face x")
    assert run(capsys, "face x", "-f", str(path))[0] == 2
    assert run(capsys)[0] == 2


@pytest.fixture
def kb_url(tmp_path: Path) -> str:
    """A knowledge base with the label 'recycle-bin' (concept 1) and the places 'center' and 'dock'."""
    from kb.ontology import Concept, Label, Place, Run, Shape, Tracker
    from kb.store import KnowledgeBase

    url = f"sqlite:///{tmp_path / 'kb.db'}"
    with KnowledgeBase.open(url) as kb:
        run_id = kb.begin_run(Run("test"))
        kb.assert_trackers(run_id, [Tracker(1, 0.0, 1.0)])
        [shape] = kb.assert_shapes(run_id, [Shape(1, (), 0.0)])
        [concept] = kb.assert_concepts([Concept("shape", shape)])
        kb.assert_labels([Label("recycle-bin", concept)])
        kb.assert_places([Place("center", 2.9, 2.1), Place("dock", 1.0, 1.0)])
        kb.end_run(run_id)
    return url


def test_db_names_are_checked_and_center_is_the_stored_one(
    capsys: pytest.CaptureFixture[str], kb_url: str
) -> None:
    code, out, err = run(capsys, "--json", "--db", kb_url, "place recycle-bin at center")
    assert (code, err) == (0, "")
    assert json.loads(out)[0]["target"] == [2.9, 2.1]
    code, out, err = run(capsys, "--db", kb_url, "push the recycle-bn to dock")
    assert (code, out) == (2, "")
    assert err.splitlines()[0] == (
        "error: line 1, column 6: no concept is labelled 'recycle-bn'; did you mean 'recycle-bin'?"
    )
    code, _, err = run(capsys, "--db", kb_url, "put recycle-bin in dok")
    assert err.splitlines()[0] == (
        "error: line 1, column 20: no place is named 'dok'; did you mean 'dock'?"
    )


def test_a_missing_knowledge_base_is_exit_2(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    missing = tmp_path / "none.db"
    code, _, err = run(capsys, "--db", f"sqlite:///{missing}", "face x")
    assert code == 2 and err.startswith("error: no knowledge base at")
    assert not missing.exists()


def test_a_file_that_is_not_utf8_is_one_message_naming_the_byte(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    path = tmp_path / "latin1.goals"
    path.write_bytes("face bin\nplace caf\u00e9 at center\n".encode("latin-1"))
    code, out, err = run(capsys, "-f", str(path))
    assert (code, out) == (2, "")
    assert err == (
        f"error: the goals file {path} is not UTF-8 text: byte 0xe9 at offset 18 (line 2) "
        "cannot be decoded; save it as UTF-8\n"
    )


def test_a_missing_or_unreadable_file_is_one_message(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    missing = tmp_path / "none.goals"
    code, out, err = run(capsys, "-f", str(missing))
    assert (code, out) == (2, "")
    assert err == f"error: cannot read the goals file {missing}: No such file or directory\n"
    code, _, err = run(capsys, "-f", str(tmp_path))
    assert code == 2
    assert err == f"error: cannot read the goals file {tmp_path}: Is a directory\n"
