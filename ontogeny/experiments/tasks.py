"""Table 1: the paper's three tasks (face, approach, push) over many trials, scored against the simulator's truth.

Each trial starts from about the paper's Figure 7 (the push scenario: the robot at (3.5, 1.2)
facing +y, the experimenter puts a recycle bin at (1.4, 3.2) at t = 3 s, 2.0 m from the goal
(3, 2)), the bin at a different heading each trial:

- face: the bin 46 degrees to the robot's left, 2.7 m away; goal |angle - 90| < 10.
- approach: the bin ahead (within 8 degrees, drawn per trial), dist 2.8 m; goal dist <= 1.0.
- push: the bin 2.0 m from (3, 2); goal ||loc(tau) - (3, 2)|| < 0.15.

Error and time as Table 1 defines them: the final distance from the goal value (face: |angle -
90| of the bin's true centre, degrees; approach: |true nearest distance - 1.0|, m; push: the true
centre's distance from (3, 2), m) and the time from the goal to the planner's end. The error is
measured against the simulator's truth, as the paper's experimenter verified it; the robot's own
percept error (its percept's distance from the goal value) is beside it. A trial succeeds when
the planner says so and the truth agrees. Trials run in worker processes, one seed each.

Binding (``binding="concept"``, the default): each worker first learns the recycle bin's concept
once, as the robot would, from one inspection occasion (``ontogeny.experiments.occasions``: the
robot circles a bin and makes its shape from its own views), stores it in an in-memory KB as a
concept and labels it ``recycle-bin`` from the simulator's truth (source ``truth``, as the paper's
experimenter names what the robot saw); the goal's label is then bound by that concept's shape
(``planner.ConceptBinder``) and loc(tau), head(tau) come from Eq 14. Every worker learns the same
occasion (its seed comes from the run's seed), so results do not depend on the number of workers.
``binding="nearest"`` keeps the stand-in (the nearest tracker in view; loc from the readings).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import as_completed
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from kb.ontology import Action, PerceptGoal
from ontogeny.executors import trial_pool
from planner import Budget
from sim.objects import CATALOGUE
from sim.scenario import Scenario, scenario_from_dict
from sim.sensors import Pose

TASKS = ("face", "approach", "push")
GOAL_XY = (3.0, 2.0)
BIN_XY = (1.4, 3.2)
ROBOT = Pose(3.5, 1.2, math.pi / 2)
PAPER: dict[str, dict[str, float | int | None]] = {
    "face": {"trials": 10, "successes": 10, "error_mean": 7.4, "error_sd": 3.0, "time_mean": 4.38, "time_sd": 0.51, "time_median": None},
    "approach": {"trials": 10, "successes": 10, "error_mean": 0.04, "error_sd": 0.02, "time_mean": 21.1, "time_sd": 5.7, "time_median": None},
    "push": {"trials": 10, "successes": 10, "error_mean": 0.09, "error_sd": 0.04, "time_mean": 258.0, "time_sd": 138.0, "time_median": None},
}  # fmt: skip
"""Table 1 of the paper, in the shape of ``tasks`` (its push row is "Move"; it gives no medians)."""
UNITS = {"face": "deg", "approach": "m", "push": "m"}
BUDGETS = {
    "face": Budget(seconds=30.0),
    "approach": Budget(seconds=60.0),
    "push": Budget(seconds=300.0),
}


def goal_of(task: str) -> PerceptGoal:
    """The task's percept goal, as the goal language compiles it."""
    if task == "face":
        return PerceptGoal("recycle-bin", "label", "angle", "within", 90.0, 10.0)
    if task == "approach":
        return PerceptGoal("recycle-bin", "label", "dist", "<=", 1.0)
    return PerceptGoal("recycle-bin", "label", "loc", "within", GOAL_XY, 0.15)


TEXT = {
    "face": "face recycle-bin",
    "approach": "approach recycle-bin",
    "push": "place recycle-bin at (3, 2)",
}


def scenario_for(task: str, trial: int, seed: int) -> Scenario:
    """The trial's scenario: Figure 7's start, the bin at a heading drawn from the trial's seed."""
    rng = np.random.default_rng([seed, trial, TASKS.index(task)])
    heading = float(rng.uniform(-math.pi, math.pi))
    robot = ROBOT
    if task == "approach":
        # The bin ahead (within 8 degrees), its nearest face 2.8 m from the laser.
        off = math.radians(float(rng.uniform(-8.0, 8.0)))
        bearing = math.atan2(BIN_XY[1] - ROBOT.y, BIN_XY[0] - ROBOT.x)
        towards = (BIN_XY[0] + math.cos(bearing + math.pi), BIN_XY[1] + math.sin(bearing + math.pi))
        d = 2.8 + 1.0 - _nearest(Pose(*BIN_XY, heading), towards)  # the outline's depth that way
        robot = Pose(
            BIN_XY[0] - d * math.cos(bearing), BIN_XY[1] - d * math.sin(bearing), bearing + off
        )
    data = {
        "description": f"Table 1's {task} task, trial {trial}: Figure 7's start, the bin at heading {heading:.2f} rad",
        "room": {"width": 6.0, "height": 4.0},
        "robot": {"x": robot.x, "y": robot.y, "theta": robot.theta},
        "objects": [{"name": "recycle-bin", "kind": "recycle-bin", "x": BIN_XY[0], "y": BIN_XY[1], "theta": heading, "present": False}],
        "events": [{"t": 3.0, "action": "place", "object": "recycle-bin"}],
    }  # fmt: skip
    return scenario_from_dict(data, f"<table 1 {task} {trial}>", name=f"table1-{task}-{trial}")


def _nearest(pose: Pose, point: tuple[float, float]) -> float:
    """The distance from ``point`` to the recycle bin's outline at ``pose`` (0 inside), m."""
    return outline_distance("recycle-bin", pose, point)


def outline_distance(kind: str, pose: Pose, point: tuple[float, float]) -> float:
    """The distance from a point to an object's outline at its true pose (evaluation only), m."""
    shape = CATALOGUE[kind]
    local = pose.to_local(np.array([point]))[0]
    best = math.inf
    for polygon in shape.polygons:
        pts = np.asarray(polygon)
        inside = True
        for a, b in zip(pts, np.roll(pts, -1, axis=0), strict=True):
            ab, ap = b - a, local - a
            s = min(1.0, max(0.0, float(ap @ ab) / float(ab @ ab)))
            best = min(best, float(np.hypot(*(ap - s * ab))))
            inside &= float(ab[0] * ap[1] - ab[1] * ap[0]) >= 0.0
        if inside:
            return 0.0
    for cx, cy, r in shape.circles:
        best = min(best, max(0.0, math.hypot(local[0] - cx, local[1] - cy) - r))
    return best


BINDINGS = ("concept", "nearest")
BINDING_NAMES = {
    "concept": "by the recycle bin's concept shape (Eq 14's match; learned once per worker from an "
    "inspection occasion, labelled from truth), loc(tau) and head(tau) by Eq 14",
    "nearest": "nearest tracker in view (stand-in), loc(tau) from the readings' centroid",
}
OCCASION_SEED = 7_331
"""Added to the run's seed: the inspection occasion the bin's concept is learned from."""


@cache
def bin_concept(seed: int = 0) -> tuple[dict[int, Any], dict[str, int]]:
    """The recycle bin's concept, learned once per process (module doc): (shapes, labels) for a
    ``planner.ConceptBinder``, read back from the in-memory KB it was stored in.

    Raises:
        ShapeError: the occasion made no shape.
    """
    from grounding.shapes.concepts import ETA_PAPER
    from kb.errors import ShapeError
    from kb.store import KnowledgeBase
    from ontogeny.experiments.classify import store_concepts
    from ontogeny.experiments.occasions import run_occasion
    from planner import ConceptBinder

    occasion = run_occasion("recycle-bin", 0, OCCASION_SEED + seed, pose_seconds=0.0)
    if occasion.shape is None:
        raise ShapeError(f"the recycle bin's inspection occasion made no shape: {occasion.error}")
    with KnowledgeBase.open("sqlite://") as kb:
        store_concepts(kb, [occasion], ETA_PAPER)
        binder = ConceptBinder.from_knowledge_base(kb)
    return dict(binder.shapes), dict(binder.labels)


def run_trial(
    task: str,
    trial: int,
    seed: int = 0,
    binding: str = "concept",
    actions: str | Sequence[Action] = "paper",
) -> dict[str, Any]:
    """One trial: the planner in a fresh world; its outcome and the errors against the truth.

    ``actions``: a hand-made set's name (``paper``: Figure 5's) or the learned actions to plan with.
    """
    from ontogeny.planning import run_goal  # in the worker
    from planner import ConceptBinder, NearestInView

    scenario = scenario_for(task, trial, seed)
    goal = goal_of(task)
    binder = ConceptBinder(*bin_concept(seed)) if binding == "concept" else NearestInView()
    run = run_goal(
        TEXT[task],
        scenario=scenario,
        seed=seed * 1000 + trial,
        actions=actions,
        budget=BUDGETS[task],
        goals=[goal],
        binder=binder,
    )
    result = run.last
    robot = Pose(*run.truth["robot_pose"])
    xy = run.truth["object_xy"]
    s = result.situation
    if task == "face":
        truth_value = (
            90.0 + math.degrees(math.atan2(*reversed(robot.relative(Pose(xy[0], xy[1], 0.0))[:2])))
            if xy
            else math.nan
        )
        error = abs(truth_value - 90.0)
        percept = s.percepts.get("angle")
        percept_error = abs(percept - 90.0) if percept is not None else math.nan
        holds = error < 10.0
    elif task == "approach":
        truth_value = (
            outline_distance("recycle-bin", _object_pose(run), (robot.x, robot.y))
            if xy
            else math.nan
        )
        error = abs(truth_value - 1.0)
        percept = s.percepts.get("dist")
        percept_error = abs(percept - 1.0) if percept is not None else math.nan
        holds = truth_value <= 1.0 + 0.02  # dist reads within 2 cm of the truth on 98% of ticks
    else:
        truth_value = math.dist(xy, GOAL_XY) if xy else math.nan
        error = truth_value
        percept_error = math.dist(s.loc, GOAL_XY) if s.loc is not None else math.nan
        holds = truth_value < 0.15
    return {
        "task": task,
        "trial": trial,
        "outcome": str(result.outcome),
        "reason": result.reason,
        "success": str(result.outcome) == "succeeded" and bool(holds),
        "error": error,
        "percept_error": percept_error,
        "time": result.seconds,
        "replans": result.replans,
        "bind": next((st.summary for st in result.plan.steps if st.kind == "bind"), ""),
        "segments": segment_seconds(result.plan.steps),
        "path": [[math.nan if v is None else v for v in r] for r in result.path],
        "truth_path": [list(r) for r in run.truth_path],
    }


SEGMENT_KINDS = {
    "run": "act",
    "navigate": "navigate",
    "dock": "dock",
    "back": "back away",
}
"""The first word of a segment's summary -> the kind its time is counted under."""


def segment_seconds(steps: Iterable[Any]) -> dict[str, float]:
    """Simulated seconds per kind of execution segment in a trace (act: the chosen action's control
    law; navigate, dock, back away: repositioning), the rest (looking, binding) as ``other``."""
    out = dict.fromkeys((*SEGMENT_KINDS.values(), "other"), 0.0)
    total = 0.0
    for st in steps:
        if st.kind == "goal":
            total = (st.t_end or 0.0) - (st.t_start or 0.0)
        if st.kind != "segment" or st.t_start is None or st.t_end is None:
            continue
        kind = SEGMENT_KINDS.get(st.summary.split(" ", 1)[0].rstrip(":"), "other")
        out[kind] += st.t_end - st.t_start
    out["other"] = max(0.0, total - sum(v for k, v in out.items() if k != "other"))
    return {k: round(v, 2) for k, v in out.items()}


def _object_pose(run: Any) -> Pose:
    """The bound object's true pose at the end (evaluation only)."""
    return Pose(*run.truth["object_xy"], run.truth["object_theta"])


def _sd(values: Sequence[float]) -> float:
    return statistics.stdev(values) if len(values) > 1 else 0.0


def summarise(trials: Iterable[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per task: trials, successes, error and time (mean, sd; time median), the percept error."""
    out: dict[str, dict[str, Any]] = {}
    by_task: dict[str, list[dict[str, Any]]] = {}
    for t in trials:
        by_task.setdefault(t["task"], []).append(t)
    for task in TASKS:
        rows = by_task.get(task)
        if not rows:
            continue
        errors = [r["error"] for r in rows if not math.isnan(r["error"])]
        times = [r["time"] for r in rows]
        percepts = [r["percept_error"] for r in rows if not math.isnan(r["percept_error"])]
        out[task] = {
            "trials": len(rows),
            "successes": sum(r["success"] for r in rows),
            "error_mean": statistics.fmean(errors) if errors else None,
            "error_sd": _sd(errors) if errors else None,
            "time_mean": statistics.fmean(times),
            "time_sd": _sd(times),
            "time_median": statistics.median(times),
            "percept_error_mean": statistics.fmean(percepts) if percepts else None,
            "time_by_segment": {
                k: round(statistics.fmean(r.get("segments", {}).get(k, 0.0) for r in rows), 2)
                for k in (*SEGMENT_KINDS.values(), "other")
            },
            "unit": UNITS[task],
            "outcomes": {
                o: sum(r["outcome"] == o for r in rows)
                for o in sorted({r["outcome"] for r in rows})
            },
            "failures": [
                {"trial": r["trial"], "outcome": r["outcome"], "reason": r["reason"]}
                for r in rows
                if not r["success"]
            ],
        }
    return out


def run_tasks(
    trials: int,
    *,
    tasks: Sequence[str] = TASKS,
    seed: int = 0,
    workers: int = 2,
    progress: Callable[[dict[str, Any]], None] | None = None,
    binding: str = "concept",
    actions: str | Sequence[Action] = "paper",
) -> list[dict[str, Any]]:
    """Every trial of every task, over ``workers`` processes (1: in this process).

    ``actions``: ``paper`` (Figure 5's, hand-made) or the learned actions every trial plans with.
    """
    jobs = [(task, i, seed, binding, actions) for task in tasks for i in range(trials)]
    # The longest first, so the pool's last minutes are not one push alone.
    jobs.sort(key=lambda j: TASKS.index(j[0]), reverse=True)
    done: list[dict[str, Any]] = []
    if workers <= 1:
        for job in jobs:
            done.append(run_trial(*job))
            if progress:
                progress(done[-1])
        return done
    with trial_pool(workers) as pool:
        futures = [pool.submit(run_trial, *job) for job in jobs]
        for future in as_completed(futures):
            done.append(future.result())
            if progress:
                progress(done[-1])
    done.sort(key=lambda r: (TASKS.index(r["task"]), r["trial"]))
    return done


def draw_tasks(
    trials: Sequence[dict[str, Any]], summary: dict[str, dict[str, Any]], out: Path
) -> Path:
    """A PNG of the trials: each task's true paths over the room, then errors and times beside Table 1."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    present = [t for t in TASKS if t in summary]
    fig = Figure(figsize=(5.2 * len(present), 8.5), dpi=100)
    for k, task in enumerate(present):
        rows = [r for r in trials if r["task"] == task]
        ax = fig.add_subplot(2, len(present), k + 1)
        ax.add_patch(_room_patch())
        for r in rows:
            p = np.array([x for x in r["truth_path"] if len(x) >= 6], dtype=float).reshape(-1, 6)
            if len(p):
                colour = "#1f77b4" if r["success"] else "#d62728"
                ax.plot(p[:, 1], p[:, 2], color=colour, lw=0.6, alpha=0.6)
                ax.plot(p[:, 4], p[:, 5], color="#2ca02c", lw=0.6, alpha=0.6)
                x, y, th = p[-1, 1], p[-1, 2], p[-1, 3]
                ax.plot(
                    [x, x + 0.4 * math.cos(th)], [y, y + 0.4 * math.sin(th)], color=colour, lw=0.8
                )
        ax.add_patch(_bin_outline())
        if task == "push":
            ax.plot(*GOAL_XY, marker="x", color="red", ms=12, mew=2.5)
        ax.plot(ROBOT.x, ROBOT.y, marker="o", mfc="none", color="black")
        ax.set_xlim(-0.1, 6.1)
        ax.set_ylim(-0.1, 4.1)
        ax.set_aspect("equal")
        s = summary[task]
        ax.set_title(
            f"{task}: {s['successes']}/{s['trials']} succeeded (true paths; red: failed)",
            fontsize=9,
        )
        bx = fig.add_subplot(4, len(present), 2 * len(present) + k + 1)
        errors = [r["error"] for r in rows]
        bx.plot(
            errors, np.random.default_rng(0).uniform(-0.2, 0.2, len(errors)), "o", ms=3, alpha=0.6
        )
        paper = PAPER[task]
        bx.axvline(float(paper["error_mean"]), color="black", ls="--", lw=1, label="paper's mean")
        bx.axvline(
            float(paper["error_mean"]) / 2, color="green", ls=":", lw=1, label="target (half)"
        )
        bx.set_yticks([])
        bx.set_xlabel(f"error vs truth ({UNITS[task]})", fontsize=8)
        bx.legend(fontsize=6)
        tx = fig.add_subplot(4, len(present), 3 * len(present) + k + 1)
        times = [r["time"] for r in rows]
        tx.plot(
            times,
            np.random.default_rng(1).uniform(-0.2, 0.2, len(times)),
            "o",
            ms=3,
            alpha=0.6,
            color="#ff7f0e",
        )
        tx.axvline(float(paper["time_mean"]), color="black", ls="--", lw=1, label="paper's mean")
        tx.set_yticks([])
        tx.set_xlabel("time (s)", fontsize=8)
        tx.legend(fontsize=6)
    fig.subplots_adjust(left=0.04, right=0.98, top=0.95, bottom=0.05, hspace=0.45, wspace=0.15)
    out.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig).print_png(str(out))
    return out


def _bin_outline() -> Any:
    from matplotlib.patches import Circle

    return Circle(BIN_XY, CATALOGUE["recycle-bin"].radius, fill=False, ec="#2ca02c", lw=1, ls="--")


def _room_patch() -> Any:
    from matplotlib.patches import Rectangle

    return Rectangle((0.0, 0.0), 6.0, 4.0, fill=False, ec="#6b6b6b", lw=2)
