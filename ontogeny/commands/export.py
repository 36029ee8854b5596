"""``ontogeny export pddl``: the KB's learned actions as a PDDL domain, a goal as a PDDL problem."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from kb.store import DEFAULT_URL, KnowledgeBase
from ontogeny.options import DbOption, ScenarioOption, SeedOption, check_seed, out_dir


def register(app: typer.Typer) -> None:
    """Add the ``export`` group, with ``pddl`` in it, to ``app``."""
    export_app = typer.Typer(
        name="export", help="Write the KB for other tools: PDDL for planners.", no_args_is_help=True
    )

    @export_app.command()
    def pddl(
        db: DbOption = DEFAULT_URL,
        goal: Annotated[
            str | None,
            typer.Option(help='A goal sentence for problem.pddl: "place recycle-bin at center".'),
        ] = None,
        out: Annotated[Path, typer.Option(help="Folder for domain.pddl and problem.pddl.")] = Path(
            "out/pddl"
        ),
        solve: Annotated[
            bool,
            typer.Option(
                "--solve",
                help="Read the files with unified-planning and solve them with pyperplan; print "
                "the plan, each step mapped back to its learned action.",
            ),
        ] = False,
        scenario: ScenarioOption = "push",
        seed: SeedOption = 0,
        nearest: Annotated[
            bool,
            typer.Option(
                "--nearest", help="Bind the goal's object to the nearest tracker in view."
            ),
        ] = False,
        as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    ) -> None:
        """Write the learned actions and a goal as PDDL files.

        domain.pddl holds one operator per learned action (its context the precondition, its
        description the effect, over bands of the percepts between the learned thresholds);
        problem.pddl the objects and places the KB knows, the start as the robot perceives it in
        --scenario, and the goal. The files' comments say what the abstraction keeps and loses.
        """
        from ontogeny import pddl as export_pddl

        check_seed(seed)
        out_dir(out)
        with KnowledgeBase.open(db, create=False) as kb:
            written = export_pddl.export(
                kb, out, goal, scenario=scenario, seed=seed, nearest=nearest, source=db
            )
        steps = (
            export_pddl.solve(written.domain, written.problem, written.operators)
            if solve and written.goals
            else ()
        )
        if as_json:
            summary = {
                "domain": str(written.domain),
                "problem": str(written.problem),
                "operators": {name: str(a.description) for name, a in written.operators.items()},
                "goals": [str(g) for g in written.goals],
            }
            if solve:
                summary["plan"] = [
                    {
                        "operator": s.operator,
                        "arguments": list(s.arguments),
                        "action_id": s.action.id if s.action else None,
                        "description": str(s.action.description) if s.action else None,
                        "control_law": str(s.action.control_law) if s.action else None,
                    }
                    for s in steps
                ]
            typer.echo(json.dumps(summary))
            return
        typer.echo(
            f"wrote {written.domain} ({len(written.operators)} operators) and {written.problem}"
        )
        if solve and not written.goals:
            typer.echo("no --goal: nothing to solve")
        elif solve:
            typer.echo(f"plan ({len(steps)} steps, pyperplan through unified-planning):")
            for i, s in enumerate(steps, 1):
                typer.echo(f"  {i}. {s}")

    app.add_typer(export_app, name="export")
