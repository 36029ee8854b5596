"""The action-learning experiment (the paper's Figure 5): babble on many seeds, learn, compare.

Per seed, ``minutes`` of simulated babbling cut into trials (``ontogeny.experiments.action_trials``:
each a new configuration, the object placed near the robot), run over worker processes; the
actions are learned from that seed's samples alone (``grounding.actions.learning``), checked against the
five the paper's Figure 5 implies (its three, and the mirrors it does not list), stored in the
knowledge base, and the push action's reliability is measured per object kind (pushability),
over the push episodes of the babbling trials and of ``PUSH_TRIALS`` push trials per kind
(``action_trials.push_specs``: the object against the robot, which drives ahead; judged by the
learned push action's context and control law, never learned from), so that every kind has
enough episodes to say something (babbling alone gave the l-shape 3).

loc(tau) in the trials is Eq 14's by default (``ontogeny.experiments.action_trials``: each worker
learns one shape per kind once, trackers are matched to them by shape); ``loc_source`` in the
JSON says which was used. Pushability is keyed two ways: by the object's kind from the
simulator's truth (the experimenter telling the robot what each object is: ``pushability``) and
by the concept the robot itself matched the tracker to (``pushability_by_concept``, source
``robot``; one view of a box can match a box of another size, so this key is noisier).
"""

from __future__ import annotations

import math
import os
import statistics
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.stats import binomtest

from grounding.actions.action_data import (
    EQ14,
    Steps,
    steps_from_log,
    steps_from_logs,
    tick_log_from_kb,
)
from grounding.actions.learning import (
    ActionLearning,
    LearnedAction,
    LearningConfig,
    learn_actions,
)
from grounding.actions.pushability import push_episodes, push_records
from kb.ontology import Behaviour, Run
from kb.pushability import Pushability
from ontogeny.executors import trial_pool
from ontogeny.experiments.action_trials import (
    HEAVY_KINDS,
    HEAVY_SHARE,
    PUSH_TRIALS,
    TrialResult,
    TrialSpec,
    push_specs,
    run_trial,
)
from sim.sensors import TICK

TRIAL_SECONDS = 8.0
"""Simulated seconds per trial (1 s looking, 1 s seeing the object, then 6 babble steps)."""

FIGURE_5: tuple[dict[str, Any], ...] = (
    {
        "name": "I",
        "percept": "angle",
        "behaviour": "up",
        "epsilon": 12.0,
        "context": [],
        "control": {"drive": 0.0, "turn": -0.4},
    },
    {
        "name": "II",
        "percept": "dist",
        "behaviour": "down",
        "epsilon": 0.19,
        "context": [
            {"percept": "dist", "relation": ">=", "value": 0.43},
            {"percept": "angle", "relation": "<=", "value": 132.0},
            {"percept": "angle", "relation": ">=", "value": 69.0},
        ],
        "control": {"drive": 0.2, "turn": 0.0},
    },
    {
        "name": "III",
        "percept": "loc",
        "behaviour": "dir",
        "epsilon": 0.21,
        "epsilon_prime": 0.13,
        "context": [
            {"percept": "dist", "relation": "<=", "value": 0.22},
            {"percept": "angle", "relation": ">=", "value": 77.0},
            {"percept": "angle", "relation": "<=", "value": 112.0},
        ],
        "control": {"drive": 0.2, "turn": 0.0},
    },
)
"""The paper's Figure 5, as printed there."""


def _admits_90(learned: LearnedAction) -> bool:
    return all(c.holds(90.0) for c in learned.action.context.constraints if c.percept == "angle")


def _bound(learned: LearnedAction, percept: str, op: str) -> float | None:
    for c in learned.action.context.constraints:
        if c.percept == percept and c.op == op:
            return c.value
    return None


def _turns_only(sign: float) -> Callable[[LearnedAction], bool]:
    def check(learned: LearnedAction) -> bool:
        law = learned.action.control_law
        return law.drive == 0.0 and math.copysign(1.0, law.turn) == sign and law.turn != 0.0

    return check


def _dist_down(learned: LearnedAction) -> bool:
    law = learned.action.control_law
    low = _bound(learned, "dist", ">=")
    return (
        law.drive > 0 and law.turn == 0.0 and low is not None and low > 0.2 and _admits_90(learned)
    )


def _dist_up(learned: LearnedAction) -> bool:
    law = learned.action.control_law
    return law.drive < 0 and law.turn == 0.0


def _push(learned: LearnedAction) -> bool:
    law = learned.action.control_law
    high = _bound(learned, "dist", "<=")
    return (
        law.drive > 0
        and law.turn == 0.0
        and high is not None
        and 0.2 <= high <= 0.3
        and _admits_90(learned)
    )


EXPECTED: tuple[tuple[str, str, Behaviour, Callable[[LearnedAction], bool]], ...] = (
    ("I: angle up by turning -0.4", "angle", Behaviour.UP, _turns_only(-1.0)),
    ("mirror of I: angle down by turning +0.4", "angle", Behaviour.DOWN, _turns_only(1.0)),
    (
        "II: dist down by driving +0.2 (dist >= c > 0.2, angle window admits 90)",
        "dist",
        Behaviour.DOWN,
        _dist_down,
    ),
    ("mirror of II: dist up by driving -0.2", "dist", Behaviour.UP, _dist_up),
    (
        "III: loc dir[head] by driving +0.2 (dist <= c in [0.2, 0.3], angle window admits 90)",
        "loc",
        Behaviour.DIR,
        _push,
    ),
)
"""The five actions every seed should find: name, percept, behaviour, and the test of its law
and context (the signs of Figure 5, and the paper's context bounds where it gives them)."""


def angle_window(learned: LearnedAction | None) -> bool:
    """Whether the action's context holds a two-sided angle window containing 90 (straight
    ahead), as Figure 5's II and III do."""
    if learned is None:
        return False
    low, high = _bound(learned, "angle", ">="), _bound(learned, "angle", "<=")
    return low is not None and high is not None and low <= 90.0 <= high


def window_targets(seeds: Sequence[SeedResult]) -> dict[str, float]:
    """The share of seeds on which II and III have an angle window containing 90, and III's dist
    bound lies in [0.2, 0.3] m (issue 10's targets, stricter than ``expected``)."""
    n = max(len(seeds), 1)
    approach = [s.learning.find("dist", Behaviour.DOWN) for s in seeds]
    push = [s.learning.find("loc", Behaviour.DIR) for s in seeds]
    dist_ok = [
        p is not None and (b := _bound(p, "dist", "<=")) is not None and 0.2 <= b <= 0.3
        for p in push
    ]
    return {
        "II_angle_window_containing_90": sum(map(angle_window, approach)) / n,
        "III_angle_window_containing_90": sum(map(angle_window, push)) / n,
        "III_dist_bound_in_0.2_0.3": sum(dist_ok) / n,
    }


def expected_found(learning: ActionLearning) -> dict[str, bool]:
    """For each expected action, whether learning found it with the right law and context."""
    out = {}
    for name, percept, behaviour, check in EXPECTED:
        learned = learning.find(percept, behaviour)
        out[name] = learned is not None and check(learned)
    return out


def action_json(learned: LearnedAction) -> dict[str, Any]:
    """One learned action as the ``--json`` output lists it."""
    a = learned.action
    d = a.description
    return {
        "percept": d.percept,
        "behaviour": str(d.behaviour) if d.direction is None else f"dir[{d.direction}]",
        "epsilon": round(d.epsilon, 4),
        "epsilon_rule": learned.threshold.rule,
        "epsilon_prime": d.epsilon_prime,
        "context": [
            {"percept": c.percept, "relation": c.op, "value": c.value}
            for c in a.context.constraints
        ],
        "motor_constraints": list(learned.motor),
        "control": {"drive": a.control_law.drive, "turn": a.control_law.turn},
        "utility": round(a.utility, 4),
        "precision": round(a.precision, 4),
        "recall": round(a.recall, 4),
        "repeatability": round(a.repeatability, 4),
        "support": learned.support,
        "rate_per_s": round(learned.rate, 4),
        "text": str(a),
    }


@dataclass
class SeedResult:
    """One seed's learning: the actions, the samples they came from, the push records."""

    seed: int
    learning: ActionLearning
    steps: Steps
    kinds: list[str | None]
    pushability: tuple[Pushability, ...]
    trials: int
    simulated_s: float
    collect_s: float
    """CPU seconds its trials took (summed over processes)."""
    found: dict[str, bool] = field(default_factory=dict)
    learn_s: float = 0.0
    """Seconds from the tick records to the actions and push records (one core)."""
    true_moves: dict[str, list[int]] = field(default_factory=dict)
    """Per kind, [pushes, truly moved, moved by the effect rule, by the with-robot rule, pushes
    left unjudged] (truth keys the kind; see ``_true_moves`` and ``grounding.actions.pushability``)."""
    by_concept: tuple[Pushability, ...] = ()
    """The push records keyed by the concept the robot matched each tracker to (Eq 14's
    recognition; source ``robot``), empty without Eq 14."""
    shapes_cpu_s: float = 0.0
    """CPU seconds the workers spent learning the kinds' shapes (once per worker process)."""
    recognized: dict[str, list[int]] = field(default_factory=dict)
    """Per kind (truth), [trackers on it, matched to a concept, matched to its own kind's]."""
    push_trials: int = 0
    """Push trials (``action_trials.push_specs``), judged for pushability, not learned from."""
    push_simulated_s: float = 0.0
    switches: int = 0
    """Re-matches of a tracker to another concept (``grounding.shapes.recognition``)."""
    babbled: tuple[Pushability, ...] = ()
    """The push records of the babbling trials alone, keyed by kind (no push trial's episodes)."""


def specs_for(
    seed: int, minutes: float, trial_seconds: float, heavy_share: float, loc_source: str = EQ14
) -> list[TrialSpec]:
    """The trials of one seed: ``minutes`` of babbling in trials of ``trial_seconds``."""
    n = max(1, round(minutes * 60.0 / trial_seconds))
    return [TrialSpec(seed, i, trial_seconds, heavy_share, loc_source) for i in range(n)]


def collect(
    specs: Sequence[TrialSpec],
    *,
    workers: int = 1,
    on_trial: Callable[[TrialResult], None] | None = None,
) -> list[TrialResult]:
    """Run the trials, over ``workers`` processes (1: in this process), in the specs' order."""
    results: list[TrialResult] = []
    if workers <= 1:
        for spec in specs:
            result = run_trial(spec)
            results.append(result)
            if on_trial:
                on_trial(result)
        return results
    with trial_pool(workers) as pool:
        for result in pool.map(run_trial, specs, chunksize=4):
            results.append(result)
            if on_trial:
                on_trial(result)
    return results


def learn_seed(
    seed: int,
    results: Sequence[TrialResult],
    config: LearningConfig | None = None,
    push_results: Sequence[TrialResult] = (),
) -> SeedResult:
    """Learn one seed's actions from its babbling trials and measure the push action per object
    kind over the push episodes of those trials and of its push trials (``push_results``: not
    learned from, ``ontogeny.experiments.action_trials.push_specs``).

    ``learn_s`` times all of it after collection: cutting the steps, learning, pushability.
    """
    clock = time.perf_counter()
    hold = (config or LearningConfig()).hold
    every = list(results) + list(push_results)
    parts = [steps_from_log(r.log, hold, i) for i, r in enumerate(every)]
    steps = Steps.concat(parts[: len(results)])
    tried = Steps.concat(parts)  # the babbled samples first, then the push trials'
    kinds: list[str | None] = []
    concepts: list[str | None] = []
    for group, tracker in zip(tried.group.tolist(), tried.tracker.tolist(), strict=True):
        kind = every[group].tracker_kind.get(tracker, "none")
        kinds.append(None if kind == "none" else kind)
        concepts.append(every[group].tracker_concept.get(tracker))
    learning = learn_actions(steps, config)
    push = learning.find("loc", Behaviour.DIR)
    records = (
        push_records(tried, push.action, kinds, source="truth", hold=hold)
        if push is not None
        else ()
    )
    by_concept = (
        push_records(tried, push.action, concepts, source="robot", hold=hold)
        if push is not None and any(c is not None for c in concepts)
        else ()
    )
    babbled = (
        push_records(steps, push.action, kinds[: len(steps)], source="truth", hold=hold)
        if push is not None
        else ()
    )
    learn_s = time.perf_counter() - clock
    truth = _true_moves(tried, push, every, config or LearningConfig()) if push is not None else {}
    return SeedResult(
        seed,
        learning,
        steps,
        kinds[: len(steps)],
        records,
        len(results),
        sum(r.simulated_s for r in results),
        sum(r.cpu_s for r in every),
        expected_found(learning),
        learn_s,
        truth,
        by_concept,
        sum(r.shapes_cpu_s for r in every),
        _recognized(results),
        push_trials=len(push_results),
        push_simulated_s=sum(r.simulated_s for r in push_results),
        switches=sum(r.switches for r in every),
        babbled=babbled,
    )


def _recognized(results: Sequence[TrialResult]) -> dict[str, list[int]]:
    """Per kind, [trackers on an object of it, matched to a concept, matched to its kind's]
    (evaluation: the kinds are the simulator's truth)."""
    out: dict[str, list[int]] = {}
    for r in results:
        for tracker, kind in r.tracker_kind.items():
            if kind == "none":
                continue
            row = out.setdefault(kind, [0, 0, 0])
            concept = r.tracker_concept.get(tracker)
            row[0] += 1
            row[1] += concept is not None
            row[2] += concept == kind
    return out


def _true_moves(
    steps: Steps, push: LearnedAction, results: Sequence[TrialResult], config: LearningConfig
) -> dict[str, list[int]]:
    """Per kind, [push episodes, truly moved, moved by the effect rule, by the with-robot rule,
    unjudged]: the object's true centroid moved more than epsilon along the robot's heading over
    the episode (evaluation only: it reads the simulator's truth), beside what the robot
    perceived (``grounding.actions.pushability``), over the episodes it judged; the last counts those it
    could not (``PushEpisodes.judged``)."""
    episodes = push_episodes(steps, push.action, hold=config.hold)
    ticks = round(config.hold / TICK)
    out: dict[str, list[int]] = {}
    for j, (a, b) in enumerate(zip(episodes.first.tolist(), episodes.last.tolist(), strict=True)):
        trial = results[int(steps.group[a])]
        k0 = int(round(steps.t0[a] / TICK))
        k1 = int(round(steps.t0[b] / TICK)) + ticks
        xy = trial.object_xy
        if k1 >= len(xy):
            continue
        theta = steps.pose0[a, 2]
        along = float((xy[k1] - xy[k0]) @ np.array([math.cos(theta), math.sin(theta)]))
        total = out.setdefault(trial.kind, [0, 0, 0, 0, 0])
        if not episodes.judged[j]:
            total[4] += 1
            continue
        total[0] += 1
        total[1] += int(along > push.action.description.epsilon)
        total[2] += int(episodes.effect[j])
        total[3] += int(episodes.with_robot[j])
    return out


def moved_share_ci95(moved: int, pushes: int) -> list[float] | None:
    """The Wilson score 95 % interval of a moved share (``scipy.stats.binomtest``): with a few
    episodes a kind's share says little, and the interval says how little (None with none)."""
    if pushes <= 0:
        return None
    interval = binomtest(moved, pushes).proportion_ci(confidence_level=0.95, method="wilson")
    return [round(float(interval.low), 4), round(float(interval.high), 4)]


def _moved_row(pushes: int, moved: int) -> dict[str, Any]:
    """A pushability row's counts, its moved share and the share's interval."""
    return {
        "pushes": pushes,
        "moved": moved,
        "moved_share": round(moved / pushes, 4) if pushes else None,
        "moved_share_ci95": moved_share_ci95(moved, pushes),
    }


def pooled_pushability(seeds: Sequence[SeedResult]) -> list[dict[str, Any]]:
    """The push records of every seed, summed per kind, with whether the kind is pushable."""
    totals = _pooled_records(r for result in seeds for r in result.pushability)
    true: dict[str, list[int]] = {}
    for result in seeds:
        for kind, row in result.true_moves.items():
            total = true.setdefault(kind, [0, 0, 0, 0, 0])
            for i, v in enumerate(row):
                total[i] += v

    def true_share(label: str, k: int) -> float | None:
        row = true.get(label, [0] * 5)
        return round(row[k] / row[0], 4) if row[0] else None

    return [
        {
            "label": label,
            **_moved_row(pushes, moved),
            "true_moved_share": true_share(label, 1),
            "effect_share": true_share(label, 2),
            "with_robot_share": true_share(label, 3),
            "unjudged": true.get(label, [0] * 5)[4],
            "pushable_truth": label not in HEAVY_KINDS,
        }
        for label, (pushes, moved) in sorted(totals.items())
    ]


def _pooled_records(records: Iterable[Pushability]) -> dict[str, list[int]]:
    """Push records summed per subject: {label: [pushes, moved]}."""
    totals: dict[str, list[int]] = {}
    for record in records:
        total = totals.setdefault(str(record.subject), [0, 0])
        total[0] += record.pushes
        total[1] += record.moved
    return totals


def pooled_by_concept(seeds: Sequence[SeedResult]) -> list[dict[str, Any]]:
    """The push records keyed by the robot's own concepts (their labels), summed over seeds."""
    totals = _pooled_records(r for result in seeds for r in result.by_concept)
    return [
        {"concept": label, **_moved_row(pushes, moved), "pushable_truth": label not in HEAVY_KINDS}
        for label, (pushes, moved) in sorted(totals.items())
    ]


def pooled_babbled(seeds: Sequence[SeedResult]) -> list[dict[str, Any]]:
    """The babbling trials' push records alone, keyed by kind, summed over seeds: the share
    ``pushability`` gives without the push trials (which are pushed on the object's axis)."""
    totals = _pooled_records(r for result in seeds for r in result.babbled)
    return [
        {"label": label, **_moved_row(pushes, moved), "pushable_truth": label not in HEAVY_KINDS}
        for label, (pushes, moved) in sorted(totals.items())
    ]


def store(kb: Any, result: SeedResult, params: dict[str, Any]) -> dict[str, Any]:
    """Put one seed's actions and push records into the knowledge base; return their ids."""
    run_id = kb.begin_run(Run("eval-actions", result.seed, params))
    ids = kb.assert_actions([a.action for a in result.learning.actions], run_id=run_id)
    push_id = next(
        (
            i
            for i, a in zip(ids, result.learning.actions, strict=True)
            if a.action.description.behaviour is Behaviour.DIR
        ),
        None,
    )
    kb.assert_pushability(result.pushability, run_id=run_id, action_id=push_id)
    if result.by_concept:
        kb.assert_pushability(result.by_concept, run_id=run_id, action_id=push_id)
    kb.end_run(run_id)
    return {"run": run_id, "actions": list(ids)}


def summary(
    seeds: Sequence[SeedResult],
    *,
    minutes: float,
    trial_seconds: float,
    workers: int,
    wall_s: float,
) -> dict[str, Any]:
    """The experiment's ``--json`` object."""
    first = seeds[0]
    names = [name for name, *_ in EXPECTED]
    stable = [all(s.found[name] for s in seeds) for name in names]
    simulated = sum(s.simulated_s + s.push_simulated_s for s in seeds)
    collect_s = sum(s.collect_s for s in seeds)
    learn = [s.learn_s for s in seeds]
    return {
        "actions": [action_json(a) for a in first.learning.actions],
        "dropped": [
            {"percept": d.percept, "behaviour": str(d.behaviour), "reason": d.reason}
            for d in first.learning.dropped
        ],
        "thresholds": [
            {
                "percept": t.percept,
                "behaviour": str(t.behaviour),
                "epsilon": round(t.epsilon, 4),
                "rule": t.rule,
                "samples": t.samples,
            }
            for t in first.learning.thresholds
        ],
        "seeds": [s.seed for s in seeds],
        "per_seed": [
            {
                "seed": s.seed,
                "found": s.found,
                "actions": [action_json(a) for a in s.learning.actions],
                "samples": s.learning.samples,
                "steps": s.learning.steps,
                "trials": s.trials,
                "learn_s": round(s.learn_s, 3),
            }
            for s in seeds
        ],
        "expected": {name: sum(s.found[name] for s in seeds) / len(seeds) for name in names},
        "stable_share": sum(stable) / len(stable),
        "window_targets": window_targets(seeds),
        "simulated_minutes": round(first.simulated_s / 60.0, 3),
        "simulated_minutes_total": round(simulated / 60.0, 3),
        "trials_per_seed": first.trials,
        "push_trials_per_seed": first.push_trials,
        "push_trials_note": "push trials (per kind, the object against the robot's front, the "
        "robot driving ahead 3 s: action_trials.push_specs) are judged for pushability only, "
        "not learned from; simulated_minutes is babbling alone, collect_* cover both",
        "concept_switches": sum(s.switches for s in seeds),
        "trial_seconds": trial_seconds,
        "heavy_share": HEAVY_SHARE,
        "learn_s": round(max(learn), 3),
        "learn_s_median": round(statistics.median(learn), 3),
        "collect_realtime_factor": round(simulated / collect_s, 1) if collect_s else None,
        "collect_cpu_s": round(collect_s, 2),
        "collect_wall_s": round(wall_s, 2),
        "collect_wall_realtime_factor": round(simulated / wall_s, 1) if wall_s else None,
        "workers": workers,
        "collect_realtime_factor_note": "simulated seconds per CPU second of the trials' "
        "processes (babbling and push trials, shapes excluded); with workers > 1 the processes "
        "share the machine's caches and memory, and on a 2-core machine each runs about 30 % "
        "slower than one alone: --workers 1 measures one core by itself",
        "loc_source": first.learning.loc_source,
        "loc_source_note": _loc_note(seeds),
        "loc_eq14_share": round(
            sum(int(s.steps.eq14().sum()) for s in seeds)
            / max(1, sum(len(s.steps) for s in seeds)),
            4,
        ),
        "shapes_cpu_s": round(sum(s.shapes_cpu_s for s in seeds), 2),
        "collect_realtime_factor_with_shapes": round(
            simulated / (collect_s + sum(s.shapes_cpu_s for s in seeds)), 1
        )
        if collect_s
        else None,
        "recognized": {
            kind: {"trackers": n, "matched": m, "own_kind": k}
            for kind, (n, m, k) in sorted(_sum_recognized(seeds).items())
        },
        "pushability": pooled_pushability(seeds),
        "pushability_note": pushability_note(seeds),
        "pushability_by_concept": pooled_by_concept(seeds),
        "pushability_babbling_only": pooled_babbled(seeds),
        "pushability_key": "the object's kind, told by the experimenter (simulator truth), "
        "until shape concepts exist",
        "pushability_rule": "effect" if first.steps.loc_source == EQ14 else "with-robot",
        "pushability_unit": "push episodes (consecutive push steps on one tracker, within the "
        "learned push action's context and control law); moved (pushability_rule): 'effect', "
        "the push's q_b over the episode (loc(tau) moved more than epsilon, within epsilon' of "
        "the heading: used with Eq 14's loc), or 'with-robot', the robot advanced more than "
        "epsilon along its heading and the object at least 3/4 as far (used with the snapshot "
        "centre); effect_share and with_robot_share give both; true_moved_share: the object's "
        "true centroid moved more than epsilon along the heading; unjudged: episodes left out "
        "of pushes because the rule's answer hangs on robot motion the scan did not see (only "
        "odometry gave it, the far view hidden by the object: grounding.actions.pushability)",
        "paper": list(FIGURE_5),
    }


def pushability_note(seeds: Sequence[SeedResult]) -> str:
    """Why some seeds add nothing to ``pushability``: an episode is judged by the learned push
    action's context and control law, so a seed that learned no push judges none. Empty when
    every seed learned one."""
    missing = [s.seed for s in seeds if s.learning.find("loc", Behaviour.DIR) is None]
    if not missing:
        return ""
    which = "every seed" if len(missing) == len(seeds) else f"seeds {missing}"
    return (
        f"no push action (loc(tau) dir[head(rho)]) was learned on {which}, so their push "
        "episodes, babbled and push trials alike, could not be judged and are not counted"
    )


def _sum_recognized(seeds: Sequence[SeedResult]) -> dict[str, list[int]]:
    out: dict[str, list[int]] = {}
    for s in seeds:
        for kind, row in s.recognized.items():
            total = out.setdefault(kind, [0, 0, 0])
            for i, v in enumerate(row):
                total[i] += v
    return out


def _loc_note(seeds: Sequence[SeedResult]) -> str:
    eq14 = sum(int(s.steps.eq14().sum()) for s in seeds)
    n = sum(len(s.steps) for s in seeds)
    if not eq14:
        return (
            "loc(tau) is the centre of the tracker's snapshot circle (no Eq 14 pose in the trials)"
        )
    return (
        f"loc(tau) by Eq 14 (shape matching to the concept the robot matched the tracker to: one "
        f"shape per kind learned once per worker from an inspection occasion) on {eq14} of {n} "
        f"samples; the rest (trackers matched to no concept, views touching the scan's ends) "
        f"have no loc(tau) (not perceived: the snapshot circle's centre is not used)"
    )


def default_workers() -> int:
    """Worker processes: the cores this process may use, at most 2 (a shared machine)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return max(1, min(2, cores))


def run_actions_experiment(
    seeds: Sequence[int],
    *,
    minutes: float = 30.0,
    trial_seconds: float = TRIAL_SECONDS,
    workers: int = 1,
    heavy_share: float = HEAVY_SHARE,
    config: LearningConfig | None = None,
    on_trial: Callable[[TrialResult], None] | None = None,
    loc_source: str = EQ14,
    push_trials: int = PUSH_TRIALS,
) -> tuple[list[SeedResult], float]:
    """Collect every seed's trials (all seeds' trials in one pool) and learn each seed.

    ``loc_source``: ``eq14`` (loc(tau) by shape matching) or ``snapshot-centre`` (the stand-in).
    ``push_trials``: push trials per kind per seed (``action_trials.push_specs``; 0: none).
    Returns the seeds' results and the collection's wall-clock seconds.
    """
    specs = [
        s
        for seed in seeds
        for s in specs_for(seed, minutes, trial_seconds, heavy_share, loc_source)
        + push_specs(seed, push_trials, loc_source)
    ]
    clock = time.perf_counter()
    results = collect(specs, workers=workers, on_trial=on_trial)
    wall = time.perf_counter() - clock
    by_seed: dict[int, list[TrialResult]] = {seed: [] for seed in seeds}
    pushes: dict[int, list[TrialResult]] = {seed: [] for seed in seeds}
    for result in results:
        (pushes if result.spec.push else by_seed)[result.spec.seed].append(result)
    return [learn_seed(seed, by_seed[seed], config, pushes[seed]) for seed in seeds], wall


def delta_samples(result: SeedResult) -> dict[str, np.ndarray]:
    """The deltas the thresholds were chosen over, for the picture."""
    steps = result.steps
    return {
        "angle": steps.delta("angle"),
        "dist": steps.delta("dist"),
        "loc": np.linalg.norm(steps.delta("loc"), axis=1),
    }


def learn_from_runs(
    kb: Any, run_ids: Sequence[int], config: LearningConfig | None = None
) -> dict[str, Any]:
    """Learn actions from stored runs of the knowledge base alone (their percept series, snapshot
    centres and frames' commands), store them, and return the ``--json`` object.

    Raises:
        ActionDataError: a run has no frames (no motor commands).
        ActionLearningError: no babble step of any run began with a tracked object.
    """
    config = config or LearningConfig()
    clock = time.perf_counter()
    logs = [tick_log_from_kb(kb, run) for run in run_ids]
    steps = steps_from_logs(logs, config.hold)
    learning = learn_actions(steps, config)
    learn_s = time.perf_counter() - clock
    ids = kb.assert_actions([a.action for a in learning.actions], run_id=run_ids[0])
    push = learning.find("loc", Behaviour.DIR)
    concepts = [tracker_concepts(kb, run) for run in run_ids]
    keys = [
        concepts[g].get(t)
        for g, t in zip(steps.group.tolist(), steps.tracker.tolist(), strict=True)
    ]
    records: tuple[Pushability, ...] = ()
    if push is not None and any(k is not None for k in keys):
        records = push_records(steps, push.action, keys, source="robot", hold=config.hold)
        push_id = ids[list(learning.actions).index(push)]
        kb.assert_pushability(records, run_id=run_ids[0], action_id=push_id)
    return {
        "runs": list(run_ids),
        "actions": [action_json(a) for a in learning.actions],
        "action_ids": list(ids),
        "dropped": [
            {"percept": d.percept, "behaviour": str(d.behaviour), "reason": d.reason}
            for d in learning.dropped
        ],
        "samples": learning.samples,
        "steps": learning.steps,
        "learn_s": round(learn_s, 3),
        "loc_source": learning.loc_source,
        "pushability": [
            {
                "concept": r.subject,
                "pushes": r.pushes,
                "moved": r.moved,
                "moved_share": r.moved_share,
            }
            for r in records
        ],
        "pushability_key": "the concept of each push episode's tracker (its shape's nearest "
        "membership in the KB)"
        if records
        else "no push episode on a tracker with a concept (no push action, or no shape "
        "memberships in these runs): nothing keyed",
    }


def tracker_concepts(kb: Any, run_id: int) -> dict[int, int]:
    """Each tracker of a run whose shape is a member of a concept: that concept's id (the
    nearest membership, when a shape has several)."""
    shapes = {s.id: s.tracker for s in kb.shapes(run_id) if s.id is not None}
    best: dict[int, tuple[float, int]] = {}
    for m in kb.memberships():
        tracker = shapes.get(m.shape if isinstance(m.shape, int) else m.shape.id)
        concept = m.concept if isinstance(m.concept, int) else m.concept.id
        if tracker is None or concept is None:
            continue
        if tracker not in best or m.distance < best[tracker][0]:
            best[tracker] = (m.distance, concept)
    return {tracker: concept for tracker, (_, concept) in best.items()}
