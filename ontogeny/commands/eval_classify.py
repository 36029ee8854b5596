"""``ontogeny eval classify``: the paper's classification experiment (Figure 6), beside the paper."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from ontogeny.executors import choose
from ontogeny.experiments.classify import SPLITS, ClassifyConfig, run_classify, store_concepts
from ontogeny.options import (
    AddressOption,
    ExecutorOption,
    OptionError,
    OutOption,
    check_seed,
    out_dir,
)
from sim.objects import CATALOGUE, ObjectKind

QUICK_KINDS = ("box-small", "cylinder", "recycle-bin")
"""``--quick``: three kinds, two occasions each, two folds, one seed (a smoke run of ~20 s)."""


def own_kinds_of(scenario: Path | None, kinds_file: Path | None) -> tuple[ObjectKind, ...]:
    """The kinds of ``--scenario`` and ``--kinds-file`` (none when neither is given).

    Raises:
        ScenarioError: a file missing, not TOML, breaking a kind's rule, or defining no kind.
        OptionError: the two files define a kind of the same name.
    """
    from ontogeny.experiments.kinds_file import load_kinds

    own: list[ObjectKind] = []
    for path, as_scenario in ((scenario, True), (kinds_file, False)):
        if path is None:
            continue
        for kind in load_kinds(path, scenario=as_scenario):
            if any(k.name == kind.name for k in own):
                raise OptionError(
                    f"--scenario and --kinds-file must name their kinds apart, actual value: "
                    f"{kind.name!r} in both"
                )
            own.append(kind)
    return tuple(own)


def register(eval_app: typer.Typer) -> None:
    """Add ``classify`` to the ``eval`` group."""

    @eval_app.command()
    def classify(
        occasions: Annotated[int, typer.Option(help="Occasions per kind (fresh world each).")] = 5,
        folds: Annotated[int, typer.Option(help="Stratified cross-validation folds.")] = 5,
        seeds: Annotated[int, typer.Option(help="Cross-validation seeds (0 .. N-1).")] = 3,
        seed: Annotated[int, typer.Option(help="Seeds the occasions' worlds.")] = 0,
        split: Annotated[
            str,
            typer.Option(
                help="test: occasions from world seeds never tuned on; dev: the seeds the "
                "shape rules were tuned on."
            ),
        ] = "test",
        kinds: Annotated[
            str | None,
            typer.Option(help="Comma-separated kinds (catalogue or file) \\[default: all]."),
        ] = None,
        scenario: Annotated[
            Path | None,
            typer.Option(help="Also classify the \\[\\[kinds]] tables this scenario file defines."),
        ] = None,
        kinds_file: Annotated[
            Path | None,
            typer.Option(help="Also classify the kinds of a file of \\[\\[kinds]] tables only."),
        ] = None,
        with_catalogue: Annotated[
            bool,
            typer.Option(
                "--with-catalogue/--alone",
                help="The file's kinds beside the catalogue's, or alone.",
            ),
        ] = True,
        workers: Annotated[int, typer.Option(help="Processes for the trials.")] = 2,
        quick: Annotated[
            bool, typer.Option(help="A small run: 3 kinds x 2 occasions, 2 folds, 1 seed.")
        ] = False,
        as_json: Annotated[bool, typer.Option("--json", help="Print the result as JSON.")] = False,
        out: OutOption = Path("out"),
        executor: ExecutorOption = "process",
        address: AddressOption = None,
        db: Annotated[
            str | None,
            typer.Option(
                "--db",
                help="Also store the shapes, concepts, memberships and truth labels in this KB.",
            ),
        ] = None,
    ) -> None:
        """Shape concepts of every kind, cross-validated: Figure 6.

        Shapes of every kind on several occasions, concepts (Eq 10), instance-based CV.
        """
        choose(executor, address)
        check_seed(seed)
        own = own_kinds_of(scenario, kinds_file)
        known = {**(CATALOGUE if with_catalogue or not own else {}), **{k.name: k for k in own}}
        if split not in SPLITS:
            raise OptionError(
                f"--split must be one of {', '.join(SPLITS)}, actual value: {split!r}"
            )
        if seed >= 1 << 20:
            raise OptionError(
                f"--seed must be below 2**20 (so the splits' occasions stay apart), actual value: {seed}"
            )
        chosen = (
            tuple(sorted(k for k in known if k in CATALOGUE)) + tuple(k.name for k in own)
            if kinds is None
            else tuple(k.strip() for k in kinds.split(",") if k.strip())
        )
        unknown = [k for k in chosen if k not in known]
        if unknown:
            raise OptionError(
                f"--kinds must name catalogue kinds or the file's, actual value: "
                f"{unknown[0]!r}; known kinds: {', '.join(sorted(known))}"
            )
        if quick:
            chosen, occasions, folds, seeds = QUICK_KINDS, 2, 2, 1
            if own:  # the file's first kinds, beside one of the catalogue's
                chosen = tuple(k.name for k in own[:3])
                chosen += (QUICK_KINDS[0],) if with_catalogue or len(chosen) < 2 else ()
        if len(chosen) < 2:
            raise OptionError(f"--kinds must name at least 2 kinds, actual count: {len(chosen)}")
        for option, value, least in (
            ("--folds", folds, 2),
            ("--seeds", seeds, 1),
            ("--workers", workers, 1),
        ):
            if value < least:
                raise OptionError(f"{option} must be at least {least}, actual value: {value}")
        if occasions < folds:
            raise OptionError(
                f"--occasions must be at least --folds ({folds}) for stratified folds, "
                f"actual value: {occasions}"
            )
        folder = out_dir(out)
        config = ClassifyConfig(
            kinds=chosen,
            occasions=occasions,
            folds=folds,
            seeds=tuple(range(seeds)),
            seed=seed,
            workers=workers,
            own_kinds=own,
            split=split,
        )
        console = Console(stderr=True)
        bar = Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            TextColumn("{task.completed}/{task.total}"),
            TimeElapsedColumn(),
            console=console,
            transient=as_json,
        )
        tasks: dict[str, int] = {}

        def progress(stage: str, done: int, total: int) -> None:
            key = "distances" if stage == "distances" else "occasions"
            if not console.is_terminal:  # a log: a plain line per tenth
                if done == total or done % max(1, total // 10) == 0:
                    console.print(f"{key}: {done}/{total} ({stage})", highlight=False)
                return
            if key not in tasks:
                tasks[key] = bar.add_task(key, total=total)
            label = stage if key == "occasions" else "distances d(A, B), rows"
            bar.update(tasks[key], completed=done, description=label)

        with bar:
            result, occasion_list, matrix = run_classify(config, progress)
        roc = result.pop("_roc")
        import time

        from ontogeny.pictures.shapes import save_curve, save_distances, save_shapes

        drawn = time.perf_counter()

        by_kind: dict[str, list] = {k: [] for k in chosen}
        truths: dict[str, list] = {k: [] for k in chosen}
        for o in occasion_list:
            if o.shape is not None:
                by_kind[o.kind].append(o.shape)
                truths[o.kind].append(o.truth)
        pictures = {
            "figure6": str(save_curve(result, folder / "classify_figure6.png")),
            "figure4": str(
                save_shapes(
                    by_kind, folder / "classify_figure4_shapes.png", truths,
                    specs={k: config.spec(k) for k in chosen},
                )
            ),
            "distances": str(
                save_distances(
                    roc["same"], roc["different"], float(result["eta"]),  # type: ignore[arg-type]
                    float(result["eta_paper"]), folder / "classify_distances.png",  # type: ignore[arg-type]
                )
            ),
        }  # fmt: skip
        result["pictures"] = pictures
        result["stages"]["pictures"] = {"wall_s": time.perf_counter() - drawn}  # type: ignore[index]
        if db is not None:
            from kb.store import KnowledgeBase
            from ontogeny.experiments.near_neighbours import ETA_LOOSE_TIMES

            # the ratio rule, eta and rho over every occasion (the figures' are per fold)
            rho = float(result["ratio_rule_rho"])  # type: ignore[arg-type]
            eta = float(result["eta"]) * (ETA_LOOSE_TIMES if math.isfinite(rho) else 1.0)  # type: ignore[arg-type]
            with KnowledgeBase.open(db) as kb:
                result["kb"] = store_concepts(kb, occasion_list, eta, matrix, rho)  # type: ignore[arg-type]
                result["kb"].update({"eta": eta, "rho": rho if math.isfinite(rho) else None})  # type: ignore[union-attr]
        if as_json:
            print(json.dumps(result, indent=1, default=float))
            return
        _print(Console(), result)


def _print(console: Console, result: dict) -> None:
    table = Table(title="Classification accuracy (Figure 6), ours beside the paper's statements")
    for column in ("examples per kind", "accuracy", "sd", "n", "paper"):
        table.add_column(column)
    for row in result["curve"]:
        paper = "perfect learner: 100%" if row["examples_per_kind"] == 1 else ""
        table.add_row(
            str(row["examples_per_kind"]),
            f"{100 * row['accuracy_mean']:.1f}%",
            f"{100 * row['accuracy_sd']:.1f}",
            str(row["n"]),
            paper,
        )
    console.print(table)
    console.print(
        f"chance 1/{len(result['kinds'])} = {100 / len(result['kinds']):.1f}%; "
        f"{result['split']} split; same-vs-different AUC {result['same_vs_different_auc']:.4f}; "
        f"eta calibrated on the training folds alone (median {result['eta_train_median']:.3g}; "
        f"over every occasion {result['eta']:.3g}, for --db only; the paper's 0.02 puts {100 * result['eta_paper_rates']['different_within']:.0f}% "
        f"of different-kind pairs within it); novel kinds start new concepts in "
        f"{100 * result['novel_kind_new_concept_share']:.1f}%; d(A, B) median "
        f"{result['shape_distance_ms_median']:.1f} ms; {result['wall_s']:.0f} s"
    )
    for name, path in result["pictures"].items():
        console.print(f"{name}: {path}")
