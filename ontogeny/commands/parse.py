"""``ontogeny parse``: parse goal sentences, print their syntax tree and the percept goals they compile to."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from dsl import Names
from kb.errors import OntogenyError
from kb.ontology import PerceptGoal


def read_goals_file(path: Path) -> str:
    """The text of a goals file, which must exist and be UTF-8.

    Raises:
        OntogenyError: the file cannot be read, or a byte of it is not UTF-8 (its offset and line).
    """
    try:
        data = path.read_bytes()
    except OSError as error:
        reason = error.strerror or type(error).__name__
        raise OntogenyError(f"cannot read the goals file {path}: {reason}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        line = data.count(b"\n", 0, error.start) + 1
        raise OntogenyError(
            f"the goals file {path} is not UTF-8 text: byte 0x{data[error.start]:02x} at offset "
            f"{error.start} (line {line}) cannot be decoded; save it as UTF-8"
        ) from None


def goal_to_json(goal: PerceptGoal) -> dict[str, object]:
    """A goal as the JSON object ``--json`` prints (a point target as [x, y])."""
    target = list(goal.target) if isinstance(goal.target, tuple) else goal.target
    return {
        "subject": goal.subject,
        "subject_kind": goal.subject_kind,
        "percept": goal.percept,
        "relation": goal.relation,
        "target": target,
        "tolerance": goal.tolerance,
    }


def names_from_db(url: str) -> Names:
    """The labels, places and concept ids a knowledge base knows (it must exist)."""
    from kb.store import KnowledgeBase

    with KnowledgeBase.open(url, create=False) as kb:
        return Names.from_knowledge_base(kb)


def register(app: typer.Typer) -> None:
    """Add this module's commands to ``app``."""

    @app.command("parse")
    def parse_command(
        text: Annotated[
            str | None, typer.Argument(help="Goal sentences, e.g. 'place recycle-bin at center'.")
        ] = None,
        file: Annotated[
            Path | None,
            typer.Option("-f", "--file", help="Read the sentences from a file (UTF-8)."),
        ] = None,
        db: Annotated[
            str | None,
            typer.Option("--db", help="Check names against this knowledge base (SQLAlchemy URL)."),
        ] = None,
        as_json: Annotated[
            bool, typer.Option("--json", help="Print only the goals, as a JSON list.")
        ] = False,
    ) -> None:
        """Parse goal sentences: syntax tree and percept goals.

        Print the syntax tree and the compiled percept goals of each sentence.
        """
        from dsl import compile_sentences, format_tree, parse

        if (text is None) == (file is None):
            raise typer.BadParameter("give the sentences as TEXT or with -f FILE (one of them)")
        source = text if file is None else read_goals_file(file)
        script = parse(source)
        names = names_from_db(db) if db is not None else None
        sentences = compile_sentences(script, names)
        if as_json:
            goals = [goal_to_json(g) for sentence in sentences for g in sentence]
            typer.echo(json.dumps(goals, indent=2))
            return
        typer.echo(format_tree(script))
        typer.echo("")
        typer.echo(
            "percept goals" + ("" if names is None else f" (names checked against {db})") + ":"
        )
        if not any(sentences):
            typer.echo("  (none)")
        for i, sentence in enumerate(sentences, start=1):
            for j, goal in enumerate(sentence):
                lead = f"{i}." if j == 0 else " " * len(str(i)) + "  then"
                typer.echo(f"  {lead} {goal}")
