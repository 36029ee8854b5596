"""A small knowledge base for the serve tests and bench: a concept with a real shape, an action
with its run's deltas, and a plan whose trace names a tracker and the labelled concept."""

from __future__ import annotations

import math

import numpy as np

from kb.ontology import (
    Action,
    Behaviour,
    Concept,
    Constraint,
    Context,
    ControlLaw,
    Description,
    Label,
    Membership,
    Percept,
    Plan,
    PlanStatus,
    PlanStep,
    Run,
    Shape,
    SituatedView,
    Tracker,
)
from kb.store import KnowledgeBase

BIN_RADIUS = 0.23
BEAMS = 181


def _scan_of_disc(pose: tuple[float, float, float], centre: tuple[float, float]) -> tuple:
    """The laser's ranges (181 beams, -90..90 degrees) of a disc in empty space, and its support."""
    x, y, th = pose
    ranges, support = [], []
    for i in range(BEAMS):
        a = th + math.radians(i - 90)
        dx, dy = math.cos(a), math.sin(a)
        fx, fy = x - centre[0], y - centre[1]
        b = fx * dx + fy * dy
        c = fx * fx + fy * fy - BIN_RADIUS**2
        disc = b * b - c
        if disc >= 0 and -b - math.sqrt(disc) > 0:
            ranges.append(-b - math.sqrt(disc))
            support.append(i)
        else:
            ranges.append(8.0)
    return tuple(ranges), tuple(support)


def disc_shape(tracker: int) -> Shape:
    """A disc seen from four poses around it (a real shape: ``pack`` accepts its views)."""
    centre = (3.0, 2.0)
    views = []
    for k, bearing in enumerate((0.0, 1.2, 2.4, 3.6)):
        px, py = centre[0] - 1.2 * math.cos(bearing), centre[1] - 1.2 * math.sin(bearing)
        pose = (px, py, bearing)
        ranges, support = _scan_of_disc(pose, centre)
        views.append(SituatedView(tracker, float(k), (px, py), bearing, support, ranges))
    return Shape(tracker, tuple(views), 1e-5)


def build(url: str, percepts: int = 0, seed: int = 0) -> dict[str, int]:
    """Write the small KB at ``url``; ``percepts`` extra rows of percepts (for the bench)."""
    rng = np.random.default_rng(seed)
    with KnowledgeBase.open(url) as kb:
        run = kb.begin_run(Run("recycle-bin", seed=seed))
        kb.record_batch(
            run,
            trackers=[Tracker(1, 0.0, 9.0), Tracker(7, 2.0)],
            percepts=[Percept(7, 2.0, "dist", 1.5), Percept(None, 2.0, "loc", (1.0, 2.0))],
        )
        if percepts:
            batch = 100_000
            for start in range(0, percepts, batch):
                n = min(batch, percepts - start)
                t = (start + np.arange(n)) * 0.1
                values = rng.uniform(0.2, 6.0, n)
                kb.record_batch(
                    run,
                    percepts=[Percept(7, float(t[i]), "dist", float(values[i])) for i in range(n)],
                )
        tracker_ids = {t.id: t for t in kb.trackers(run)}
        del tracker_ids
        (shape_id,) = kb.assert_shapes(run, [disc_shape(7)])
        (concept_id,) = kb.assert_concepts([Concept("shape", shape_id, 0.02)])
        kb.assert_memberships([Membership(shape_id, concept_id, 0.0)])
        kb.assert_labels([Label("recycle-bin", concept_id, "truth")])
        deltas = rng.normal(0.0, 0.05, 400)
        babble = kb.begin_run(
            Run(
                "eval-actions",
                seed=seed,
                params={
                    "minutes": 1.0,
                    "deltas": {"dist": [round(float(v), 5) for v in deltas]},
                    "thresholds": [
                        {"percept": "dist", "behaviour": "down", "epsilon": 0.08,
                         "rule": "parzen-minimum"},
                    ],
                },
            )
        )  # fmt: skip
        (action_id,) = kb.assert_actions(
            [
                Action(
                    Description("dist", Behaviour.DOWN, 0.08),
                    Context((Constraint("angle", ">=", 60.0), Constraint("angle", "<=", 120.0))),
                    ControlLaw(0.2, 0.0),
                    precision=0.9,
                    recall=0.8,
                    repeatability=0.95,
                )
            ],
            run_id=babble,
        )
        path = [[0.1 * k, 1.0 + 0.1 * k, 2.0, 0.0, 3.0, 2.0] for k in range(12)]
        plan = Plan(
            "approach recycle-bin",
            PlanStatus.SOLVED,
            (
                PlanStep(
                    "goal",
                    "dist(tau_recycle-bin) <= 1",
                    data={"path": path, "scenario": "recycle-bin"},
                    t_start=0.0,
                ),  # fmt: skip
                PlanStep(
                    "bind",
                    "recycle-bin -> tracker 7 (concept 1, d = 0.001)",
                    parent=0,
                    data={"tracker": 7},
                    t_start=0.0,
                ),  # fmt: skip
                PlanStep("decide", "dist(tau7) 2.0 is above 1: down", parent=0, order=1),
                PlanStep("action", "dist(tau) down; drive = 0.2 m/s", parent=2),
                PlanStep("check", "angle >= 60: observed 90", parent=3, data={"holds": True}),
                PlanStep(
                    "outcome", "succeeded: dist(tau7) = 0.98", parent=0, order=2, t_start=1.1
                ),  # fmt: skip
            ),
            "succeeded: dist(tau7) = 0.98",
        )
        plan_id = kb.assert_plan(plan)
    return {"run": run, "concept": concept_id, "action": action_id, "plan": plan_id}
