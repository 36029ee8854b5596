"""Benchmark of ``ontogeny learn`` on the user's path: the development's targets, measured.

The user's own commands, each run as a process and timed (wall seconds), into a fresh knowledge
base: ``learn`` (one development), ``label --from-truth``, one ``goal "place NAME at center"
--json`` per labelled concept, then a second ``learn`` (another seed) on the same knowledge
base. The figures are read back from the knowledge base and the goals' JSON:

- concepts: how many, and per true kind the share of its shapes in its most common concept;
- actions: how many the newest learning holds, and which learning runs it learned from;
- pushability: each concept's robot-keyed row (judged pushes, moved) and its verdict; the push
  trials' keying (trials keyed right, wrong, undecided: right and wrong by the experimenter's
  notes, evaluation only);
- goals: status, reason, and success by the truth (the object's true centre within the goal's
  0.15 m of the place) for each labelled name;
- the second learn: shapes joined to concepts that existed before it, new concepts, and whether
  its actions were learned from the babbling runs of both developments.

    python bench/bench_learn.py --scenario sim/scenarios/three-kinds.toml --seed 0
    python bench/bench_learn.py --seed 1 --json
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from kb.store import KnowledgeBase  # noqa: E402
from ontogeny.development import truth_labels  # noqa: E402
from sim.scenario import load_scenario  # noqa: E402

TOLERANCE = 0.15
"""m: a place goal's bound (the goal language's ``at``)."""


def _run(args: list[str]) -> tuple[float, str]:
    """Run ``ontogeny ARGS`` in a process; (wall seconds, stdout)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "200"}
    clock = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "ontogeny", *args], env=env, capture_output=True, text=True
    )
    wall = time.perf_counter() - clock
    if done.returncode not in (0, 1):
        raise SystemExit(f"ontogeny {' '.join(args)} exited {done.returncode}: {done.stderr}")
    return wall, done.stdout


def _concepts(kb: KnowledgeBase) -> dict:
    """Per true kind, its shapes' concepts (from the experimenter's notes)."""
    kind_of: dict[int, str] = {}
    for run in kb.runs():
        notes = (run.params.get("truth") or {}).get("tracker_kinds") or {}
        for shape in kb.shapes(run.id):
            if str(shape.tracker) in notes:
                kind_of[shape.id] = notes[str(shape.tracker)]
    by_kind: dict[str, Counter] = {}
    for concept in kb.concepts():
        for m in kb.memberships(concept.id):
            sid = m.shape if isinstance(m.shape, int) else m.shape.id
            if sid in kind_of:
                by_kind.setdefault(kind_of[sid], Counter())[concept.id] += 1
    return {
        kind: {
            "shapes": sum(c.values()),
            "in_its_concept": round(c.most_common(1)[0][1] / sum(c.values()), 3),
            "concepts": dict(c),
        }
        for kind, c in sorted(by_kind.items())
    }


def _learned(kb: KnowledgeBase) -> dict:
    run_id, actions = kb.latest_learning()
    runs = {r.id: r for r in kb.runs()}
    learning = runs[run_id] if run_id is not None else None
    rows = [r for r in kb.pushability() if r.source == "robot"]
    return {
        "concepts": len(kb.concepts()),
        "actions": len(actions),
        "actions_from_explore_runs": sorted(
            {
                _development_of(runs, rid)
                for rid in (learning.params.get("learned_from", []) if learning else [])
            }
        ),
        "pushability": [
            {
                "concept": r.subject,
                "pushes": r.pushes,
                "moved": r.moved,
                "verdict": "undecided" if r.pushes < 10 else (r.refusal() or "pushable"),
            }
            for r in rows
        ],
        "push_trial_keying": (learning.params.get("push_trial_keying") if learning else None),
        "pushability_by_truth": [  # the experimenter's kinds (evaluation only)
            {"kind": r.subject, "pushes": r.pushes, "moved": r.moved}
            for r in kb.pushability()
            if r.source == "truth"
        ],
    }


def _id(ref: object) -> int:
    return int(ref if isinstance(ref, int) else ref.id)  # type: ignore[attr-defined]


def _development_of(runs: dict, rid: int) -> int:
    """The explore run a run belongs to (the last explore run before it)."""
    explores = [i for i, r in runs.items() if r.params.get("phase") == "explore" and i <= rid]
    return max(explores) if explores else -1


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="sim/scenarios/three-kinds.toml")
    parser.add_argument("--minutes", type=float, default=20.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--second-seed", type=int, default=None, help="default: seed + 100")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    second = args.seed + 100 if args.second_seed is None else args.second_seed
    result: dict = {"scenario": args.scenario, "minutes": args.minutes, "seed": args.seed}
    with tempfile.TemporaryDirectory() as folder:
        db = f"sqlite:///{Path(folder) / 'kb.db'}"
        out = str(Path(folder) / "out")
        learn = ["learn", "--scenario", args.scenario, "--minutes", str(args.minutes)]
        learn += ["--db", db, "--out", out, "--workers", str(args.workers)]
        wall, _ = _run([*learn, "--seed", str(args.seed)])
        result["learn_wall_s"] = round(wall, 1)
        with KnowledgeBase.open(db, create=False) as kb:
            result["first"] = {**_learned(kb), "kinds": _concepts(kb)}
            names = [name for _, name, _ in truth_labels(kb)[0]]
        _run(["label", "--from-truth", "--db", db])
        goals = {}
        for name in names:
            wall, text = _run(
                ["goal", f"place {name} at center", "--db", db, "--scenario", args.scenario]
                + ["--json", "--out", out]
            )
            found = json.loads(text[text.index("{") :])
            with KnowledgeBase.open(db, create=False) as kb:
                center = kb.place("center")
            # the scenario's object of the named kind, where it really ended (the truth)
            truth = (found.get("truth") or {}).get("objects") or {}
            mine = [o.name for o in load_scenario(args.scenario).objects if o.kind == name]
            ends = [truth[n][:2] for n in mine if n in truth]
            off = min((math.dist(e, (center.x, center.y)) for e in ends), default=None)
            goals[name] = {
                "status": found["status"],
                "reason": found["reason"],
                "sim_s": found["sim_s"],
                "wall_s": round(wall, 1),
                "true_distance_m": None if off is None else round(off, 3),
                "succeeded_by_truth": found["status"] == "succeeded"
                and off is not None
                and off <= TOLERANCE,
            }
        result["goals"] = goals
        with KnowledgeBase.open(db, create=False) as kb:
            before = {c.id for c in kb.concepts()}
        wall, _ = _run([*learn, "--seed", str(second)])
        result["second_learn_wall_s"] = round(wall, 1)
        with KnowledgeBase.open(db, create=False) as kb:
            explores = [r for r in kb.runs() if r.params.get("phase") == "explore"]
            new_shapes = {s.id for s in kb.shapes(explores[-1].id)}
            joined = [
                m
                for c in kb.concepts()
                for m in kb.memberships(c.id)
                if (m.shape if isinstance(m.shape, int) else m.shape.id) in new_shapes
            ]
            old = sum(1 for m in joined if _id(m.concept) in before)
            result["second"] = {
                **_learned(kb),
                "seed": second,
                "shapes": len(new_shapes),
                "joined_existing": old,
                "joined_share": round(old / len(new_shapes), 3) if new_shapes else None,
                "new_concepts": len({c.id for c in kb.concepts()} - before),
                "explore_runs": [r.id for r in explores],
            }
    if args.json:
        print(json.dumps(result))
        return
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
