"""The demo's later stages: concepts (inspect, form, label), actions (babble, learn), the goal, the SQL.

Each stage puts what it learned into the knowledge base and returns a plain summary; the
``ontogeny demo`` command (``ontogeny.commands.demo``) prints the rules and the one-line findings.
The experimenter's part (which object is which kind, for the labels; where things truly were,
for the pictures) reads the simulator; the robot's part (shapes, concepts, actions, binding,
planning) reads only its percepts.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from grounding.shapes.concepts import ETA_PAPER
from kb.ontology import Behaviour
from kb.store import KnowledgeBase
from ontogeny.experiments.classify import (
    ClassifyConfig,
    distance_matrix,
    run_occasions,
    same_vs_different,
    store_concepts,
)
from ontogeny.experiments.near_neighbours import ETA_LOOSE_TIMES, calibrate_rho, ratio_matrix
from ontogeny.planning import GoalRun, choose_binder, compile_against, run_goal
from planner import Binder, Budget, ConceptBinder
from sim.scenario import load_scenario

CONCEPT_KINDS = ("recycle-bin", "crate")
"""The objects the robot inspects in the demo (a fresh room each occasion)."""
CONCEPT_OCCASIONS = 2
"""Occasions per kind: two of a kind give the same-kind pairs eta is calibrated on."""
CONCEPT_SECONDS = 90.0
"""Simulated seconds an inspection may take at most (the experiment's is 150)."""
ACTION_MINUTES = 12.0
"""Simulated minutes of babbling trials the demo learns actions from (the eval's is 30). With 8,
seed 0's trials showed the push (loc dir) fewer than the 20 times an action needs, so on a fresh
knowledge base the demo's goal had no push to plan with; 12 finds all five of Figure 5's actions on
seeds 0-3 (34-57 push samples)."""
GOAL_SCENARIO = "push"
GOAL_TEXT = "place recycle-bin at center"

SQL_CONCEPTS = (
    "SELECT concept_id, labels, label_sources, members, round(eta, 4) AS eta FROM v_concepts"
)
SQL_ACTIONS = (
    "SELECT action_id, percept, behaviour, drive, turn, round(utility, 3) AS U FROM v_actions "
    "WHERE run_id = :run"
)
SQL_TRACE = (
    "SELECT step, depth, kind, substr(summary, 1, 70) AS summary FROM v_plan_trace "
    "WHERE plan_id = :plan ORDER BY path"
)


def progress_bar(console: Console) -> Progress:
    """A transient bar per stage on ``console``: description, bar, done/total, time."""
    return Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeElapsedColumn(),
        console=console,
        transient=True,
    )


def learn_concepts(
    kb: KnowledgeBase,
    out: Path,
    *,
    seed: int,
    kinds: Sequence[str] = CONCEPT_KINDS,
    workers: int = 2,
    occasions_per_kind: int = CONCEPT_OCCASIONS,
    max_seconds: float = CONCEPT_SECONDS,
    console: Console,
) -> tuple[dict[str, Any], Binder]:
    """Inspect ``occasions_per_kind`` objects of each kind, form shape concepts (Eq 10), label them
    from the truth.

    eta is calibrated as ``eval classify`` does (``same_vs_different``: Youden's J on same-kind
    against different-kind pairs of d), since the paper's 0.02 puts every pair of kinds within
    one concept on this project's normalisation of d; with no same-kind or no different-kind
    pair (an occasion made no shape) the paper's 0.02 is used, and said so. The concepts are
    formed by the ratio rule where rho can be calibrated the same way (``calibrate_rho`` on the
    pairs' inconsistency ratios): a member's ratio to the prototype within rho, its d within
    ``ETA_LOOSE_TIMES`` eta.

    Returns the stage's summary and the planner's binder of the KB's labelled shape concepts
    (``ontogeny.planning.choose_binder``: ``planner.ConceptBinder``, Eq 14, its prototypes rebuilt
    from the stored views; the nearest-tracker stand-in, which the trace names, when no concept
    could be labelled).
    """
    from ontogeny.pictures.shapes import save_shapes

    config = ClassifyConfig(
        kinds=tuple(kinds), occasions=occasions_per_kind, folds=2, seeds=(0,), seed=seed, workers=workers,
        max_seconds=max_seconds,
    )  # fmt: skip
    with progress_bar(console) as bar:
        task = bar.add_task("inspecting", total=len(kinds) * occasions_per_kind)

        def tick(stage: str, done: int, total: int) -> None:
            bar.update(task, completed=done, description=stage)

        occasions = run_occasions(config, tick)
    made = [o for o in occasions if o.shape is not None]
    failed = {f"{o.kind}#{o.occasion}": o.error for o in occasions if o.shape is None}
    matrix, _ = distance_matrix([o.shape for o in occasions], workers=1)
    kinds_made = [o.kind for o in made]
    pairs_of = {(a == b) for i, a in enumerate(kinds_made) for b in kinds_made[i + 1 :]}
    rho = math.inf
    if pairs_of == {True, False}:
        labels_of = [o.kind for o in occasions]
        calibrated = same_vs_different(matrix, labels_of)
        eta, eta_rule = float(calibrated["eta"]), "calibrated (Youden's J, as eval classify)"
        rho = calibrate_rho(matrix, ratio_matrix(matrix, [o.shape for o in occasions]), labels_of)
        if math.isfinite(rho):  # the ratio rule: eta a loose outer bound, the ratio decides
            eta, eta_rule = ETA_LOOSE_TIMES * eta, f"{eta_rule}, x{ETA_LOOSE_TIMES:g} beside rho"
    else:
        eta, eta_rule = ETA_PAPER, "the paper's (too few shapes to calibrate)"
    stored = store_concepts(kb, occasions, eta, matrix, rho)
    binder = choose_binder(kb)
    labels = dict(binder.labels) if isinstance(binder, ConceptBinder) else {}
    picture = save_shapes(
        {o.kind: [o.shape] for o in made},
        out / "demo-shapes.png",
        {o.kind: [o.truth] for o in made},
    )
    pairs = {
        f"{occasions[i].kind}#{occasions[i].occasion}~{occasions[j].kind}#{occasions[j].occasion}": round(
            float(matrix[i, j]), 4
        )
        for i in range(len(occasions))
        for j in range(i + 1, len(occasions))
        if math.isfinite(matrix[i, j])
    }
    return {
        "run": stored["run"],
        "kinds": list(kinds),
        "shapes": stored["shapes"],
        "concepts": stored["concepts"],
        "labels": labels,
        "label_source": "truth",
        "views": {f"{o.kind}#{o.occasion}": o.views for o in occasions},
        "failed": failed,
        "eta": eta,
        "eta_rule": eta_rule,
        "rho": rho if math.isfinite(rho) else None,
        "distances": pairs,
        "simulated_s": round(sum(o.seconds for o in occasions), 1),
        "picture": str(picture),
    }, binder


def learn_actions(
    kb: KnowledgeBase,
    out: Path,
    *,
    seed: int,
    minutes: float = ACTION_MINUTES,
    workers: int = 2,
    console: Console,
) -> dict[str, Any]:
    """Babble for ``minutes`` in trials over ``workers`` processes, learn the actions, store them."""
    from ontogeny.experiments.actions import (
        TRIAL_SECONDS,
        delta_samples,
        expected_found,
        run_actions_experiment,
        specs_for,
        store,
    )
    from ontogeny.pictures.actions import deltas_record, save_deltas

    total = len(specs_for(seed, minutes, TRIAL_SECONDS, 0.0))
    with progress_bar(console) as bar:
        task = bar.add_task("babbling trials", total=total)
        (result,), wall = run_actions_experiment(
            [seed],
            minutes=minutes,
            workers=workers,
            on_trial=lambda _r: bar.advance(task),
            push_trials=0,  # the demo's babbling alone, as its progress bar counts
        )
    params = {"minutes": minutes, "workers": workers, "source": "demo"}
    params |= deltas_record(delta_samples(result), result.learning.thresholds)
    ids = store(kb, result, params)
    picture = save_deltas(
        delta_samples(result),
        result.learning.thresholds,
        out / "demo-actions.png",
        f"{minutes:g} simulated minutes of babbling (seed {seed}): deltas and epsilon",
    )
    push = result.learning.find("loc", Behaviour.DIR)
    return {
        "run": ids["run"],
        "action_ids": ids["actions"],
        "actions": [str(a.action) for a in result.learning.actions],
        "found": expected_found(result.learning),
        "dropped": [f"{d.percept} {d.behaviour}: {d.reason}" for d in result.learning.dropped],
        "pushability": [
            {"subject": str(r.subject), "pushes": r.pushes, "moved": r.moved}
            for r in result.pushability
        ],
        "push_found": push is not None,
        "trials": result.trials,
        "simulated_s": round(result.simulated_s, 1),
        "collect_wall_s": round(wall, 1),
        "picture": str(picture),
    }


def achieve_goal(
    kb: KnowledgeBase,
    out: Path,
    binder: Binder | None,
    *,
    seed: int,
    text: str = GOAL_TEXT,
    scenario: str = GOAL_SCENARIO,
    seconds: float | None = None,
) -> tuple[dict[str, Any], GoalRun]:
    """Compile ``text`` against the KB, bind by concept, plan and act in ``scenario``, draw it.

    ``seconds``: the planner's time bound (simulated; default ``planner.Budget``'s).
    """
    from ontogeny.pictures.plan import draw_plan

    sc = load_scenario(scenario)
    budget = Budget() if seconds is None else Budget(seconds=seconds)
    goals = compile_against(kb, text, sc, hand_made=False)
    run = run_goal(text, scenario=sc, seed=seed, kb=kb, binder=binder, budget=budget, goals=goals)
    summary = run.summary()
    pictures = []
    for plan_id, result in zip(run.plan_ids, run.results, strict=True):
        pictures.append(
            str(
                draw_plan(
                    result.plan,
                    out / f"demo-plan-{plan_id}.png",
                    scenario=sc,
                    truth_path=run.truth_path,
                )
            )
        )
    summary["pictures"] = pictures
    points = [g.target for g in goals if g.percept == "loc" and isinstance(g.target, tuple)]
    summary["goal_xy"] = [float(v) for v in points[-1]] if points else None
    bind = next((s for s in run.last.plan.steps if s.kind == "bind"), None)
    summary["binding"] = bind.summary if bind is not None else None
    return summary, run


def show_sql(
    kb: KnowledgeBase, console: Console, sql: str, params: dict[str, Any], limit: int = 12
) -> int:
    """Print ``sql`` and its rows (the first ``limit``) as a table; return the row count."""
    console.print(escape(sql), style="dim")
    columns, rows = kb.query(sql, params)
    shown = rows[:limit]
    table = Table(
        *columns,
        caption=f"{len(rows)} rows" + (f", first {limit} shown" if len(rows) > limit else ""),
    )
    for row in shown:
        table.add_row(*(escape(str(v)) for v in row))  # dir[head(rho)] is text, not markup
    console.print(table)
    return len(rows)
