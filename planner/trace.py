"""Explanation traces: the tree of what the planner did and why, built as it goes, printed and as JSON.

A trace is a ``kb.ontology.Plan`` whose ``PlanStep``s form a tree by ``parent``: the goal; each
decision with the action chosen and why (the difference it reduces, its U); each precondition
with the value observed then, satisfied or not; the subgoals; the poses simulated and the one
chosen with its predicted percepts; the execution segments (the skill that ran, in their data's
``skill``, start and end time, the percept before and after); each replan and its cause; the
outcome. ``Trace`` builds one step by step (a step's data may be filled in until the trace is
frozen); ``tree`` prints it as ``rich`` does a tree (each node one line, the value that decided it
beside), ``as_json`` gives it as plain data. ``fmt`` and ``percepts_record`` are how a value and a
situation's percepts are written into a step.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from rich.tree import Tree

from kb.ontology import Plan, PlanStatus, PlanStep
from planner.backchain import Check
from planner.situation import Situation

KINDS = (
    "goal", "bind", "look", "decide", "action", "check", "subgoal", "simulate", "pose",
    "path", "segment", "replan", "outcome",
)  # fmt: skip
"""The kinds of trace steps the planner writes."""

_MARKS = {True: "[green]✓[/]", False: "[red]✗[/]"}


@dataclass
class _Step:
    kind: str
    summary: str
    parent: int | None
    order: int
    data: dict[str, Any] = field(default_factory=dict)
    t_start: float | None = None
    t_end: float | None = None


class Trace:
    """A growing explanation trace.

    >>> trace = Trace("face bin")
    >>> root = trace.add("goal", "angle(tau_bin) within 10 of 90")
    >>> trace.add("outcome", "succeeded", parent=root)
    1
    >>> [s.kind for s in trace.plan(PlanStatus.SOLVED).steps]
    ['goal', 'outcome']
    """

    def __init__(self, goal: str) -> None:
        self.goal = goal
        self._steps: list[_Step] = []
        self._children: dict[int | None, int] = {}

    def __len__(self) -> int:
        return len(self._steps)

    def add(
        self,
        kind: str,
        summary: str,
        *,
        parent: int | None = None,
        data: Mapping[str, Any] | None = None,
        t_start: float | None = None,
        t_end: float | None = None,
    ) -> int:
        """Append a step under ``parent``; return its index."""
        order = self._children.get(parent, 0)
        self._children[parent] = order + 1
        self._steps.append(_Step(kind, summary, parent, order, dict(data or {}), t_start, t_end))
        return len(self._steps) - 1

    def update(
        self, index: int, *, summary: str | None = None, t_end: float | None = None, **data: Any
    ) -> None:
        """Fill in a step: its summary, end time, more data."""
        step = self._steps[index]
        if summary is not None:
            step.summary = summary
        if t_end is not None:
            step.t_end = t_end
        step.data.update(data)

    def data(self, index: int) -> dict[str, Any]:
        return self._steps[index].data

    def steps(self) -> tuple[PlanStep, ...]:
        return tuple(
            PlanStep(s.kind, s.summary, s.parent, s.order, dict(s.data), s.t_start, s.t_end)
            for s in self._steps
        )

    def plan(self, status: PlanStatus, reason: str = "", plan_id: int | None = None) -> Plan:
        return Plan(self.goal, status, self.steps(), reason, id=plan_id)


def _time(step: PlanStep) -> str:
    if step.t_start is None:
        return ""
    if step.t_end is None or step.t_end == step.t_start:
        return f" [dim]t={step.t_start:.1f}[/]"
    return f" [dim]t={step.t_start:.1f}-{step.t_end:.1f}[/]"


def _label(step: PlanStep) -> str:
    kind = step.kind
    mark = ""
    if "holds" in step.data and isinstance(step.data["holds"], bool):
        mark = _MARKS[step.data["holds"]] + " "
    colour = {"outcome": "bold", "replan": "yellow", "goal": "bold cyan", "decide": "cyan"}.get(
        kind, ""
    )
    head = f"[{colour}]{kind}[/]" if colour else kind
    return f"{mark}{head}: {_escape(step.summary)}{_time(step)}"


def _escape(text: str) -> str:
    return text.replace("[", "\\[")


def tree(plan: Plan, *, title: str | None = None) -> Tree:
    """The trace as a ``rich.tree.Tree``: one line per step, children by their order."""
    status = f"plan {plan.id}: " if plan.id is not None else ""
    root = Tree(
        title
        or f"[bold]{status}{_escape(plan.goal)}[/] -> {plan.status}"
        + (f": {_escape(plan.reason)}" if plan.reason else "")
    )
    nodes: dict[int, Tree] = {}
    children: dict[int | None, list[int]] = {}
    for i, step in enumerate(plan.steps):
        children.setdefault(step.parent, []).append(i)

    def grow(parent: int | None, into: Tree) -> None:
        for i in sorted(children.get(parent, ()), key=lambda k: (plan.steps[k].order, k)):
            nodes[i] = into.add(_label(plan.steps[i]))
            grow(i, nodes[i])

    grow(None, root)
    return root


def as_json(plan: Plan) -> dict[str, Any]:
    """The plan as plain data: goal, status, reason and the steps (kind, summary, parent, ...)."""
    return {
        "plan_id": plan.id,
        "goal": plan.goal,
        "status": str(plan.status),
        "reason": plan.reason,
        "steps": [
            {
                "step": i,
                "kind": s.kind,
                "summary": s.summary,
                "parent": s.parent,
                "order": s.order,
                "t_start": s.t_start,
                "t_end": s.t_end,
                "data": dict(s.data),
            }
            for i, s in enumerate(plan.steps)
        ],
    }


def fmt(value: object) -> str:
    """A percept's value as a trace writes it: three significant figures, a point as (x, y)."""
    if value is None:
        return "not perceived"
    if isinstance(value, tuple | list):
        return "(" + ", ".join(f"{float(v):.3g}" for v in value) + ")"
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


def _r(value: float | None) -> float | None:
    return None if value is None else round(float(value), 4)


def percepts_record(s: Situation) -> dict[str, object]:
    """What a step records of a situation: the robot's pose, angle, dist and loc(tau)."""
    return {
        "pose": [round(v, 4) for v in s.pose],
        "angle": _r(s.percepts.get("angle")),
        "dist": _r(s.percepts.get("dist")),
        "loc": None if s.loc is None else [round(v, 4) for v in s.loc],
    }


def checks_summary(checks: Sequence[Check]) -> str:
    """Preconditions in one line: ``dist <= 0.22 ✓ (0.2), angle >= 77 ✗ (70)``."""
    return ", ".join(f"{c.what} {'✓' if c.holds else '✗'} ({fmt(c.value)})" for c in checks)
