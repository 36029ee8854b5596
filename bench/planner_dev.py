"""The planner's dev goals: goals on the dev scenes of ``sim/scenarios/planner-dev``, judged by the truth.

Each goal runs as ``ontogeny goal`` runs it (``ontogeny.planning.run_goal``: compiled against the
KB, bound by concept, planned with its learned actions) from a stated start, on a few seeds, and
is judged at its end by the simulator's truth with no slack: ``face`` the object's centre within
the tolerance of straight ahead, ``approach`` the nearest point of its outline within the
distance, ``place`` its centre within the tolerance of the point. A goal meant to be refused is
right when the planner did not report success and its reason matches ``cause``. These are the
scenes the planner is tuned on; the goal suite's test split is not.

    python bench/planner_dev.py --db sqlite:///kb.db                 # all, seeds 0 1
    python bench/planner_dev.py --db sqlite:///kb.db --only approach --seeds 0 1 2 --json
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import json
import math
import re
import sys
import time
import tomllib
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

SCENES = Path(__file__).resolve().parents[1] / "sim" / "scenarios" / "planner-dev"

GOALS = [
    # (category, scene, sentence, start (x, y, theta), expected, cause)
    ("approach", "open", "approach recycle-bin", (1.5, 2.5, 0.0), "succeed", ""),
    ("approach", "open", "approach recycle-bin within 0.5 m", (1.5, 2.5, -0.8), "succeed", ""),
    ("approach", "open", "approach recycle-bin", (3.0, 1.5, -1.6), "succeed", ""),
    ("approach", "open", "approach recycle-bin within 0.5 m", (5.5, 2.0, 0.0), "succeed", ""),
    ("out-of-view", "screened", "approach recycle-bin", (1.2, 2.5, 0.0), "succeed", ""),
    ("out-of-view", "screened", "face recycle-bin", (1.2, 2.5, 0.0), "succeed", ""),
    ("out-of-view", "open", "face recycle-bin", (3.2, 2.0, -1.57), "succeed", ""),
    (
        "place",
        "pillar",
        "push recycle-bin to (5.6, 2.0) within 0.25 m",
        (1.0, 2.0, 0.0),
        "succeed",
        "",
    ),
    (
        "place",
        "open",
        "place recycle-bin at (3.5, 2.5) within 0.2 m",
        (1.5, 2.5, 0.5),
        "succeed",
        "",
    ),
    (
        "refuse",
        "pillar",
        "push recycle-bin to (6.3, 4.3)",
        (1.0, 2.0, 0.0),
        "refuse",
        "inside|furniture|occupied",
    ),
    ("look-alike", "alike", "approach recycle-bin", (1.2, 1.2, 0.6), "succeed", ""),
    ("look-alike", "alike", "face trash-can", (1.2, 1.2, 0.0), "succeed", ""),
]


def _outline_dist(robot: tuple[float, float], kind, pose) -> float:  # noqa: ANN001
    """m from the robot's centre to the nearest point of the object's outline (truth)."""
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    best = math.inf

    def world(p: tuple[float, float]) -> tuple[float, float]:
        return (pose.x + c * p[0] - s * p[1], pose.y + s * p[0] + c * p[1])

    for poly in kind.polygons:
        pts = [world(p) for p in poly]
        for a, b in zip(pts, pts[1:] + pts[:1], strict=True):
            ab = (b[0] - a[0], b[1] - a[1])
            n = ab[0] ** 2 + ab[1] ** 2
            t = 0.0 if n == 0 else ((robot[0] - a[0]) * ab[0] + (robot[1] - a[1]) * ab[1]) / n
            t = max(0.0, min(1.0, t))
            best = min(best, math.dist(robot, (a[0] + t * ab[0], a[1] + t * ab[1])))
    for cx, cy, r in kind.circles:
        best = min(best, math.dist(robot, world((cx, cy))) - r)
    return best


def judge(goal, truth: dict, scenario) -> bool:  # noqa: ANN001
    """Whether ``goal`` (a PerceptGoal) holds by the truth (``GoalRun.truth``), with no slack."""
    from sim.sensors import Pose

    named = [o for o in scenario.objects if o.kind == goal.subject]
    if len(named) != 1:
        return False
    x, y, theta, present = truth["objects"][named[0].name]
    if not present:
        return False

    class _Obj:
        pose = Pose(x, y, theta)

    obj = _Obj()
    kind = scenario.kind(named[0].kind)
    robot = Pose(*truth["robot_pose"])
    if goal.percept == "angle":
        bearing = math.atan2(obj.pose.y - robot.y, obj.pose.x - robot.x) - robot.theta
        angle = 90.0 + math.degrees(math.remainder(bearing, 2 * math.pi))
        return abs(angle - goal.target) <= goal.tolerance
    if goal.percept == "dist":
        d = _outline_dist((robot.x, robot.y), kind, obj.pose)
        return d <= goal.target if goal.relation == "<=" else abs(d - goal.target) <= goal.tolerance
    if goal.percept == "loc":
        return math.dist((obj.pose.x, obj.pose.y), goal.target) <= goal.tolerance
    return False


def run_one(job: tuple) -> dict:
    index, (category, scene, sentence, start, expected, cause), seed, url = job
    from kb.errors import OntogenyError
    from kb.store import KnowledgeBase
    from ontogeny.planning import compile_against, run_goal
    from planner import Budget
    from sim.scenario import scenario_from_dict

    path = SCENES / f"{scene}.toml"
    data = tomllib.loads(path.read_text())
    data["robot"] = {"x": start[0], "y": start[1], "theta": start[2]}
    scenario = scenario_from_dict(data, str(path), name=scene)
    t0 = time.perf_counter()
    row = {"goal": index, "category": category, "scene": scene, "sentence": sentence,
           "seed": seed, "expected": expected}  # fmt: skip
    with KnowledgeBase.open(url) as kb:
        try:
            goals = compile_against(kb, sentence, scenario, hand_made=False)
        except OntogenyError as error:
            said, reason, holds, sim_s, bind = "refused", str(error), False, 0.0, ""
        else:
            seconds = max({"angle": 30.0, "dist": 90.0}.get(g.percept, 180.0) for g in goals)
            run = run_goal(sentence, scenario=scenario, seed=seed * 1000 + index, kb=kb,
                           budget=Budget(seconds=seconds), goals=goals)  # fmt: skip
            last = run.last
            said = (
                "succeeded"
                if all(str(r.outcome) == "succeeded" for r in run.results)
                else str(last.outcome)
            )
            reason, sim_s = last.reason, sum(r.seconds for r in run.results)
            holds = str(last.outcome) == "succeeded" and judge(goals[-1], run.truth, scenario)
            bind = " | ".join(s.summary[:160] for s in last.plan.steps if s.kind == "bind")
    if expected == "succeed":
        correct = said == "succeeded" and holds
    else:
        correct = said != "succeeded" and re.search(cause, reason, re.I) is not None
    row.update(said=said, holds=holds, correct=correct, false_success=said == "succeeded" and not holds,
               reason=reason, sim_s=round(sim_s, 1), wall_s=round(time.perf_counter() - t0, 1),
               bind=bind)  # fmt: skip
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--db", required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--only", default="", help="a category, or goal indices (1,4)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    chosen = [
        (i, g) for i, g in enumerate(GOALS)
        if not args.only or g[0] == args.only or str(i) in args.only.split(",")
    ]  # fmt: skip
    jobs = [(i, g, seed, args.db) for i, g in chosen for seed in args.seeds]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        rows = []
        for row in pool.map(run_one, jobs):
            rows.append(row)
            if not args.json:
                mark = "ok " if row["correct"] else "FALSE" if row["false_success"] else "-- "
                print(f"{mark} g{row['goal']:<2} s{row['seed']} {row['category']:<11} {row['sentence']:<48} "
                      f"{row['said']:<11} {row['sim_s']:>6.1f}s  {row['reason'][:150]}", flush=True)  # fmt: skip
    by: dict[str, list[int]] = {}
    for row in rows:
        by.setdefault(row["category"], [0, 0])
        by[row["category"]][0] += row["correct"]
        by[row["category"]][1] += 1
    summary = {
        "command": " ".join(sys.argv),
        "by_category": {k: f"{a}/{n}" for k, (a, n) in by.items()},
        "correct": sum(r["correct"] for r in rows),
        "runs": len(rows),
        "false_successes": sum(r["false_success"] for r in rows),
    }
    if args.json:
        print(json.dumps({**summary, "rows": rows}))
    else:
        print(json.dumps(summary))


if __name__ == "__main__":
    main()
