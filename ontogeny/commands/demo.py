"""``ontogeny demo``: the whole job, end to end, on the built-in default scenario (issue 11).

1. perceive + learn: the robot babbles in the ``recycle-bin`` room (the experimenter puts a
   recycle bin in its view at t = 10 s); the run is perceived, scored and recorded in the KB.
2. concepts: in a fresh room each, the robot circles two recycle bins and two crates, makes
   their shapes, forms shape concepts (Eq 10, eta calibrated on them); the experimenter labels
   them from the simulator's truth (source ``truth``).
3. actions: babbling trials over processes; the actions learned (Figure 5) into the KB.
4. goal: ``place recycle-bin at center`` compiled against the KB's labels, bound to the tracker
   whose view matches the labelled concept's shape (``planner.ConceptBinder``, Eq 14), planned and
   executed in the ``push`` scenario; the trace printed and stored, a Figure-7-like picture.
5. ask: v_concepts, v_actions and v_plan_trace in SQL; the commands to try next.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from dsl import format_tree, parse
from kb.store import KnowledgeBase
from ontogeny.commands.goal import print_plans
from ontogeny.commands.perceive import perceive_run, print_summary
from ontogeny.demo_stages import (
    ACTION_MINUTES,
    CONCEPT_KINDS,
    CONCEPT_SECONDS,
    GOAL_SCENARIO,
    GOAL_TEXT,
    SQL_ACTIONS,
    SQL_CONCEPTS,
    SQL_TRACE,
    achieve_goal,
    learn_actions,
    learn_concepts,
    show_sql,
)
from ontogeny.experience import Experience
from ontogeny.learning import learn_run
from ontogeny.options import OptionError, SeedOption, check_seconds, check_seed, out_dir
from ontogeny.pictures.world import save_world

SCENARIO = "recycle-bin"
ROOM_CENTRE = (3.0, 2.0)
"""The true centre of the 6 x 4 m rooms of ``recycle-bin`` and ``push`` (the truth, for the report)."""
FIRST_DIST_SERIES = """
SELECT p.t, round(p.value, 3) AS dist
FROM percepts AS p JOIN trackers AS k ON k.id = p.tracker_id
WHERE p.run_id = :run AND k.number = (SELECT min(number) FROM trackers WHERE run_id = :run)
  AND p.name = 'dist'
ORDER BY p.t
"""


def run_demo(
    out: Path,
    seconds: float,
    seed: int,
    console: Console,
    db: str | None = None,
    *,
    kinds: Sequence[str] = CONCEPT_KINDS,
    minutes: float = ACTION_MINUTES,
    workers: int = 2,
    inspect_seconds: float = CONCEPT_SECONDS,
    goal_seconds: float | None = None,
) -> dict[str, object]:
    """Run the demo: pictures into ``out``, what it learns into the knowledge base ``db`` (default
    ``out/demo.db``; an existing one keeps what it holds); return what it found.

    Args:
        out: the pictures' folder.
        seconds: seconds of babbling in stage 1.
        seed: seeds every stage.
        console: where the stages print.
        db: the knowledge base's URL.
        kinds: the objects inspected for concepts (stage 2; the recycle bin must be one).
        minutes: simulated minutes of babbling trials for actions (stage 3).
        workers: processes for stages 2 and 3.
        inspect_seconds: the longest one inspection may take, simulated s.
        goal_seconds: the planner's bound on the goal, simulated s (default the planner's).
    """
    check_seconds(seconds)
    check_seed(seed)
    if "recycle-bin" not in kinds:
        raise OptionError(f"the demo's kinds must include recycle-bin, actual value: {list(kinds)}")
    if minutes <= 0 or not math.isfinite(minutes):
        raise OptionError(f"--minutes must be a positive number, actual value: {minutes}")
    if workers < 1:
        raise OptionError(f"--workers must be at least 1, actual value: {workers}")
    out_dir(out)
    url = db or f"sqlite:///{out / 'demo.db'}"
    clock = time.perf_counter()
    found: dict[str, object] = {}

    stage_s: dict[str, float] = {}
    found["stage_s"] = stage_s

    def done(stage: str, line: str) -> None:
        stage_s[f"{len(stage_s) + 1}"] = round(
            time.perf_counter() - clock - sum(stage_s.values()), 2
        )
        console.print(
            f"[bold green]{stage}[/] {line} [dim]({time.perf_counter() - clock:.0f} s)[/]"
        )

    console.rule(
        f"[bold]1. perceive + learn[/]: {seconds:g} s of motor babbling in '{SCENARIO}' (seed {seed})"
    )
    summary = perceive_run(SCENARIO, seconds, seed, None, out, progress=False)
    print_summary(summary, console)
    experience = Experience.in_world(SCENARIO, seed=seed)
    with KnowledgeBase.open(url) as kb:
        learned = learn_run(kb, experience, seconds, console=console)
        world = experience.world
        assert world is not None  # a scenario run has a simulator
        picture = save_world(
            out / "demo-world.png", world.truth(), world.scenario, world.frame.scan
        )
        columns, rows = kb.query(FIRST_DIST_SERIES, {"run": learned["run"]})
        found["perceive"], found["learn"], found["rows"] = summary, learned, rows
        done(
            "found:",
            f"run {learned['run']}: {learned['ticks']} ticks, {learned['trackers']} trackers, "
            f"{learned['percept_rows']} percept rows -> {url}; the world: {picture}",
        )

        console.rule(f"[bold]2. concepts[/]: inspect {', '.join(kinds)}; shapes, concepts, labels")
        console.print(
            f"the robot circles each of {', '.join(kinds)} (a fresh room each time), makes its "
            "shape (Eq 9-12) and forms shape concepts (Eq 10); the experimenter names them"
        )
        concepts, binder = learn_concepts(
            kb, out, seed=seed, kinds=kinds, workers=workers, max_seconds=inspect_seconds,
            console=console,
        )  # fmt: skip
        found["concepts"] = concepts
        console.print(
            f"shape distances d (Eq 13): {concepts['distances']}; eta {concepts['eta']:.3g} "
            f"({concepts['eta_rule']}); "
            f"labels from the simulator's truth (source 'truth', the experimenter's word)"
        )
        if concepts["failed"]:
            console.print(f"no shape made for: {concepts['failed']}")
        done(
            "found:",
            f"{concepts['shapes']} shapes, {concepts['concepts']} concepts, labelled "
            + ", ".join(f"{n} = concept {c}" for n, c in concepts["labels"].items())
            + f" (source truth); picture {concepts['picture']}",
        )

        console.rule(f"[bold]3. actions[/]: learned from {minutes:g} simulated minutes of babbling")
        console.print(
            f"babbling trials over {workers} processes, each a new configuration with an object "
            "near the robot; the actions learned, in the paper's notation (Figure 5):"
        )
        actions = learn_actions(
            kb, out, seed=seed, minutes=minutes, workers=workers, console=console
        )
        found["actions"] = actions
        for k, text in enumerate(actions["actions"], start=1):
            lines = str(text).splitlines()
            console.print(f"  {k}. " + "\n     ".join(lines), highlight=False)
        for line in actions["dropped"]:
            console.print(f"  [dim]dropped: {line}[/]")
        got = [name for name, ok in actions["found"].items() if ok]
        done(
            "found:",
            f"{len(actions['actions'])} actions ({len(got)} of Figure 5's {len(actions['found'])} "
            f"expected: {', '.join(got) or 'none'}) from {actions['trials']} trials; "
            f"picture {actions['picture']}",
        )

        console.rule(f"[bold]4. goal[/]: \"{GOAL_TEXT}\" in the '{GOAL_SCENARIO}' scenario")
        if "recycle-bin" not in getattr(binder, "labels", {}):
            console.print(
                "no concept is labelled recycle-bin (its inspection made no shape): the goal's "
                "name cannot be bound"
            )
        console.print(format_tree(parse(GOAL_TEXT)))
        goal, run = achieve_goal(kb, out, binder, seed=seed, seconds=goal_seconds)
        found["goal"] = goal
        print_plans(console, run)
        console.print(
            f"binding: {goal['binding']} ({type(binder).__name__}, the binder `ontogeny goal` "
            "chooses on this KB)",
            highlight=False,
        )
        target = goal["goal_xy"]
        truth = goal.get("truth") or {}
        if target is not None and truth.get("object_xy") is not None:
            x, y = truth["object_xy"]
            console.print(
                f"center = ({target[0]:.2f}, {target[1]:.2f}): the place 'center' the robot learned "
                f"in stage 1 (its map's free space); the simulator's truth (evaluation only): the "
                f"bin's centre ended at ({x:.2f}, {y:.2f}), {math.dist((x, y), target):.3f} m from "
                f"it and {math.dist((x, y), ROOM_CENTRE):.3f} m from the room's true centre "
                f"{ROOM_CENTRE}",
                highlight=False,
            )
        done(
            "found:",
            f"{goal['status']}: {goal['reason']} ({goal['sim_s']:.1f} simulated s, "
            f"{goal['replans']} replans); plan {goal['plan_id']}; picture {goal['pictures'][-1]}",
        )

        console.rule("[bold]5. ask[/]: the knowledge base in SQL")
        show_sql(kb, console, SQL_CONCEPTS, {})
        show_sql(kb, console, SQL_ACTIONS, {"run": actions["run"]})
        found["trace_rows"] = show_sql(kb, console, SQL_TRACE, {"plan": goal["plan_id"]}, limit=15)
    stage_s["5"] = round(time.perf_counter() - clock - sum(stage_s.values()), 2)
    console.rule("done")
    console.print(
        f"{time.perf_counter() - clock:.0f} s; pictures in {out}/, knowledge base {url}: try\n"
        f'  ontogeny sql --db {url} "SELECT * FROM v_concepts"\n'
        f'  ontogeny sql --db {url} "SELECT * FROM v_actions"\n'
        f"  ontogeny trace {goal['plan_id']} --db {url}\n"
        f'  ontogeny goal "face recycle-bin" --db {url}'
    )
    found["goals"] = [str(r.plan.goal) for r in run.results]
    found["binder"] = binder
    return found


def register(app: typer.Typer) -> None:
    """Add ``demo`` to ``app``."""

    @app.command()
    def demo(
        out: Annotated[Path, typer.Option(help="Folder for the pictures and the KB.")] = Path(
            "out"
        ),
        seconds: Annotated[float, typer.Option(help="Seconds of babbling in stage 1.")] = 30.0,
        seed: SeedOption = 0,
        db: Annotated[
            str | None,
            typer.Option(help="The knowledge base (any SQLAlchemy URL) \\[default: OUT/demo.db]."),
        ] = None,
        minutes: Annotated[
            float, typer.Option(help="Simulated minutes of babbling trials for actions (stage 3).")
        ] = ACTION_MINUTES,
        workers: Annotated[int, typer.Option(help="Processes for stages 2 and 3.")] = 2,
    ) -> None:
        """The whole job, end to end, on the default scenario.

        Perceive, learn concepts and actions, label, plan a goal, trace, show it in SQL.
        """
        run_demo(out, seconds, seed, Console(), db, minutes=minutes, workers=workers)
