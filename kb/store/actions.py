"""Learned actions <D, C, H> with their contexts."""

from __future__ import annotations

from collections.abc import Iterable

from sqlalchemy import insert, select

from kb import ontology
from kb.errors import KnowledgeBaseError
from kb.ontology import (
    OPERATORS,
    Action,
    Behaviour,
    Constraint,
    Context,
    ControlLaw,
    Description,
)
from kb.schema import ActionRow, ConstraintRow
from kb.store.engines import Engines


class Actions(Engines):
    """Learned actions and their contexts."""

    def assert_actions(
        self, actions: Iterable[Action], *, run_id: int | None = None
    ) -> tuple[int, ...]:
        """Insert learned actions with their contexts; return their ids."""
        ids = []
        with self._writing("the actions") as conn:
            for index, action in enumerate(actions):
                row, constraints = self._action_row(index, action, run_id)
                if action.id is not None:
                    row["id"] = action.id
                action_id = int(
                    conn.execute(insert(ActionRow.__table__), row).inserted_primary_key[0]
                )
                if constraints:
                    conn.execute(
                        insert(ConstraintRow.__table__),
                        [{**c, "action_id": action_id} for c in constraints],
                    )
                ids.append(action_id)
        return tuple(ids)

    @staticmethod
    def _action_row(index: int, action: Action, run_id: int | None) -> tuple[dict, list[dict]]:
        d, h = action.description, action.control_law
        record = f"action {index} of the batch ({d.percept} {d.behaviour})"
        constraints = []
        for position, c in enumerate(action.context.constraints):
            # Constraint checks both when it is built; these guard a context the store cannot
            # take (a record changed since), and name the action it is in.
            if c.op not in OPERATORS:
                raise KnowledgeBaseError(
                    f"a constraint's operator must be one of {OPERATORS}, actual value: {c.op!r} in constraint {position} of {record}"
                )
            kind = ontology.PERCEPT_KINDS.get(c.percept)
            if kind is None or kind.vector:  # a context bounds scalar percepts (Eq 18)
                raise KnowledgeBaseError(
                    f"a constraint's percept must be a scalar percept, one of {_scalars()}, actual value: {c.percept!r} in constraint {position} of {record}"
                )
            constraints.append(
                {
                    "position": position,
                    "percept": c.percept,
                    "op": c.op,
                    "value": float(c.value),
                }
            )
        row = {
            "run_id": run_id,
            "percept": d.percept,
            "behaviour": str(d.behaviour),
            "epsilon": float(d.epsilon),
            "direction": d.direction,
            "epsilon_prime": None if d.epsilon_prime is None else float(d.epsilon_prime),
            "drive": float(h.drive),
            "turn": float(h.turn),
            **{
                name: float(getattr(action, name))
                for name in ("precision", "recall", "repeatability")
            },
            "utility": float(action.utility),
            "description": str(d),
            "context": str(action.context),
            "control_law": str(h),
        }
        return row, constraints

    def latest_learning(self) -> tuple[int | None, tuple[Action, ...]]:
        """The newest learning's actions: those stored with the run of the newest action (a
        learning stores its actions in one batch with its run), and that run's id (None: the
        newest action has no run, and then the actions without one). Empty without actions."""
        with self._engine.connect() as conn:
            row = conn.execute(
                select(ActionRow.run_id).order_by(ActionRow.id.desc()).limit(1)
            ).first()
        if row is None:
            return None, ()
        return row[0], self.actions(run_id=row[0])

    def actions(
        self, percept: str | None = None, *, run_id: int | None | bool = False
    ) -> tuple[Action, ...]:
        """Stored actions by id, or those whose description is on ``percept``; with ``run_id``
        (an id, or None: those without a run) only the actions stored with that run."""
        a, c = ActionRow, ConstraintRow
        query = select(
            a.id,
            a.percept,
            a.behaviour,
            a.epsilon,
            a.direction,
            a.epsilon_prime,
            a.drive,
            a.turn,
            a.precision,
            a.recall,
            a.repeatability,
        ).order_by(a.id)
        if percept is not None:
            query = query.where(a.percept == percept)
        if run_id is None:
            query = query.where(a.run_id.is_(None))
        elif run_id is not False:
            query = query.where(a.run_id == run_id)
        with self._engine.connect() as conn:
            rows = conn.execute(query).all()
            contexts: dict[int, list[Constraint]] = {row[0]: [] for row in rows}
            constraint_query = select(c.action_id, c.percept, c.op, c.value).order_by(
                c.action_id, c.position
            )
            if percept is not None or run_id is not False:
                constraint_query = constraint_query.where(c.action_id.in_(list(contexts)))
            for action_id, p, op, value in conn.execute(constraint_query):
                contexts[action_id].append(Constraint(p, op, value))
        return tuple(
            Action(
                Description(p, Behaviour(b), eps, direction, eps_prime),
                Context(tuple(contexts[action_id])),
                ControlLaw(drive, turn),
                precision,
                recall,
                repeatability,
                id=action_id,
            )  # fmt: skip
            for action_id, p, b, eps, direction, eps_prime, drive, turn, precision, recall, repeatability in rows
        )


def _scalars() -> tuple[str, ...]:
    """The scalar percepts, as the registry has them now."""
    return tuple(n for n, k in ontology.PERCEPT_KINDS.items() if not k.vector)
