"""``ontogeny trace N``: the explanation trace of plan N, as a tree, as JSON, or drawn like Figure 7."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from kb.store import DEFAULT_URL, KnowledgeBase
from ontogeny.options import DbOption, OptionError, out_dir
from ontogeny.pictures.plan import draw_plan
from planner.trace import as_json, tree
from sim.errors import SimError
from sim.scenario import load_scenario


def register(app: typer.Typer) -> None:
    """Add ``trace`` to ``app``."""

    @app.command()
    def trace(
        plan_id: Annotated[int, typer.Argument(help="The plan's id (ontogeny goal prints it).")],
        db: DbOption = DEFAULT_URL,
        json_: Annotated[
            bool, typer.Option("--json", help="Print the trace as one JSON object.")
        ] = False,
        out: Annotated[
            Path | None, typer.Option(help="Also draw it like Figure 7: a PNG in this folder.")
        ] = None,
    ) -> None:
        """Print a plan's explanation trace (tree, JSON or PNG).

        The trace of plan PLAN_ID: why each action, each check, each replan.
        """
        if plan_id < 1:
            raise OptionError(f"PLAN_ID must be a positive plan id, actual value: {plan_id}")
        with KnowledgeBase.open(db, create=False) as kb:
            plan = kb.plan(plan_id)
        if json_:
            typer.echo(json.dumps(as_json(plan), default=str))
        else:
            Console().print(tree(plan))
        if out is not None:
            out_dir(out)
            name = plan.steps[0].data.get("scenario") if plan.steps else None
            try:
                scenario = load_scenario(str(name)) if name else None
            except SimError:
                scenario = None
            path = draw_plan(plan, out / f"trace-{plan_id}.png", scenario=scenario)
            if not json_:
                Console().print(f"picture: {path}")
