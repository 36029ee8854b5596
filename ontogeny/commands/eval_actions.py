"""``ontogeny eval actions``: learn actions from babbling on several seeds, beside the paper's Figure 5."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from grounding.actions.action_data import EQ14
from kb.errors import UnknownNameError
from kb.store import DEFAULT_URL, KnowledgeBase
from ontogeny.executors import choose
from ontogeny.experiments.action_trials import LOC_SOURCES, PUSH_TRIALS, push_specs
from ontogeny.experiments.actions import (
    FIGURE_5,
    TRIAL_SECONDS,
    default_workers,
    delta_samples,
    learn_from_runs,
    run_actions_experiment,
    specs_for,
    store,
    summary,
)
from ontogeny.options import (
    AddressOption,
    DbOption,
    ExecutorOption,
    OptionError,
    OutOption,
    check_seed,
    out_dir,
)
from ontogeny.pictures.actions import deltas_record, save_deltas

MAX_SEEDS = 1000
MAX_MINUTES = 24 * 60.0


def _context_text(context: list[dict[str, Any]]) -> str:
    return ", ".join(f"{c['percept']} {c['relation']} {c['value']:g}" for c in context) or "(empty)"


def print_figure(result: dict[str, Any], console: Console | None = None) -> None:
    """The learned actions of the first seed beside Figure 5, the seeds' stability, pushability."""
    console = console or Console()
    paper = {(p["percept"], p["behaviour"]): p for p in FIGURE_5}
    table = Table(title=f"Learned actions (seed {result['seeds'][0]}) beside the paper's Figure 5")
    for column in ("description", "context", "control law", "U (mu0, mu1, mu2)", "Figure 5"):
        table.add_column(column)
    for a in result["actions"]:
        behaviour = "dir" if a["behaviour"].startswith("dir") else a["behaviour"]
        p = paper.get((a["percept"], behaviour))
        if a["percept"] == "loc":
            what = f"loc(tau) {a['behaviour']}(rho), ||d|| > {a['epsilon']:.3g}, e' = {a['epsilon_prime']:g}"
        else:
            sign = "d" if behaviour == "up" else "-d"
            what = f"{a['percept']}(tau) {behaviour}, {sign} > {a['epsilon']:.3g}"
        ours = f"drive {a['control']['drive']:g}, turn {a['control']['turn']:g}"
        figure = (
            f"{p['name']}: eps {p['epsilon']:g}; {_context_text(p['context'])}; "
            f"drive {p['control']['drive']:g}, turn {p['control']['turn']:g}"
            if p
            else "(not listed: a mirror)"
        )
        table.add_row(
            what,
            _context_text(a["context"]),
            ours,
            f"{a['utility']:.3f} ({a['precision']:.2f}, {a['recall']:.2f}, {a['repeatability']:.2f})",
            figure,
        )
    console.print(table)
    for d in result["dropped"]:
        console.print(f"not kept: {d['percept']} {d['behaviour']}: {d['reason']}")
    found = Table(
        title=f"Found on every one of {len(result['seeds'])} seeds: {100 * result['stable_share']:.0f} %"
    )
    found.add_column("expected action")
    found.add_column("share of seeds")
    for name, share in result["expected"].items():
        found.add_row(name, f"{100 * share:.0f} %")
    console.print(found)
    windows = result.get("window_targets", {})
    if windows:
        console.print(
            "seeds with an angle window containing 90: II "
            f"{100 * windows['II_angle_window_containing_90']:.0f} %, III "
            f"{100 * windows['III_angle_window_containing_90']:.0f} %; III's dist bound in "
            f"[0.2, 0.3] m: {100 * windows['III_dist_bound_in_0.2_0.3']:.0f} %"
        )
    push = Table(title=f"Pushability over push episodes (keyed by {result['pushability_key']})")
    for column in (
        "kind",
        "pushable (truth)",
        "push episodes",
        "moved share (perceived)",
        "95 % interval (Wilson)",
        "truly moved > eps (truth)",
    ):
        push.add_column(column)

    def pct(value: float | None) -> str:
        return "-" if value is None else f"{100 * value:.0f} %"

    for row in result["pushability"]:
        push.add_row(
            row["label"],
            "yes" if row["pushable_truth"] else "no",
            str(row["pushes"]),
            pct(row["moved_share"]),
            "-"
            if row.get("moved_share_ci95") is None
            else "{:.0f}-{:.0f} %".format(*(100 * v for v in row["moved_share_ci95"])),
            pct(row.get("true_moved_share")),
        )
    console.print(push)
    if result.get("pushability_note"):
        console.print(result["pushability_note"])
    console.print(
        f"{result['simulated_minutes']:g} simulated minutes per seed in {result['trials_per_seed']} "
        f"trials; collection {result['collect_realtime_factor']}x real time per core; learning "
        f"{result['learn_s']:.2f} s (worst seed); loc(tau) = {result['loc_source']}; "
        f"picture {result.get('png')}"
    )


def _run_ids(text: str) -> list[int]:
    try:
        ids = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise OptionError(
            f"--runs must be run ids separated by commas (e.g. 1,2), actual value: {text!r}"
        ) from None
    if not ids or any(i < 1 for i in ids):
        raise OptionError(f"--runs must name at least one run id >= 1, actual value: {text!r}")
    return ids


def _from_runs(text: str, db: str, as_json: bool) -> None:
    ids = _run_ids(text)
    with KnowledgeBase.open(db, create=False) as kb:
        known = {run.id for run in kb.runs()}
        missing = [i for i in ids if i not in known]
        if missing:
            raise UnknownNameError(
                f"no run {missing[0]} in the knowledge base at {db} (runs: "
                f"{', '.join(map(str, sorted(known))) or 'none'})"
            )
        result = learn_from_runs(kb, ids)
    if as_json:
        typer.echo(json.dumps(result))
        return
    console = Console()
    console.print(
        f"{len(result['actions'])} actions from runs {text} ({result['samples']} samples of "
        f"{result['steps']} babble steps, loc(tau) = {result['loc_source']}, "
        f"{result['learn_s']:.2f} s) -> {db}"
    )
    for a in result["actions"]:
        console.print(f"{a['text']}\nU = {a['utility']:.3f}\n")
    for d in result["dropped"]:
        console.print(f"not kept: {d['percept']} {d['behaviour']}: {d['reason']}")


def register(eval_app: typer.Typer) -> None:
    """Add ``actions`` to the ``eval`` group."""

    @eval_app.command("actions")
    def actions(
        seeds: Annotated[
            int, typer.Option(help="How many seeds (first-seed, first-seed + 1, ...).")
        ] = 5,
        first_seed: Annotated[int, typer.Option(help="The first seed.")] = 0,
        minutes: Annotated[
            float, typer.Option(help="Simulated minutes of babbling per seed.")
        ] = 30.0,
        trial_seconds: Annotated[
            float, typer.Option(help="Simulated seconds per trial (one configuration).")
        ] = TRIAL_SECONDS,
        workers: Annotated[
            int | None,
            typer.Option(help="Worker processes (default: the usable cores, at most 2)."),
        ] = None,
        db: DbOption = DEFAULT_URL,
        out: OutOption = Path("out"),
        as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
        executor: ExecutorOption = "process",
        address: AddressOption = None,
        runs: Annotated[
            str | None,
            typer.Option(
                help="Learn from these stored runs of --db instead (ids, comma-separated: "
                "runs recorded by 'ontogeny learn')."
            ),
        ] = None,
        loc_source: Annotated[
            str,
            typer.Option(
                help="loc(tau) in the trials: eq14 (shape matching to learned concepts) or "
                "snapshot-centre (the snapshot circle's centre, the stand-in)."
            ),
        ] = EQ14,
        push_trials: Annotated[
            int,
            typer.Option(
                help="Push trials per kind per seed (the object against the robot, which drives "
                "ahead): judged for pushability, not learned from; 0: none."
            ),
        ] = PUSH_TRIALS,
    ) -> None:
        """Learn actions from babbling, per seed: Figure 5.

        Babble in many configurations, learn actions per seed, print them beside Figure 5.
        """
        choose(executor, address)
        if runs is not None:
            _from_runs(runs, db, as_json)
            return
        if not 1 <= seeds <= MAX_SEEDS:
            raise OptionError(f"--seeds must be from 1 to {MAX_SEEDS}, actual value: {seeds}")
        check_seed(first_seed, "--first-seed")
        check_seed(first_seed + seeds - 1, "--first-seed + --seeds - 1")
        if not (0 < minutes <= MAX_MINUTES):
            raise OptionError(
                f"--minutes must be a positive number up to {MAX_MINUTES:g}, actual value: {minutes:g}"
            )
        if not (3.0 <= trial_seconds <= 600.0):
            raise OptionError(
                f"--trial-seconds must be from 3 (1 s looking, 1 s seeing, one step) to 600, "
                f"actual value: {trial_seconds:g}"
            )
        if loc_source not in LOC_SOURCES:
            raise OptionError(
                f"--loc-source must be one of {', '.join(LOC_SOURCES)}, actual value: {loc_source!r}"
            )
        if not 0 <= push_trials <= 100:
            raise OptionError(f"--push-trials must be from 0 to 100, actual value: {push_trials}")
        if workers is not None and workers < 1:
            raise OptionError(f"--workers must be a positive number, actual value: {workers}")
        folder = out_dir(out)
        n_workers = workers or default_workers()
        seed_list = list(range(first_seed, first_seed + seeds))
        total = sum(
            len(specs_for(s, minutes, trial_seconds, 0.0)) + len(push_specs(s, push_trials))
            for s in seed_list
        )
        with (
            KnowledgeBase.open(db) as kb,
            Progress(
                TextColumn("babbling trials"),
                BarColumn(),
                MofNCompleteColumn(),
                TimeRemainingColumn(),
                console=Console(stderr=True),
                transient=True,
                disable=as_json,
            ) as progress,
        ):
            task = progress.add_task("trials", total=total)
            results, wall = run_actions_experiment(
                seed_list,
                minutes=minutes,
                trial_seconds=trial_seconds,
                workers=n_workers,
                on_trial=lambda _r: progress.advance(task),
                loc_source=loc_source,
                push_trials=push_trials,
            )
            result = summary(
                results,
                minutes=minutes,
                trial_seconds=trial_seconds,
                workers=n_workers,
                wall_s=wall,
            )
            params = {
                "minutes": minutes,
                "trial_seconds": trial_seconds,
                "seeds": seed_list,
                "loc_source": loc_source,
                "push_trials": push_trials,
            }
            result["kb"] = [
                store(kb, r, params | deltas_record(delta_samples(r), r.learning.thresholds))
                for r in results
            ]
            result["db"] = db
        png = save_deltas(
            delta_samples(results[0]),
            results[0].learning.thresholds,
            folder / "actions_deltas.png",
            title=f"delta over 1 s babble steps, seed {seed_list[0]}, {minutes:g} min "
            f"({results[0].learning.samples} samples)",
        )
        result["png"] = str(png)
        if as_json:
            typer.echo(json.dumps(result))
        else:
            print_figure(result)
