"""Runs: their records, and the per-run caches of tracker keys and beam bounds."""

from __future__ import annotations

from collections.abc import Mapping
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import insert, select, update

from kb.errors import UnknownNameError
from kb.ontology import Run
from kb.schema import RunRow, TrackerRow
from kb.store.codecs import MAX_BEAMS, _Beams, _json
from kb.store.engines import Engines


class Runs(Engines):
    """Beginning, ending and listing runs; a run's tracker keys and beam bound."""

    def begin_run(self, run: Run) -> int:
        """Record the start of a run; return its id."""
        params = _json(dict(run.params), "a run's params")  # source and n_beams: checked by Run
        with self._writing("the run") as conn:
            row = {
                "source": run.source,
                "seed": run.seed,
                "params": params,
                "began": datetime.now(UTC),
            }
            if run.id is not None:
                row["id"] = run.id
            run_id = int(conn.execute(insert(RunRow.__table__), row).inserted_primary_key[0])
        self._keys[run_id] = {}
        self._written[run_id] = {}
        self._beams[run_id] = self._beams_of(params)
        return run_id

    def end_run(self, run_id: int) -> None:
        """Record that a run ended now."""
        with self._writing("the run's end") as conn:
            done = conn.execute(
                update(RunRow.__table__).where(RunRow.id == run_id).values(ended=datetime.now(UTC))
            )
            if done.rowcount == 0:
                raise UnknownNameError(f"no run {run_id} in the knowledge base")

    def note_run(self, run_id: int, params: Mapping[str, Any]) -> None:
        """Add ``params`` to a run's params (what is known only once it has run: the
        experimenter's notes, say); a key given again is replaced."""
        with self._writing("the run's notes") as conn:
            old = conn.execute(select(RunRow.params).where(RunRow.id == run_id)).first()
            if old is None:
                raise UnknownNameError(f"no run {run_id} in the knowledge base")
            merged = {**(old[0] or {}), **_json(dict(params), "a run's notes")}
            conn.execute(update(RunRow.__table__).where(RunRow.id == run_id).values(params=merged))

    def runs(self) -> tuple[Run, ...]:
        """Every run, in order."""
        with self._engine.connect() as conn:
            rows = conn.execute(
                select(RunRow.id, RunRow.source, RunRow.seed, RunRow.params).order_by(RunRow.id)
            )
            return tuple(
                Run(source, seed, params or {}, id=run_id) for run_id, source, seed, params in rows
            )

    def run(self, run_id: int) -> Run:
        """The run ``run_id``; ``UnknownNameError`` if there is none."""
        for run in self.runs():
            if run.id == run_id:
                return run
        raise UnknownNameError(f"no run {run_id} in the knowledge base")

    @staticmethod
    def _beams_of(params: Mapping[str, Any] | None) -> _Beams:
        beams = (params or {}).get("n_beams")
        if isinstance(beams, int) and not isinstance(beams, bool) and beams > 0:
            return _Beams(beams, f"the run's n_beams is {beams}")
        return _Beams(
            MAX_BEAMS, f"the run's params give no n_beams: the store's bound, {MAX_BEAMS}"
        )

    def _beam_bound(self, run_id: int) -> _Beams:
        """The beam count of a run's laser: its params' ``n_beams``, else ``MAX_BEAMS``."""
        beams = self._beams.get(run_id)
        if beams is None:
            with self._engine.connect() as conn:
                params = conn.scalar(select(RunRow.params).where(RunRow.id == run_id))
            beams = self._beams[run_id] = self._beams_of(params)
        return beams

    def _tracker_keys(self, run_id: int) -> dict[int, int]:
        keys = self._keys.get(run_id)
        if keys is None:
            with self._engine.connect() as conn:
                if conn.scalar(select(RunRow.id).where(RunRow.id == run_id)) is None:
                    raise UnknownNameError(f"no run {run_id} in the knowledge base")
                rows = conn.execute(
                    select(
                        TrackerRow.number,
                        TrackerRow.id,
                        TrackerRow.started,
                        TrackerRow.ended,
                        TrackerRow.end_reason,
                    ).where(TrackerRow.run_id == run_id)
                ).all()
            keys = {number: key for number, key, *_ in rows}
            self._keys[run_id] = keys
            self._written[run_id] = {number: (s, e, r) for number, _, s, e, r in rows}
        return keys
