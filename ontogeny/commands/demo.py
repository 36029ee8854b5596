"""``ontogeny demo``: the user's own path, end to end, on the built-in default scenario.

It runs the commands a user runs, printing each one it stands for, so the README's quick start
and the demo are the same steps:

1. ``ontogeny learn --scenario recycle-bin --minutes M``: the robot's development in the room
   (``ontogeny.development``: map, babble, inspect the bin the experimenter puts down, its
   shape and concept, play at it, the actions, its pushability, the place center);
2. ``ontogeny label --from-truth``: the experimenter names the concepts from the simulator's
   truth (source ``truth``);
3. ``ontogeny goal "place recycle-bin at center" --scenario push``: in the same 6 x 4 m room
   with the bin put down elsewhere (the paper's Table 1 start, ``GOAL_SCENARIO``), compiled against the
   labels, bound by the concept's shape (Eq 14), planned with the learned actions, executed,
   the trace printed and stored, a Figure-7-like picture;
4. the knowledge base in SQL: v_concepts, v_actions, v_plan_trace.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console

from kb.ontology import Label
from kb.store import KnowledgeBase
from ontogeny.commands.goal import print_plans
from ontogeny.demo_stages import SQL_ACTIONS, SQL_CONCEPTS, SQL_TRACE, show_sql
from ontogeny.development import Development, console_progress, print_learned, truth_labels
from ontogeny.experience import Experience
from ontogeny.experiments.actions import default_workers
from ontogeny.options import (
    SeedOption,
    WorkersOption,
    check_minutes,
    check_seed,
    check_workers,
    out_dir,
)

SCENARIO = "recycle-bin"
MINUTES = 15.0
"""Simulated minutes of the demo's development (``ontogeny learn``'s default is 20)."""
GOAL_TEXT = "place recycle-bin at center"
GOAL_SCENARIO = "push"
"""Where the goal is given: the learning room (6 x 4 m, so the learned place center holds) with
the bin at the paper's Table 1 start. In ``recycle-bin`` itself the bin stands on the line from
the robot to center, and the push runs along the side walls with the bin hiding the far wall:
the planner's stall check (the static readings' motion) then sees no motion and stops the
approach as blocked, with the hand-made actions too."""
ROOM_CENTRE = (3.0, 2.0)
"""The true centre of the 6 x 4 m ``recycle-bin`` room (the truth, for the report)."""


def commands(url: str, out: Path, minutes: float, seed: int) -> list[str]:
    """The commands the demo stands for, in order (the README's quick start)."""
    return [
        f"ontogeny learn --scenario {SCENARIO} --minutes {minutes:g} --seed {seed} --db {url} "
        f"--out {out}",
        f"ontogeny label --from-truth --db {url}",
        f'ontogeny goal "{GOAL_TEXT}" --scenario {GOAL_SCENARIO} --seed {seed} --db {url} '
        f"--out {out}",
    ]


def run_demo(
    out: Path,
    seed: int,
    console: Console,
    db: str | None = None,
    *,
    minutes: float = MINUTES,
    goal_seconds: float | None = None,
    workers: int | None = None,
) -> dict[str, Any]:
    """Run the demo: pictures into ``out``, the ontology into ``db`` (default ``out/demo.db``;
    an existing one keeps what it holds and adds to it); return what it found.

    Args:
        out: the pictures' folder.
        seed: seeds every step.
        console: where the steps print.
        db: the knowledge base's URL.
        minutes: simulated minutes of the development.
        goal_seconds: the planner's bound on the goal, simulated s (default the planner's).
        workers: processes for the experimenter's trials (default: up to 2 cores).
    """
    from ontogeny.pictures.plan import draw_plan
    from ontogeny.planning import NothingLearnedError, run_goal
    from planner import Budget
    from sim.scenario import load_scenario

    check_seed(seed)
    check_minutes(minutes)
    out_dir(out)
    url = db or f"sqlite:///{out / 'demo.db'}"
    clock = time.perf_counter()
    found: dict[str, Any] = {"commands": commands(url, out, minutes, seed)}
    stage_s: dict[str, float] = {}
    found["stage_s"] = stage_s

    def step(k: int, title: str) -> None:
        console.rule(f"[bold]{k}. {title}[/]")
        if k <= 3:
            console.print(f"$ {found['commands'][k - 1]}", style="bold cyan", highlight=False)

    def done(k: int) -> None:
        stage_s[str(k)] = round(time.perf_counter() - clock - sum(stage_s.values()), 2)

    with KnowledgeBase.open(url) as kb:
        step(1, "learn: the robot's development in its world")
        experience = Experience.in_world(SCENARIO, seed=seed)
        with console_progress(console) as progress:
            development = Development(
                kb, experience, minutes, SCENARIO,
                say=lambda line: console.print(line, highlight=False),
                workers=workers or default_workers(), progress=progress,
            )  # fmt: skip
            learned = development.run()
        print_learned(console, kb, learned, out, url)
        found["learned"] = learned
        done(1)

        step(2, "label: the experimenter names the concepts from the truth")
        named, missing = truth_labels(kb)
        kb.assert_labels([Label(n, c, "truth") for c, n, _ in named])
        for c, n, why in named:
            console.print(f"concept {c} is labelled {n!r} (source: truth; {why})")
        for line in missing:
            console.print(f"not labelled: {line}")
        found["labels"] = {n: c for c, n, _ in named}
        done(2)

        step(3, f'goal: "{GOAL_TEXT}"')
        scenario = load_scenario(GOAL_SCENARIO)
        budget = Budget() if goal_seconds is None else Budget(seconds=goal_seconds)
        try:
            run = run_goal(GOAL_TEXT, scenario=scenario, seed=seed, kb=kb, budget=budget)
        except NothingLearnedError as refused:
            console.print(f"not planned: {refused}", highlight=False)
            found["goal"] = {"status": "not planned", "reason": str(refused), "plan_id": None}
            done(3)
            console.rule("done")
            found["wall_s"] = round(time.perf_counter() - clock, 1)
            return found
        print_plans(console, run)
        goal = run.summary()
        pictures = [
            str(draw_plan(r.plan, out / f"plan-{pid}.png", scenario=scenario, truth_path=run.truth_path))
            for pid, r in zip(run.plan_ids, run.results, strict=True)
        ]  # fmt: skip
        goal["pictures"] = pictures
        bind = next((s for s in run.last.plan.steps if s.kind == "bind"), None)
        goal["binding"] = bind.summary if bind is not None else None
        found["goal"] = goal
        truth = goal.get("truth") or {}
        center = next((p.point for p in kb.places() if p.name == "center"), None)
        if center is not None and truth.get("object_xy") is not None:
            x, y = truth["object_xy"]
            console.print(
                f"center = ({center[0]:.2f}, {center[1]:.2f}), the place the robot learned; the "
                f"simulator's truth (evaluation only): the bin ended at ({x:.2f}, {y:.2f}), "
                f"{math.dist((x, y), center):.3f} m from it and "
                f"{math.dist((x, y), ROOM_CENTRE):.3f} m from the room's true centre",
                highlight=False,
            )
        console.print(
            f"{goal['status']}: {goal['reason']} ({goal['sim_s']:.1f} simulated s); plan "
            f"{goal['plan_id']}; picture {pictures[-1] if pictures else 'none'}",
            highlight=False,
        )
        done(3)

        step(4, "ask: the knowledge base in SQL")
        show_sql(kb, console, SQL_CONCEPTS, {})
        show_sql(kb, console, SQL_ACTIONS, {"run": learned.get("actions_run") or 0})
        found["trace_rows"] = show_sql(kb, console, SQL_TRACE, {"plan": goal["plan_id"]}, limit=15)
        done(4)
    console.rule("done")
    console.print(
        f"{time.perf_counter() - clock:.0f} s; pictures in {out}/, knowledge base {url}: try\n"
        f'  ontogeny sql --db {url} "SELECT * FROM v_concepts"\n'
        f"  ontogeny trace {goal['plan_id']} --db {url}\n"
        f'  ontogeny goal "face recycle-bin" --scenario {GOAL_SCENARIO} --db {url}',
        highlight=False,
    )
    found["wall_s"] = round(time.perf_counter() - clock, 1)
    return found


def register(app: typer.Typer) -> None:
    """Add ``demo`` to ``app``."""

    @app.command()
    def demo(
        out: Annotated[Path, typer.Option(help="Folder for the pictures and the KB.")] = Path(
            "out"
        ),
        seed: SeedOption = 0,
        db: Annotated[
            str | None,
            typer.Option(help="The knowledge base (any SQLAlchemy URL) \\[default: OUT/demo.db]."),
        ] = None,
        minutes: Annotated[
            float, typer.Option(help="Simulated minutes of the robot's development.")
        ] = MINUTES,
        workers: WorkersOption = None,
    ) -> None:
        """The user's path, end to end, on the default scenario.

        Runs `learn`, `label --from-truth` and `goal`, printing each command it stands for,
        then shows the knowledge base in SQL.
        """
        check_workers(workers)
        run_demo(out, seed, Console(), db, minutes=minutes, workers=workers)
