"""``ontogeny goal TEXT``: compile a goal against the KB, bind, plan, act in the simulator, show and store the trace."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from kb.errors import OntogenyError
from kb.store import DEFAULT_URL, KnowledgeBase
from ontogeny.options import DbOption, OutOption, ScenarioOption, SeedOption, check_seed, out_dir
from ontogeny.pictures.plan import draw_plan
from ontogeny.planning import ACTION_SETS, GoalRun, run_goal
from planner.trace import tree
from sim.scenario import load_scenario


def print_plans(console: Console, run: GoalRun) -> None:
    """Print each plan of ``run`` as its explanation tree, titled with its id, goal and outcome."""
    for plan_id, result in zip(run.plan_ids, run.results, strict=True):
        title = f"[bold]plan {plan_id}: {result.plan.goal}[/] -> {result.outcome}"
        console.print(tree(result.plan, title=title))


def register(app: typer.Typer) -> None:
    """Add ``goal`` to ``app``."""

    @app.command()
    def goal(
        text: Annotated[str, typer.Argument(help='A goal: "place recycle-bin at center".')],
        scenario: ScenarioOption = "push",
        seed: SeedOption = 0,
        db: DbOption = DEFAULT_URL,
        as_json: Annotated[
            bool, typer.Option("--json", help="Print the outcome as one JSON object.")
        ] = False,
        actions: Annotated[
            str | None,
            typer.Option(
                help=f"Plan with a hand-made action set instead of the KB's learned actions: {', '.join(sorted(ACTION_SETS))} "
                "(Figure 5's, labelled so in the output)."
            ),
        ] = None,
        nearest: Annotated[
            bool,
            typer.Option(
                "--nearest",
                help="Bind the goal's object to the nearest tracker in view, the stand-in (on a KB "
                "without concepts, names unchecked, as with --actions). Without it, a KB with "
                "labelled concepts binds by concept shape (Eq 14's match).",
            ),
        ] = False,
        out: OutOption = Path("out"),
        picture: Annotated[
            bool, typer.Option(help="Draw the plan like Figure 7 into --out.")
        ] = True,
    ) -> None:
        """Bind, plan and act out a goal in the simulator; the trace.

        Compile TEXT against the KB's labels, bind, plan, execute in the simulator, print the
        trace, store it.
        """
        check_seed(seed)
        sc = load_scenario(scenario)
        if picture:
            out_dir(out)
        with KnowledgeBase.open(db) as kb:
            try:
                run = run_goal(
                    text, scenario=sc, seed=seed, kb=kb, actions=actions, nearest=nearest
                )
            except OntogenyError as error:
                if not as_json:
                    raise
                # A goal that does not compile (an unknown name, a point outside the room) is
                # refused: with --json, scripts read that as JSON too (and the status is 2).
                typer.echo(json.dumps({
                    "status": "refused", "reason": str(error), "error": type(error).__name__,
                    "plan_id": None, "steps": [], "sim_s": 0.0, "goal": text,
                }))  # fmt: skip
                print(f"error: {error}", file=sys.stderr)
                raise typer.Exit(2) from None
        summary = run.summary()
        if picture:
            for plan_id, result in zip(run.plan_ids, run.results, strict=True):
                name = f"plan-{plan_id}.png" if plan_id is not None else "plan.png"
                path = draw_plan(result.plan, out / name, scenario=sc, truth_path=run.truth_path)
                summary.setdefault("pictures", []).append(str(path))
        if as_json:
            typer.echo(json.dumps(summary, default=str))
            return
        console = Console()
        console.print(f"[dim]actions: {run.actions}[/]")
        print_plans(console, run)
        console.print(
            f"{summary['status']}: {summary['reason']} ({summary['sim_s']:.1f} simulated s, "
            f"{summary['replans']} replans); stored as plan {summary['plan_id']} in {db}"
        )
        for path in summary.get("pictures", []):
            console.print(f"picture: {path}")
