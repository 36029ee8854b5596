"""What the plugin's pages show, read from the knowledge base: plans, concepts, actions, pictures.

Plain functions over an open ``KnowledgeBase`` (no web framework here): each returns the page's
context as plain data, or a PNG's bytes, so they are testable without a server. Every read goes
through the store's API or its read-only user-SQL guard (``KnowledgeBase.query``).
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from kb.errors import UnknownNameError
from kb.ontology import Plan
from kb.store import KnowledgeBase

TRACKER_IN_TEXT = re.compile(r"\btau_?(\d+)\b|\btracker (\d+)\b")
CONCEPT_IN_TEXT = re.compile(r"\bconcept (\d+)\b")


def _rows(kb: KnowledgeBase, sql: str, params: dict[str, Any] | None = None) -> list[dict]:
    columns, rows = kb.query(sql, params)
    return [dict(zip(columns, row, strict=True)) for row in rows]


def _png(draw: Any) -> bytes:
    """Run ``draw(path)`` into a temporary PNG; return its bytes."""
    with tempfile.TemporaryDirectory(prefix="ontogeny-serve-") as folder:
        path = Path(folder) / "picture.png"
        draw(path)
        return path.read_bytes()


def _step_tree(plan: Plan) -> list[dict]:
    """The trace as nested nodes (kind, summary, times, data, children), siblings by order."""
    nodes = [
        {
            "index": i,
            "kind": s.kind,
            "summary": s.summary,
            "t_start": s.t_start,
            "t_end": s.t_end,
            "holds": s.data.get("holds") if isinstance(s.data, dict) else None,
            "children": [],
        }
        for i, s in enumerate(plan.steps)
    ]
    roots: list[dict] = []
    for i, step in sorted(enumerate(plan.steps), key=lambda p: (p[1].order, p[0])):
        (roots if step.parent is None else nodes[step.parent]["children"]).append(nodes[i])
    return roots


def named_in_plan(kb: KnowledgeBase, plan: Plan) -> dict[str, list]:
    """The trackers (their numbers) and concepts (ids, with labels) a plan's trace names.

    Trackers: a step's ``tracker`` datum, or ``tau_N``/``tracker N`` in its text. Concepts:
    ``concept N`` in the text, and the concepts of the labels the goal names.
    """
    trackers: set[int] = set()
    concepts: set[int] = set()
    texts = [plan.goal, plan.reason]
    for step in plan.steps:
        texts.append(step.summary)
        value = step.data.get("tracker") if isinstance(step.data, dict) else None
        if isinstance(value, int) and not isinstance(value, bool):
            trackers.add(value)
    for text in texts:
        for match in TRACKER_IN_TEXT.finditer(text or ""):
            trackers.add(int(match.group(1) or match.group(2)))
        concepts.update(int(m.group(1)) for m in CONCEPT_IN_TEXT.finditer(text or ""))
    labels = {lab.name: lab for lab in kb.labels()}
    named_labels = sorted(
        n for n in labels if re.search(rf"(?<![\w-]){re.escape(n)}(?![\w-])", plan.goal)
    )
    for name in named_labels:
        concept = labels[name].concept
        concepts.add(int(concept if isinstance(concept, int) else concept.id))  # type: ignore[arg-type]
    known = {c.id for c in kb.concepts()}
    return {
        "trackers": sorted(trackers),
        "concepts": sorted(c for c in concepts if c in known),
        "labels": named_labels,
    }


def plan_page(kb: KnowledgeBase, plan_id: int) -> dict[str, Any]:
    """A plan's page: its goal, status, reason, trace tree, and what it names."""
    plan = kb.plan(plan_id)
    from ontogeny.pictures.plan import trace_text

    return {
        "plan_id": plan_id,
        "goal": plan.goal,
        "status": str(plan.status),
        "reason": plan.reason,
        "tree": _step_tree(plan),
        "text": trace_text(plan, width=110),
        "steps": len(plan.steps),
        "named": named_in_plan(kb, plan),
    }


def plan_png(kb: KnowledgeBase, plan_id: int) -> bytes:
    """The plan drawn like Figure 7 (as ``ontogeny trace --out`` draws it)."""
    from ontogeny.pictures.plan import draw_plan
    from sim.errors import SimError
    from sim.scenario import load_scenario

    plan = kb.plan(plan_id)
    name = plan.steps[0].data.get("scenario") if plan.steps else None
    try:
        scenario = load_scenario(str(name)) if name else None
    except SimError:
        scenario = None
    return _png(lambda path: draw_plan(plan, path, scenario=scenario))


def concept_page(kb: KnowledgeBase, concept_id: int) -> dict[str, Any]:
    """A concept's page: its row of ``v_concepts``, its members and where they came from."""
    rows = _rows(kb, "SELECT * FROM v_concepts WHERE concept_id = :id", {"id": concept_id})
    if not rows:
        raise UnknownNameError(f"no concept {concept_id} in the knowledge base")
    members = _rows(
        kb,
        "SELECT m.shape_id, m.distance, h.tracker_id, t.run_id, t.number AS tracker, "
        "h.inconsistency FROM memberships m JOIN shapes h ON h.id = m.shape_id "
        "JOIN trackers t ON t.id = h.tracker_id WHERE m.concept_id = :id ORDER BY m.distance",
        {"id": concept_id},
    )
    return {"concept": rows[0], "members": members}


def concept_png(kb: KnowledgeBase, concept_id: int) -> bytes:
    """The concept's prototype shape in the object frame, drawn as Figure 4 draws a kind's."""
    from grounding.shapes.shape import pack
    from ontogeny.pictures.shapes import save_shapes

    concept = next((c for c in kb.concepts() if c.id == concept_id), None)
    if concept is None:
        raise UnknownNameError(f"no concept {concept_id} in the knowledge base")
    prototype = concept.prototype if isinstance(concept.prototype, int) else concept.prototype.id
    shape = next(s for s in kb.shapes() if s.id == prototype)
    names = ", ".join(lab.name for lab in kb.labels() if lab.concept == concept_id)
    # The key is not a catalogue kind, so no true outline is drawn: the KB holds no truth.
    key = f"concept {concept_id}" + (f" ({names})" if names else "")
    model = pack(shape.views).in_object_frame()
    title = f"prototype: shape {prototype}\n(object frame)"
    return _png(lambda path: save_shapes({key: [model]}, path, title=title))


def action_page(kb: KnowledgeBase, action_id: int) -> dict[str, Any]:
    """An action's page: its row of ``v_actions`` and its context's constraints."""
    rows = _rows(kb, "SELECT * FROM v_actions WHERE action_id = :id", {"id": action_id})
    if not rows:
        raise UnknownNameError(f"no action {action_id} in the knowledge base")
    constraints = _rows(
        kb,
        "SELECT position, percept, op, value FROM constraints WHERE action_id = :id "
        "ORDER BY position",
        {"id": action_id},
    )
    extra = _rows(kb, "SELECT epsilon, direction, epsilon_prime FROM actions WHERE id = :id",
                  {"id": action_id})[0]  # fmt: skip
    return {
        "action": rows[0] | extra,
        "constraints": constraints,
        "has_deltas": bool(_deltas(kb, rows[0]["run_id"])),
    }


def _deltas(kb: KnowledgeBase, run_id: int | None) -> dict:
    if run_id is None:
        return {}
    try:
        params = kb.run(int(run_id)).params
    except UnknownNameError:
        return {}
    deltas = params.get("deltas")
    return params if isinstance(deltas, dict) and deltas else {}


def action_png(kb: KnowledgeBase, action_id: int) -> bytes | None:
    """The delta histograms of the run that learned the action, its epsilon marked (None when
    the run kept no deltas: runs stored before they were kept)."""
    from ontogeny.pictures.actions import save_deltas

    row = _rows(kb, "SELECT run_id, percept, behaviour, epsilon FROM actions WHERE id = :id",
                {"id": action_id})  # fmt: skip
    if not row:
        raise UnknownNameError(f"no action {action_id} in the knowledge base")
    params = _deltas(kb, row[0]["run_id"])
    if not params:
        return None
    deltas = {k: np.asarray(v, dtype=np.float64) for k, v in params["deltas"].items()}
    thresholds = [
        SimpleNamespace(**t, grid=(), density=())
        for t in params.get("thresholds", [])
        if t.get("percept") == row[0]["percept"] and t.get("behaviour") == row[0]["behaviour"]
    ]
    title = f"action {action_id}: delta over the babble steps of run {row[0]['run_id']}"
    return _png(lambda path: save_deltas(deltas, thresholds, path, title))


def index_page(kb: KnowledgeBase) -> dict[str, Any]:
    """The front page: every plan, concept and action, one line each."""
    plans = _rows(kb, "SELECT id AS plan_id, goal, status, reason FROM plans ORDER BY id")
    concepts = _rows(
        kb, "SELECT concept_id, percept, labels, members FROM v_concepts ORDER BY concept_id"
    )
    actions = _rows(kb, "SELECT action_id, d, c, utility FROM v_actions ORDER BY action_id")
    return {"plans": plans, "concepts": concepts, "actions": actions}
