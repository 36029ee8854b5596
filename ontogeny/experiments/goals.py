"""The goal suite: goal sentences over scenes of other rooms, each on several seeds, judged by the truth.

A suite file (TOML; ``sim/scenarios/goals/suite-dev.toml`` and ``suite-test.toml``) lists goals,
each with its scene (a scenario file beside the suite, in ``dev/`` or ``test/``), the sentence in
the goal language, its category, what should happen (``succeed`` or ``refuse``), the robot's start
pose and, for a refusal, the cause its reason must name (a regular expression)::

    split = "test"
    seeds = [100, 101, 102]       # the first --seeds of them are run

    [[goals]]
    scene = "lab"                 # test/lab.toml
    sentence = "approach trash-can"
    category = "approach"         # one of CATEGORIES
    expected = "succeed"          # or "refuse", with cause = "outside the room"
    start = [1.0, 1.0, 0.2]       # x, y (m), theta (rad): the robot's start, instead of the scene's
    note = "far: 3.8 m ahead"

The dev suite's scenes are the ones to tune on; the test suite's are never looked at while tuning.

Each goal runs as ``ontogeny goal`` does (``ontogeny.planning``: compiled against the knowledge
base, bound by concept, planned with the KB's learned actions, stored in the KB), in a fresh world
of its scene, one seed each, over worker processes. A compile error (an unknown name, a point
outside the room) is the command's refusal, with its message as the reason. Every step is judged
at its own end against the simulator's truth (``ontogeny.experiments.judge``: the goal's own bound,
no slack): a run succeeded when the planner said so and the truth agrees at the end of every step.
A run the planner called succeeded that the truth does not confirm is a false success, and a
failure. A goal that must be refused is refused correctly when the planner did not report success
and its reason names the cause; refused with another reason, it is an unclear refusal.

The knowledge base is the robot's own learning (``build_kb``): shape concepts from inspecting two
objects of every kind the suite's scenes hold (``ontogeny.demo_stages.learn_concepts``, labelled
from the simulator's truth, source ``truth``), actions from babbling (``learn_actions``), or a
knowledge base the caller names. Each run plans on its own copy of a SQLite KB, so the runs'
plans do not contend for one file and no run reads what another recorded.
"""

from __future__ import annotations

import math
import os
import re
import sqlite3
import statistics
import tempfile
import time
import tomllib
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from kb.errors import OntogenyError
from kb.ontology import PerceptGoal
from ontogeny.experiments.judge import Verdict, judge
from sim.objects import ObjectKind
from sim.scenario import Scenario, scenario_from_dict
from sim.sensors import Pose

SUITES = Path(__file__).resolve().parents[2] / "sim" / "scenarios" / "goals"
"""Where the built-in suite files and their scenes live."""
SPLITS = ("dev", "test")
CATEGORIES = ("face", "approach", "place", "two-step", "out-of-view", "look-alike", "refuse")
"""The kinds of goal a suite covers (place: pushes on open floor, near walls and corners, around
an obstacle; out-of-view: the object hidden from the robot at the start; look-alike: another
object of a similar shape nearer or more in view; refuse: goals that cannot be met)."""
EXPECTED = ("succeed", "refuse")
STEP_SECONDS = {"angle": 30.0, "dist": 90.0, "loc": 180.0}
"""Simulated seconds the planner has for one step of a goal, by its percept (face, approach,
place), so that the test split fits its 20 minutes on two cores."""
KB_MINUTES = 12.0
"""Simulated minutes of babbling the built knowledge base learns its actions from (the demo's)."""
KB_OCCASIONS = 2
"""Inspections per kind for the built knowledge base's concepts (two: eta's same-kind pairs)."""


class SuiteError(OntogenyError, ValueError):
    """Raised when a suite file breaks a rule: a missing key, an unknown category or scene."""


@dataclass(frozen=True)
class GoalSpec:
    """One goal of a suite (module doc): its scene file, sentence, category, expectation, start."""

    index: int
    scene: Path
    sentence: str
    category: str
    expected: str
    start: tuple[float, float, float]
    cause: str = ""
    note: str = ""

    def scenario(self) -> Scenario:
        """The scene with the robot at ``start`` (validated as any scenario file is)."""
        data = tomllib.loads(self.scene.read_text(encoding="utf-8"))
        x, y, theta = self.start
        data["robot"] = {"x": x, "y": y, "theta": theta}
        return scenario_from_dict(data, str(self.scene), name=self.scene.stem)


@dataclass(frozen=True)
class Suite:
    """A suite file's goals and default seeds."""

    path: Path
    split: str
    seeds: tuple[int, ...]
    goals: tuple[GoalSpec, ...]

    @property
    def scenes(self) -> tuple[Path, ...]:
        return tuple(dict.fromkeys(g.scene for g in self.goals))


def suite_path(split: str) -> Path:
    """The built-in suite file of a split."""
    if split not in SPLITS:
        raise SuiteError(f"the split must be one of {', '.join(SPLITS)}, actual value: {split!r}")
    return SUITES / f"suite-{split}.toml"


def load_suite(path: str | Path) -> Suite:
    """Read a suite file (module doc).

    Raises:
        SuiteError: not TOML, a missing or wrong key, an unknown category, expectation or scene.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise SuiteError(f"{path}: cannot read the suite: {error}") from None
    split = data.get("split")
    if not isinstance(split, str) or not split:
        raise SuiteError(f"{path}: split must be a name (dev, test), actual value: {split!r}")
    seeds = data.get("seeds", [0, 1, 2])
    if not (
        isinstance(seeds, list) and seeds and all(isinstance(s, int) and s >= 0 for s in seeds)
    ):
        raise SuiteError(
            f"{path}: seeds must be a list of whole numbers >= 0, actual value: {seeds!r}"
        )
    goals = []
    for i, item in enumerate(data.get("goals", [])):
        where = f"{path}: goals[{i}]"
        for key in ("scene", "sentence", "category", "expected", "start"):
            if key not in item:
                raise SuiteError(f"{where}: the key {key!r} is missing")
        if item["category"] not in CATEGORIES:
            raise SuiteError(
                f"{where}.category must be one of {', '.join(CATEGORIES)}, actual value: "
                f"{item['category']!r}"
            )
        if item["expected"] not in EXPECTED:
            raise SuiteError(
                f"{where}.expected must be succeed or refuse, actual value: {item['expected']!r}"
            )
        start = item["start"]
        if not (
            isinstance(start, list)
            and len(start) == 3
            and all(isinstance(v, int | float) and math.isfinite(v) for v in start)
        ):
            raise SuiteError(f"{where}.start must be [x, y, theta], actual value: {start!r}")
        scene = path.parent / split / f"{item['scene']}.toml"
        if not scene.is_file():
            raise SuiteError(f"{where}.scene: no scene file {scene}")
        cause = item.get("cause", "")
        if item["expected"] == "refuse" and not cause:
            raise SuiteError(f"{where}: a goal to refuse names its cause (cause = '...')")
        goals.append(
            GoalSpec(i, scene, item["sentence"], item["category"], item["expected"],
                     (float(start[0]), float(start[1]), float(start[2])), cause, item.get("note", ""))
        )  # fmt: skip
    if not goals:
        raise SuiteError(f"{path}: the suite has no goals ([[goals]])")
    return Suite(path, split, tuple(seeds), tuple(goals))


def load_scene(path: Path) -> Scenario:
    """A suite's scene as its file has it (its own start)."""
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    return scenario_from_dict(data, str(path), name=path.stem)


def suite_kinds(suites: Sequence[Suite]) -> tuple[str, ...]:
    """Every catalogue kind an object of the suites' scenes is, sorted (the concepts to learn)."""
    from sim.objects import CATALOGUE

    kinds = {
        o.kind for suite in suites for scene in suite.scenes for o in load_scene(scene).objects
    }
    return tuple(sorted(k for k in kinds if k in CATALOGUE))


# --- the knowledge base ---


def build_kb(
    url: str,
    out: Path,
    kinds: Sequence[str],
    *,
    seed: int = 0,
    workers: int = 2,
    minutes: float = KB_MINUTES,
    console: Any = None,
) -> dict[str, Any]:
    """Learn the suite's knowledge base into ``url``: concepts by inspection (labelled from the
    truth, and said so) and actions from babbling, as the demo's stages do. Returns their summary."""
    from rich.console import Console

    from kb.store import KnowledgeBase
    from ontogeny.demo_stages import learn_actions, learn_concepts

    console = console or Console(stderr=True)
    start = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    with KnowledgeBase.open(url) as kb:
        concepts, _binder = learn_concepts(
            kb, out, seed=seed, kinds=kinds, workers=workers, occasions_per_kind=KB_OCCASIONS,
            console=console,
        )  # fmt: skip
        actions = learn_actions(
            kb, out, seed=seed, minutes=minutes, workers=workers, console=console
        )
    return {
        "url": url,
        "built": True,
        "kinds": list(kinds),
        "concepts": concepts["concepts"],
        "labels": concepts["labels"],
        "label_source": "truth (the experimenter names the concepts from the simulator's truth)",
        "eta": concepts["eta"],
        "eta_rule": concepts["eta_rule"],
        "rho": concepts["rho"],
        "failed_inspections": concepts["failed"],
        "actions": actions["actions"],
        "push_found": actions["push_found"],
        "babble_minutes": minutes,
        "seed": seed,
        "wall_s": round(time.perf_counter() - start, 1),
    }


def describe_kb(url: str) -> dict[str, Any]:
    """What a given knowledge base holds for the suite: its labels and actions."""
    from kb.store import KnowledgeBase

    with KnowledgeBase.open(url, create=False) as kb:
        return {
            "url": url,
            "built": False,
            "labels": sorted({label.name for label in kb.labels()}),
            "label_sources": sorted({str(label.source) for label in kb.labels()}),
            "actions": [str(a) for a in kb.actions()],
        }


@contextmanager
def _run_copy(url: str, scratch: str, tag: str) -> Iterator[str]:
    """A copy of a SQLite KB in ``scratch`` for one run alone (its plan and the robot's records
    go there, and are gone after it): no run sees another run's records, so each run's verdict
    depends on its goal and seed only, not on the worker count or the order. Other URLs as
    given (their runs share the one database)."""
    if not url.startswith("sqlite:///") or url == "sqlite://":
        yield url
        return
    source = url.removeprefix("sqlite:///")
    target = Path(scratch) / f"kb-{os.getpid()}-{tag}.db"
    with sqlite3.connect(source) as src, sqlite3.connect(target) as dst:
        src.backup(dst)
    try:
        yield f"sqlite:///{target}"
    finally:
        target.unlink(missing_ok=True)


# --- one run ---


def object_for(goal: PerceptGoal, scenario: Scenario) -> str | None:
    """The scene's object a label names (labels come from the kinds, ``kind-2`` for a kind's
    second concept); None when no object, or more than one, is of that kind."""
    if goal.subject_kind != "label":
        return None
    name = str(goal.subject)
    kinds = {o.kind for o in scenario.objects}
    if name not in kinds:
        base = re.sub(r"-\d+$", "", name)
        name = base if base in kinds else name
    named = [o.name for o in scenario.objects if o.kind == name]
    return named[0] if len(named) == 1 else None


def judge_step(
    goal: PerceptGoal, truth: dict[str, Any], scenario: Scenario, slack: float = 0.0
) -> Verdict | None:
    """The truth's verdict on one step at its end; None when its object is not in the scene."""
    name = object_for(goal, scenario)
    if name is None or name not in truth["objects"]:
        return None
    x, y, theta, present = truth["objects"][name]
    if not present:
        return None
    kind: ObjectKind = scenario.kind(scenario.object(name).kind)
    return judge(goal, Pose(*truth["robot"]), kind, Pose(x, y, theta), slack=slack)


def run_one(
    spec: GoalSpec, seed: int, url: str, slack: float = 0.0, scale: float = 1.0, scratch: str = ""
) -> dict[str, Any]:
    """One goal on one seed: planned as ``ontogeny goal`` plans it, judged by the truth.

    ``scratch``: a folder for the run's own copy of a SQLite KB (default: the system's temp).
    """
    from kb.store import KnowledgeBase
    from ontogeny.planning import compile_against, run_goal
    from planner import Budget

    started = time.perf_counter()
    scenario = spec.scenario()
    row: dict[str, Any] = {
        "goal": spec.index, "scene": spec.scene.stem, "sentence": spec.sentence,
        "category": spec.category, "expected": spec.expected, "seed": seed,
        "start": list(spec.start), "cause": spec.cause,
    }  # fmt: skip
    with (
        _run_copy(url, scratch or tempfile.gettempdir(), f"{spec.index}-{seed}") as run_url,
        KnowledgeBase.open(run_url) as kb,
    ):
        try:
            goals = compile_against(kb, spec.sentence, scenario, hand_made=False)
        except OntogenyError as error:
            return _finish(row, spec, said="refused", reason=f"{type(error).__name__}: {error}",
                           sim_s=0.0, steps=[], started=started, truth=None, scenario=scenario)  # fmt: skip
        budget = Budget(seconds=scale * max(STEP_SECONDS.get(g.percept, 180.0) for g in goals))
        run = run_goal(
            spec.sentence, scenario=scenario, seed=seed * 1000 + spec.index, kb=kb,
            budget=budget, goals=goals,
        )  # fmt: skip
    steps = []
    for k, goal in enumerate(goals):
        result = run.results[k] if k < len(run.results) else None
        truth = run.step_truths[k] if k < len(run.step_truths) else None
        verdict = judge_step(goal, truth, scenario, slack) if truth is not None else None
        steps.append({
            "goal": str(goal),
            "outcome": str(result.outcome) if result is not None else "not attempted",
            "reason": result.reason if result is not None else "",
            "sim_s": round(result.seconds, 2) if result is not None else 0.0,
            "truth": verdict.as_dict() if verdict is not None else None,
            "bind": next((s.summary for s in result.plan.steps if s.kind == "bind"), "")
            if result is not None else "",
        })  # fmt: skip
    said = "succeeded" if all(s["outcome"] == "succeeded" for s in steps) else steps[-1]["outcome"]
    last = next((s for s in steps if s["outcome"] != "succeeded"), steps[-1])
    return _finish(row, spec, said=said, reason=last["reason"],
                   sim_s=sum(s["sim_s"] for s in steps), steps=steps, started=started,
                   truth=run.step_truths[-1] if run.step_truths else None, scenario=scenario,
                   path=run.truth_path)  # fmt: skip


def _finish(
    row: dict[str, Any],
    spec: GoalSpec,
    *,
    said: str,
    reason: str,
    sim_s: float,
    steps: list[dict[str, Any]],
    started: float,
    truth: dict[str, Any] | None,
    scenario: Scenario,
    path: Sequence[Sequence[float]] = (),
) -> dict[str, Any]:
    """Classify the run (module doc) and return its row."""
    truth_holds = bool(steps) and all(s["truth"] is not None and s["truth"]["holds"] for s in steps)
    planner_succeeded = said == "succeeded"
    succeeded = planner_succeeded and truth_holds
    false_success = planner_succeeded and not truth_holds
    names_cause = bool(spec.cause) and re.search(spec.cause, reason, re.IGNORECASE) is not None
    if spec.expected == "succeed":
        verdict = "succeeded" if succeeded else "false success" if false_success else "failed"
        correct = succeeded
    elif planner_succeeded:
        verdict, correct = ("false success" if false_success else "not refused"), False
    else:
        verdict = "correct refusal" if names_cause else "unclear refusal"
        correct = names_cause
    every = max(1, len(path) // 60)
    row.update({
        "said": said, "reason": reason, "verdict": verdict, "correct": correct,
        "succeeded": succeeded, "false_success": false_success, "truth_holds": truth_holds,
        "sim_s": round(sim_s, 2), "wall_s": round(time.perf_counter() - started, 2),
        "steps": steps, "end": truth,
        "path": [[round(v, 3) for v in r[1:3]] for r in list(path)[::every]],
    })  # fmt: skip
    return row


# --- the suite ---


def run_suite(
    suite: Suite,
    url: str,
    *,
    seeds: Sequence[int],
    workers: int = 2,
    slack: float = 0.0,
    scale: float = 1.0,
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Every goal of ``suite`` on every seed over ``workers`` processes (1: in this process);
    rows in (goal, seed) order whatever the workers."""
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="ontogeny-goals-") as scratch:
        jobs = [(spec, seed, url, slack, scale, scratch) for spec in suite.goals for seed in seeds]
        # Pushes first: the pool's last minutes are then not one long push alone.
        jobs.sort(key=lambda j: "place" not in j[0].sentence and "push" not in j[0].sentence)
        if workers <= 1:
            for job in jobs:
                rows.append(run_one(*job))
                if progress:
                    progress(rows[-1])
        else:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                futures = [pool.submit(run_one, *job) for job in jobs]
                for future in as_completed(futures):
                    rows.append(future.result())
                    if progress:
                        progress(rows[-1])
    rows.sort(key=lambda r: (r["goal"], r["seed"]))
    return rows


def summarise(suite: Suite, rows: Sequence[dict[str, Any]], seeds: Sequence[int]) -> dict[str, Any]:
    """The ``--json`` object's figures (the issue's keys, and more)."""
    by_category: dict[str, dict[str, Any]] = {}
    for category in CATEGORIES:
        mine = [r for r in rows if r["category"] == category]
        if mine:
            correct = sum(r["correct"] for r in mine)
            by_category[category] = {
                "runs": len(mine), "correct": correct, "success_share": round(correct / len(mine), 3),
            }  # fmt: skip
    should = [r for r in rows if r["expected"] == "succeed"]
    refuse = [r for r in rows if r["expected"] == "refuse"]
    sim = [r["sim_s"] for r in rows]
    per_goal = []
    for spec in suite.goals:
        mine = [r for r in rows if r["goal"] == spec.index]
        per_goal.append({
            "goal": spec.index, "scene": spec.scene.stem, "sentence": spec.sentence,
            "category": spec.category, "expected": spec.expected, "note": spec.note,
            "correct": sum(r["correct"] for r in mine), "runs": len(mine),
            "verdicts": [r["verdict"] for r in mine],
            "reasons": sorted({r["reason"] for r in mine if not r["correct"]}),
        })  # fmt: skip
    return {
        "split": suite.split,
        "seeds": list(seeds),
        "suite": str(suite.path),
        "scenes": [p.stem for p in suite.scenes],
        "goals": len(suite.goals),
        "runs": len(rows),
        "by_category": by_category,
        "should_succeed": len(should),
        "succeeded": sum(r["succeeded"] for r in should),
        "succeeded_share": round(sum(r["succeeded"] for r in should) / len(should), 3)
        if should else None,
        "false_successes": sum(r["false_success"] for r in rows),
        "should_refuse": len(refuse),
        "correct_refusals": sum(r["verdict"] == "correct refusal" for r in refuse),
        "unclear_refusals": sum(r["verdict"] == "unclear refusal" for r in refuse),
        "truth_held_unclaimed": sum(r["truth_holds"] and r["said"] != "succeeded" for r in rows),
        "sim_s_median": round(statistics.median(sim), 2) if sim else None,
        "step_seconds": dict(STEP_SECONDS),
        "per_goal": per_goal,
    }  # fmt: skip


def draw_runs(suite: Suite, rows: Sequence[dict[str, Any]], out: Path) -> Path:
    """A PNG grid of every run's end state: room, furniture, objects where they truly ended, the
    robot's true path and end pose, the goal's target; titled with the verdict."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ontogeny.pictures.world import draw_object, draw_robot, draw_room

    seeds = sorted({r["seed"] for r in rows})
    per_row = max(1, 6 // len(seeds)) * len(seeds)
    n = len(rows)
    nrows = max(1, math.ceil(n / per_row))
    fig = Figure(figsize=(2.6 * per_row, 2.3 * nrows), dpi=70)
    colours = {"succeeded": "#2ca02c", "correct refusal": "#2ca02c", "failed": "#d62728",
               "false success": "#9467bd", "not refused": "#9467bd", "unclear refusal": "#ff7f0e"}  # fmt: skip
    scenes: dict[tuple[int, int], Scenario] = {}
    for k, r in enumerate(rows):
        ax = fig.add_subplot(nrows, per_row, k + 1)
        spec = suite.goals[r["goal"]] if r["goal"] < len(suite.goals) else None
        if spec is None:
            continue
        scenario = scenes.setdefault((r["goal"], 0), spec.scenario())
        draw_room(ax, scenario)
        end = r.get("end")
        for o in scenario.objects:
            if end is not None and o.name in end["objects"]:
                x, y, th, present = end["objects"][o.name]
                if present:
                    draw_object(ax, scenario.kind(o.kind), Pose(x, y, th), colour="#bbbbbb")
        if r["path"]:
            xs, ys = zip(*r["path"], strict=True)
            ax.plot(xs, ys, color="#1f77b4", lw=0.7)
        if end is not None:
            draw_robot(ax, Pose(*end["robot"]))
        else:
            draw_robot(ax, Pose(*r["start"]), alpha=0.4)
        for step in r["steps"]:
            m = re.search(r"of \(([-\d.]+), ([-\d.]+)\)", step["goal"])
            if m:
                ax.plot(float(m.group(1)), float(m.group(2)), "x", color="red", ms=6, mew=1.5)
        ax.set_title(f"{r['sentence'][:34]}\n{r['scene']} s{r['seed']}: {r['verdict']}",
                     fontsize=6, color=colours.get(r["verdict"], "black"))  # fmt: skip
        ax.set_xlabel("")
        ax.set_ylabel("")
        ax.tick_params(labelsize=5)
    fig.subplots_adjust(left=0.03, right=0.99, top=0.97, bottom=0.03, hspace=0.55, wspace=0.25)
    out.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig).print_png(str(out))
    return out
