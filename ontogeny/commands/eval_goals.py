"""``ontogeny eval goals``: the goal suite over rooms nobody tuned on, each goal judged by the truth."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from ontogeny.experiments.goals import (
    SPLITS,
    build_kb,
    describe_kb,
    draw_runs,
    load_suite,
    run_suite,
    suite_kinds,
    suite_path,
    summarise,
)
from ontogeny.options import AblateOption, OptionError, OutOption, out_dir
from planner.ablation import ENV as ABLATE_ENV
from planner.ablation import parse as parse_ablations


def register(eval_app: typer.Typer) -> None:
    """Add ``goals`` to the ``eval`` group."""

    @eval_app.command()
    def goals(
        split: Annotated[
            str, typer.Option(help="dev: the scenes to tune on; test: scenes never tuned on.")
        ] = "test",
        seeds: Annotated[int, typer.Option(help="Seeds per goal (the suite's first N).")] = 3,
        workers: Annotated[
            int, typer.Option(help="Worker processes \\[default: the machine's cores].")
        ] = 0,
        db: Annotated[
            str | None,
            typer.Option(
                "--db",
                help="Plan on this knowledge base (any SQLAlchemy URL) instead of building one "
                "first from the robot's own learning.",
            ),
        ] = None,
        suite: Annotated[
            Path | None,
            typer.Option(help="A suite file of your own instead of the split's built-in one."),
        ] = None,
        slack: Annotated[
            float,
            typer.Option(
                help="Widen every goal's bound by this (m; degrees for face) when judging."
            ),
        ] = 0.0,
        time_scale: Annotated[
            float,
            typer.Option(
                help="Scale each step's simulated time limit (face 30 s, approach 90, place 180)."
            ),
        ] = 1.0,
        learn_minutes: Annotated[
            float, typer.Option(help="Simulated minutes of babbling for the built KB's actions.")
        ] = 12.0,
        out: OutOption = Path("out"),
        as_json: Annotated[bool, typer.Option("--json", help="Print the figures as JSON.")] = False,
        ablate: AblateOption = "",
    ) -> None:
        """The goal suite: goals in other rooms, judged by the truth.

        Each goal of the split's suite (face, approach, place, two-step, out of view, look-alikes,
        goals to refuse) runs as `ontogeny goal` runs it, on --seeds seeds over processes, on a
        knowledge base built first from the robot's own learning (concepts by inspection, labelled
        from the simulator's truth; actions from babbling) or on --db. Success counts only what
        the goal states, against the truth, with no slack unless --slack says so.
        """
        started = time.perf_counter()
        if split not in SPLITS:
            raise OptionError(
                f"--split must be one of {', '.join(SPLITS)}, actual value: {split!r}"
            )
        if not 1 <= seeds <= 10:
            raise OptionError(f"--seeds must be from 1 to 10, actual value: {seeds}")
        workers = workers or os.cpu_count() or 1
        if workers < 1:
            raise OptionError(f"--workers must be positive, actual value: {workers}")
        if not (0.0 <= slack < 1e6):
            raise OptionError(f"--slack must be >= 0, actual value: {slack}")
        if not 0.05 <= time_scale <= 20:
            raise OptionError(f"--time-scale must be from 0.05 to 20, actual value: {time_scale}")
        if not 0.5 <= learn_minutes <= 600:
            raise OptionError(
                f"--learn-minutes must be from 0.5 to 600, actual value: {learn_minutes}"
            )
        ablated = parse_ablations(ablate)
        os.environ[ABLATE_ENV] = ",".join(ablated)  # read by this process and its workers
        chosen = load_suite(suite if suite is not None else suite_path(split))
        if len(chosen.seeds) < seeds:
            raise OptionError(
                f"--seeds must be at most the suite's {len(chosen.seeds)} seeds, actual value: {seeds}"
            )
        out_dir(out)
        err = Console(stderr=True)
        if db is None:
            path = (out / "goals-kb.db").resolve()
            path.unlink(missing_ok=True)
            url = f"sqlite:///{path}"
            kinds = suite_kinds([load_suite(suite_path(s)) for s in SPLITS] + [chosen])
            err.print(
                f"building the knowledge base {url}: concepts by inspecting {', '.join(kinds)} "
                f"(labelled from the simulator's truth), actions from {learn_minutes:g} simulated "
                "minutes of babbling"
            )
            kb = build_kb(url, out / "goals-kb", kinds, workers=workers, minutes=learn_minutes,
                          console=err)  # fmt: skip
        else:
            url = db
            kb = describe_kb(url)
        picked = chosen.seeds[:seeds]
        with Progress(
            TextColumn("goals"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[last]}"),
            TimeElapsedColumn(), console=err, transient=True,
        ) as progress:  # fmt: skip
            bar = progress.add_task("goals", total=len(chosen.goals) * len(picked), last="")

            def tick(row: dict) -> None:
                progress.update(
                    bar, advance=1, last=f"{row['sentence'][:40]} s{row['seed']}: {row['verdict']}"
                )

            rows = run_suite(chosen, url, seeds=picked, workers=workers, slack=slack,
                             scale=time_scale, progress=tick)  # fmt: skip
        figures = summarise(chosen, rows, picked)
        picture = draw_runs(chosen, rows, out / f"eval-goals-{chosen.split}.png")
        figures.update({
            "wall_s": round(time.perf_counter() - started, 1), "workers": workers, "slack": slack,
            "time_scale": time_scale, "kb": kb, "picture": str(picture),
            "ablated": list(ablated),
        })  # fmt: skip
        (out / f"eval-goals-{chosen.split}.json").write_text(
            json.dumps({**figures, "results": rows}, default=str)
        )
        if as_json:
            typer.echo(json.dumps({**figures, "results": rows}, default=str))
            return
        console = Console()
        table = Table(
            title=f"goal suite, {chosen.split} split: {figures['goals']} goals x {len(picked)} seeds "
            f"({', '.join(map(str, picked))}); success as stated, slack {slack:g}"
            + (f"; switched off: {', '.join(ablated)}" if ablated else "")
        )
        for column in ("category", "runs", "correct", "share"):
            table.add_column(column)
        for category, c in figures["by_category"].items():
            table.add_row(category, str(c["runs"]), str(c["correct"]), f"{c['success_share']:.0%}")
        console.print(table)
        console.print(
            f"meant to succeed: {figures['succeeded']}/{figures['should_succeed']} succeeded; "
            f"false successes {figures['false_successes']}; refusals: "
            f"{figures['correct_refusals']} correct, {figures['unclear_refusals']} unclear of "
            f"{figures['should_refuse']}; median {figures['sim_s_median']} simulated s a run; "
            f"{figures['wall_s']:.0f} s wall"
        )
        for goal in figures["per_goal"]:
            if goal["correct"] < goal["runs"]:
                console.print(
                    f"  [{goal['category']}] {goal['sentence']} ({goal['scene']}): "
                    f"{goal['correct']}/{goal['runs']}; {'; '.join(goal['reasons'])[:160]}"
                )
        console.print(f"picture: {picture}")
