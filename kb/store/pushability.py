"""Pushability: the push action's record per concept or label (``kb.pushability``), in the façade."""

from __future__ import annotations

from collections.abc import Iterable

from kb.pushability import Pushability, insert_pushability, pushable, select_pushability
from kb.store.engines import Engines


class Pushabilities(Engines):
    """The push action's tries and successes per concept (or, before concepts, per label)."""

    def assert_pushability(
        self,
        records: Iterable[Pushability],
        *,
        run_id: int | None = None,
        action_id: int | None = None,
    ) -> int:
        """Record the push action's tries and successes per concept (or label); return how many."""
        with self._writing("the pushability records") as conn:
            return insert_pushability(conn, records, run_id=run_id, action_id=action_id)

    def pushability(self) -> tuple[Pushability, ...]:
        """Every concept's (or label's) push record, summed."""
        with self._engine.connect() as conn:
            return select_pushability(conn)

    def pushable(self, concept: int | str, source: str | None = None) -> tuple[int, float | None]:
        """(pushes, moved_share) of a concept id or label, of every source or of ``source``
        alone (``robot``, ``truth``); (0, None) when never pushed."""
        with self._engine.connect() as conn:
            return pushable(conn, concept, source)
