"""``ontogeny eval tasks``: the paper's three tasks (Table 1) over many trials, beside the paper."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from ontogeny.executors import choose
from ontogeny.experiments.tasks import (
    BINDING_NAMES,
    PAPER,
    TASKS,
    UNITS,
    check_split,
    draw_tasks,
    run_tasks,
    summarise,
    world_seed,
)
from ontogeny.options import (
    AblateOption,
    AddressOption,
    ExecutorOption,
    OptionError,
    OutOption,
    SeedOption,
    check_seed,
    out_dir,
)
from planner.ablation import ENV as ABLATE_ENV
from planner.ablation import parse as parse_ablations

ACTION_CHOICES = ("paper", "learned")
"""What ``--actions`` may say: Figure 5's hand-made set, or actions learned first from babbling."""


def learn_for_tasks(seed: int, minutes: float, workers: int) -> tuple[list, dict]:
    """Learn the actions the tasks plan with from ``minutes`` of babbling trials (seed ``seed``).

    Raises:
        OptionError: the push action (loc(tau) dir[head(rho)]) was not learned, so push cannot be
            planned; the message says what was found.
    """
    from kb.ontology import Behaviour
    from ontogeny.experiments.actions import (
        TRIAL_SECONDS,
        expected_found,
        run_actions_experiment,
        specs_for,
    )

    total = len(specs_for(seed, minutes, TRIAL_SECONDS, 0.0))
    with Progress(
        TextColumn("babbling trials"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
        console=Console(stderr=True), transient=True,
    ) as progress:  # fmt: skip
        bar = progress.add_task("babble", total=total)
        (result,), _wall = run_actions_experiment(
            [seed],
            minutes=minutes,
            workers=workers,
            on_trial=lambda _r: progress.advance(bar),
            push_trials=0,  # the actions alone: push trials are judged, never learned from
        )
    found = expected_found(result.learning)
    if result.learning.find("loc", Behaviour.DIR) is None:
        raise OptionError(
            f"--actions learned: {minutes:g} simulated minutes of babbling (seed {seed}) learned no "
            f"push action (loc(tau) dir[head(rho)]); found: {found}; babble longer (--learn-minutes)"
        )
    chosen = [a.action for a in result.learning.actions]
    return chosen, {
        "described": f"learned: {len(chosen)} actions from {minutes:g} simulated minutes of babbling "
        f"(seed {seed}, loc(tau) by Eq 14)",
        "actions": [str(a) for a in chosen],
        "found": found,
    }


SUCCESS_RULE = (
    "success: the planner said succeeded and the simulator's truth meets the goal's own bound "
    "(face: true bearing within 90 +- 10; approach: true outline distance <= 1.0 m; push: true "
    "centre within 0.15 m of (3, 2)); a success the truth does not bear out is a false success, "
    "counted as a failure"
)


def _fmt(value: object, digits: int = 3) -> str:
    return (
        "-" if value is None else f"{value:.{digits}g}" if isinstance(value, float) else str(value)
    )


def register(eval_app: typer.Typer) -> None:
    """Add ``tasks`` to the ``eval`` group."""

    @eval_app.command()
    def tasks(
        trials: Annotated[int, typer.Option(help="Trials per task.")] = 10,
        task: Annotated[
            list[str] | None,
            typer.Option("--task", help=f"Only these tasks ({', '.join(TASKS)}); repeat it."),
        ] = None,
        seed: SeedOption = 0,
        workers: Annotated[
            int, typer.Option(help="Worker processes \\[default: the machine's cores].")
        ] = 0,
        nearest: Annotated[
            bool,
            typer.Option(
                "--nearest",
                help="Bind the bin to the nearest tracker in view (the stand-in) instead of by its "
                "concept's shape, which each worker learns first from one inspection occasion.",
            ),
        ] = False,
        actions: Annotated[
            str,
            typer.Option(
                "--actions",
                help="paper: Figure 5's actions, hand-made; learned: the actions the robot learns "
                "first from --learn-minutes of babbling trials (seed --seed, loc(tau) by Eq 14).",
            ),
        ] = "paper",
        learn_minutes: Annotated[
            float, typer.Option(help="Simulated minutes of babbling for --actions learned.")
        ] = 30.0,
        split: Annotated[
            str,
            typer.Option(
                help="test: start poses drawn anew per trial, never tuned on; dev: Figure 7's "
                "start, which the planner was tuned on."
            ),
        ] = "test",
        approach_slack: Annotated[
            float,
            typer.Option(
                help="m the approach's true distance may exceed the goal's and still count "
                "(0: none, as the goal states; printed when on)."
            ),
        ] = 0.0,
        out: OutOption = Path("out"),
        executor: ExecutorOption = "process",
        address: AddressOption = None,
        as_json: Annotated[
            bool, typer.Option("--json", help="Print tasks and paper as one JSON object.")
        ] = False,
        ablate: AblateOption = "",
    ) -> None:
        """Face, approach and push trials: Table 1.

        Face, approach and push from about Figure 7's start, the bin at a new heading each trial;
        error against the simulator's truth (with the robot's own percept error), time; Table 1 beside.

        The planner runs with Figure 5's hand-made actions (--actions paper) or with the actions the
        robot first learns from babbling (--actions learned, as `eval actions` does); the bin is bound by
        its concept's shape, learned once per worker from an inspection occasion and labelled from
        the simulator's truth (or, with --nearest, to the nearest tracker in view): the output says so.

        A trial succeeds only when the planner says so and the truth meets the goal's own bound;
        a success the truth does not bear out is counted as a failure (false_successes).
        """
        choose(executor, address)
        ablated = parse_ablations(ablate)
        os.environ[ABLATE_ENV] = ",".join(ablated)  # read by this process and its workers
        check_seed(seed)
        check_split(split)
        if not (0.0 <= approach_slack <= 1.0):
            raise OptionError(
                f"--approach-slack must be from 0 to 1 m, actual value: {approach_slack}"
            )
        if not 1 <= trials <= 10_000:
            raise OptionError(
                f"--trials must be a whole number from 1 to 10000, actual value: {trials}"
            )
        chosen = tuple(task or TASKS)
        bad = [t for t in chosen if t not in TASKS]
        if bad:
            raise OptionError(f"--task must be one of {', '.join(TASKS)}, actual value: {bad[0]!r}")
        workers = workers or os.cpu_count() or 1
        if workers < 1:
            raise OptionError(f"--workers must be positive, actual value: {workers}")
        if actions not in ACTION_CHOICES:
            raise OptionError(
                f"--actions must be one of {', '.join(ACTION_CHOICES)}, actual value: {actions!r}"
            )
        if not 0.5 <= learn_minutes <= 600:
            raise OptionError(
                f"--learn-minutes must be from 0.5 to 600, actual value: {learn_minutes}"
            )
        out_dir(out)
        planned_with: str | list = "paper"
        learned: dict = {}
        if actions == "learned":
            planned_with, learned = learn_for_tasks(seed, learn_minutes, workers)
        total = trials * len(chosen)
        with Progress(
            TextColumn("trials"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[last]}"),
            TimeElapsedColumn(), console=Console(stderr=True), transient=True,
        ) as progress:  # fmt: skip
            bar = progress.add_task("tasks", total=total, last="")

            def tick(row: dict) -> None:
                progress.update(
                    bar, advance=1, last=f"{row['task']} {row['trial']}: {row['outcome']}"
                )

            binding = "nearest" if nearest else "concept"
            rows = run_tasks(
                trials, tasks=chosen, seed=seed, workers=workers, progress=tick, binding=binding,
                actions=planned_with, split=split, approach_slack=approach_slack,
            )  # fmt: skip
        summary = summarise(rows)
        picture = draw_tasks(rows, summary, out / "eval-tasks.png")
        described = (
            learned["described"]
            if learned
            else "paper: Figure 5's actions, hand-made (not learned)"
        )
        actions = f"{described}; binding: {BINDING_NAMES[binding]}"
        slack = (
            f"approach slack ON: a true distance up to {approach_slack:g} m beyond the goal's "
            "counts as success (--approach-slack)"
            if approach_slack
            else ""
        )
        seeds = sorted(world_seed(split, i, seed) for i in range(trials))
        false_successes = sum(s["false_successes"] for s in summary.values())
        if as_json:
            typer.echo(json.dumps({"tasks": summary, "paper": {t: PAPER[t] for t in chosen},
                                   "actions": actions, "binding": binding, "picture": str(picture), "seed": seed,
                                   "split": split, "seeds": seeds, "false_successes": false_successes,
                                   "approach_slack_m": approach_slack, "approach_slack": slack, "success_rule": SUCCESS_RULE,
                                   "ablated": list(ablated),
                                   **({"learned_actions": learned["actions"], "learn_minutes": learn_minutes,
                                       "learn_found": learned["found"]} if learned else {})}))  # fmt: skip
            return
        table = Table(
            title=f"Table 1, reproduced: {trials} trials per task, {split} split (seed {seed}); "
            f"actions: {actions}"
        )
        for column in ("task", "successes", "false successes", "error (truth)", "percept error", "time (s)", "time median",
                       "paper: error", "paper: time"):  # fmt: skip
            table.add_column(column)
        for t, s in summary.items():
            p = PAPER[t]
            u = UNITS[t]
            table.add_row(
                t, f"{s['successes']}/{s['trials']}", str(s["false_successes"]), f"{_fmt(s['error_mean'])} {u} (sd {_fmt(s['error_sd'])})",
                f"{_fmt(s['percept_error_mean'])} {u}", f"{s['time_mean']:.1f} (sd {s['time_sd']:.1f})",
                f"{s['time_median']:.1f}", f"{p['error_mean']} {u} (sd {p['error_sd']})",
                f"{p['time_mean']} (sd {p['time_sd']})",
            )  # fmt: skip
        console = Console()
        console.print(table)
        console.print(SUCCESS_RULE)
        if slack:
            console.print(slack, style="bold yellow")
        console.print(f"picture: {picture}")
