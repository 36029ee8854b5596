"""Goals and plans with their explanation traces."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import Connection, func, insert, select, update

from kb.errors import KnowledgeBaseError, UnknownNameError
from kb.ontology import PerceptGoal, Plan, PlanStatus, PlanStep
from kb.schema import GoalRow, PlanRow, PlanStepRow
from kb.store.codecs import _index, _json, _percept_goal_from, _percept_goal_json
from kb.store.engines import Engines

_MAX_ORDER = 2**31 - 1  # a step's order: a 32-bit INTEGER on every backend; 10 digits in the trace


@dataclass(frozen=True)
class StoredGoal:
    """A goal as stored: the user's text and its compiled form (percept goals where it is those)."""

    id: int
    text: str
    compiled: tuple[PerceptGoal, ...] | Any
    created: datetime


class Plans(Engines):
    """Goals as written and compiled; plans and their explanation traces."""

    def assert_goal(self, text_: str, compiled: PerceptGoal | Sequence[PerceptGoal] | Any) -> int:
        """Store a goal's text and its compiled form (percept goals, or any JSON); return its id."""
        if isinstance(compiled, PerceptGoal):
            compiled = [compiled]
        if (
            isinstance(compiled, Sequence)
            and not isinstance(compiled, str)
            and all(isinstance(g, PerceptGoal) for g in compiled)
        ):
            compiled = [_percept_goal_json(g) for g in compiled]
        compiled = _json(compiled, "a goal's compiled form")
        with self._writing("the goal") as conn:
            return int(
                conn.execute(
                    insert(GoalRow.__table__), {"text": text_, "compiled": compiled}
                ).inserted_primary_key[0]
            )

    def goal(self, goal_id: int) -> StoredGoal:
        """The goal ``goal_id``; ``UnknownNameError`` if there is none."""
        with self._engine.connect() as conn:
            row = conn.execute(
                select(GoalRow.text, GoalRow.compiled, GoalRow.created).where(GoalRow.id == goal_id)
            ).first()
        if row is None:
            raise UnknownNameError(f"no goal {goal_id} in the knowledge base")
        text_, compiled, created = row
        goals = [_percept_goal_from(g) for g in compiled] if isinstance(compiled, list) else [None]
        if goals and all(g is not None for g in goals):
            compiled = tuple(goals)
        return StoredGoal(goal_id, text_, compiled, created)

    def assert_plan(self, plan: Plan, *, goal_id: int | None = None) -> int:
        """Store a plan with its explanation trace; return its id."""
        status = self._status(plan.status)
        with self._writing("the plan") as conn:
            row = {
                "goal_id": goal_id,
                "goal": plan.goal,
                "status": status,
                "reason": plan.reason,
                "created": datetime.now(UTC),
            }
            if plan.id is not None:
                row["id"] = plan.id
            plan_id = int(conn.execute(insert(PlanRow.__table__), row).inserted_primary_key[0])
            self._insert_steps(conn, plan_id, 0, plan.steps)
        return plan_id

    def update_plan(
        self,
        plan_id: int,
        *,
        status: PlanStatus | None = None,
        reason: str | None = None,
        steps: Sequence[PlanStep] = (),
    ) -> None:
        """Change a plan's status or reason and append steps (their ``parent`` indexes the whole plan)."""
        values: dict[str, Any] = {}
        if status is not None:
            values["status"] = self._status(status)
        if reason is not None:
            values["reason"] = reason
        with self._writing("the plan's update") as conn:
            if conn.scalar(select(PlanRow.id).where(PlanRow.id == plan_id)) is None:
                raise UnknownNameError(f"no plan {plan_id} in the knowledge base")
            if values:
                conn.execute(
                    update(PlanRow.__table__).where(PlanRow.id == plan_id).values(**values)
                )
            first = (
                conn.scalar(
                    select(func.count())
                    .select_from(PlanStepRow)
                    .where(PlanStepRow.plan_id == plan_id)
                )
                or 0
            )
            self._insert_steps(conn, plan_id, int(first), steps)

    @staticmethod
    def _status(status: object) -> str:
        if str(status) not in set(PlanStatus):
            raise KnowledgeBaseError(
                f"a plan's status must be one of {[str(s) for s in PlanStatus]}, actual value: {status!r}"
            )
        return str(status)

    @staticmethod
    def _insert_steps(
        conn: Connection, plan_id: int, first: int, steps: Sequence[PlanStep]
    ) -> None:
        count = first + len(steps)
        rows = []
        for i, step in enumerate(steps):
            position = first + i
            record = f"step {position} of plan {plan_id} ({step.kind}: {step.summary})"
            if step.parent is not None and not (
                0 <= step.parent < count and step.parent != position
            ):
                raise KnowledgeBaseError(
                    f"a step's parent must be another step of the plan (0..{count - 1}), actual value: {step.parent} in {record}"
                )
            data = _json(dict(step.data), f"the data of {record}")
            try:
                order = _index(step.order)
            except TypeError:
                order = -1
            if not 0 <= order <= _MAX_ORDER:
                raise KnowledgeBaseError(
                    f"a step's order must be an integer in 0..{_MAX_ORDER}, actual value: {step.order!r} in {record}"
                )
            rows.append(
                {
                    "plan_id": plan_id,
                    "position": position,
                    "parent": step.parent,
                    "order": order,
                    "kind": step.kind,
                    "summary": step.summary,
                    "data": data,
                    "t_start": None if step.t_start is None else float(step.t_start),
                    "t_end": None if step.t_end is None else float(step.t_end),
                }
            )
        # Parents before children: the tree's foreign key is checked row by row.
        placed: set[int] = set(range(first))
        ordered: list[dict] = []
        pending = rows
        while pending:
            ready = [r for r in pending if r["parent"] is None or r["parent"] in placed]
            if not ready:
                raise KnowledgeBaseError(
                    f"a plan's steps must form a tree, actual cycle through steps {sorted(r['position'] for r in pending)}"
                )
            ordered.extend(ready)
            placed.update(r["position"] for r in ready)
            pending = [r for r in pending if r["position"] not in placed]
        if ordered:
            conn.execute(insert(PlanStepRow.__table__), ordered)

    def plan(self, plan_id: int) -> Plan:
        """The plan ``plan_id`` with its steps; ``UnknownNameError`` if there is none."""
        s = PlanStepRow
        with self._engine.connect() as conn:
            row = conn.execute(
                select(PlanRow.goal, PlanRow.status, PlanRow.reason).where(PlanRow.id == plan_id)
            ).first()
            if row is None:
                raise UnknownNameError(f"no plan {plan_id} in the knowledge base")
            steps = conn.execute(
                select(s.kind, s.summary, s.parent, s.order, s.data, s.t_start, s.t_end)
                .where(s.plan_id == plan_id)
                .order_by(s.position)
            )
            trace = tuple(
                PlanStep(k, summary, parent, order, data or {}, t0, t1)
                for k, summary, parent, order, data, t0, t1 in steps
            )
        goal, status, reason = row
        return Plan(goal, PlanStatus(status), trace, reason, id=plan_id)

    def plans(self) -> tuple[Plan, ...]:
        """Every plan with its steps, by id."""
        with self._engine.connect() as conn:
            ids = conn.scalars(select(PlanRow.id).order_by(PlanRow.id)).all()
        return tuple(self.plan(plan_id) for plan_id in ids)
