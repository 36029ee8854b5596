"""``ontogeny demo``: everything that exists, end to end, on the built-in default scenario.

The robot babbles in the ``recycle-bin`` room, where the experimenter puts a recycle bin in its
view at t = 10 s. The demo draws the world, perceives the run (map, localization, the bin's
tracker and percepts, scored against the simulator's truth), records it in a knowledge base,
asks that knowledge base the question a person would ask first (how far was the bin, tick by
tick?), and reads a goal in the goal language against what the knowledge base knows.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from dsl import Names, compile_goals, format_tree, parse
from kb.errors import UnknownNameError
from kb.store import KnowledgeBase
from ontogeny.commands.perceive import perceive_run, print_summary
from ontogeny.experience import Experience
from ontogeny.learning import learn_run
from ontogeny.options import SeedOption, check_seconds, check_seed, out_dir
from ontogeny.pictures.world import save_world

SCENARIO = "recycle-bin"
GOAL = (
    "face the recycle-bin then approach the recycle-bin within 0.5 m; place recycle-bin at center"
)
FIRST_DIST_SERIES = """
SELECT p.t, round(p.value, 3) AS dist
FROM percepts AS p JOIN trackers AS k ON k.id = p.tracker_id
WHERE p.run_id = :run AND k.number = (SELECT min(number) FROM trackers WHERE run_id = :run)
  AND p.name = 'dist'
ORDER BY p.t
"""


def run_demo(
    out: Path, seconds: float, seed: int, console: Console, db: str | None = None
) -> dict[str, object]:
    """Run the demo: pictures into ``out``, a new run into the knowledge base ``db`` (default
    ``out/demo.db``; an existing one keeps what it holds); return what it found."""
    check_seconds(seconds)
    check_seed(seed)
    out_dir(out)
    url = db or f"sqlite:///{out / 'demo.db'}"

    console.rule(f"1. perceive: {seconds:g} s of motor babbling in '{SCENARIO}' (seed {seed})")
    summary = perceive_run(SCENARIO, seconds, seed, None, out)
    print_summary(summary, console)

    console.rule("2. learn: the same experience, asserted into the knowledge base")
    experience = Experience.in_world(SCENARIO, seed=seed)
    with KnowledgeBase.open(url) as kb:
        learned = learn_run(kb, experience, seconds, console=console)
        world = experience.world
        assert world is not None  # a scenario run has a simulator
        picture = save_world(
            out / "demo-world.png", world.truth(), world.scenario, world.frame.scan
        )
        console.print(
            f"run {learned['run']}: {learned['ticks']} ticks, {learned['trackers']} trackers, "
            f"{learned['percept_rows']} percept rows in {learned['batches']} batches -> {url}"
        )
        console.print(f"the world at the end: {picture}")

        console.rule("3. ask: the first tracker's dist percept, tick by tick (SQL)")
        console.print(FIRST_DIST_SERIES.strip(), style="dim")
        columns, rows = kb.query(FIRST_DIST_SERIES, {"run": learned["run"]})
        table = Table(*columns, caption=f"{len(rows)} rows, first and last 5 shown")
        for row in rows[:5] + rows[-5:] if len(rows) > 10 else rows:
            table.add_row(*(f"{v:g}" for v in row))
        console.print(table)

        console.rule("4. tell: a goal in the goal language, checked against the knowledge base")
        names = Names.from_knowledge_base(kb)
        script = parse(GOAL)
        console.print(f'"{GOAL}"')
        console.print(format_tree(script))
        try:
            goals = compile_goals(script, names)
        except UnknownNameError as error:
            # Shape concepts and their labels are the next wave: until the robot has formed a
            # concept and the experimenter has named it, the knowledge base says so, and the
            # goals stay symbolic (the planner will bind the label to a tracker).
            console.print(f"checked against the KB: {str(error).splitlines()[0]}")
            console.print("compiled symbolically instead (center: the default room's centre):")
            goals = compile_goals(script)
        for goal in goals:
            console.print(f"  -> {goal}")
    console.rule("done")
    console.print(f"pictures in {out}/, knowledge base {url}: try")
    console.print(f'  ontogeny sql --db {url} "SELECT * FROM v_trackers"')
    return {"perceive": summary, "learn": learned, "goals": [str(g) for g in goals], "rows": rows}


def register(app: typer.Typer) -> None:
    """Add ``demo`` to ``app``."""

    @app.command()
    def demo(
        out: Annotated[Path, typer.Option(help="Folder for the pictures and the KB.")] = Path(
            "out"
        ),
        seconds: Annotated[float, typer.Option(help="Seconds of babbling.")] = 60.0,
        seed: SeedOption = 0,
        db: Annotated[
            str | None,
            typer.Option(help="The knowledge base (any SQLAlchemy URL) [default: OUT/demo.db]."),
        ] = None,
    ) -> None:
        """Run every stage that exists on the default scenario and show what it learned."""
        run_demo(out, seconds, seed, Console(), db)
