"""Stream writers and readers: a run's trackers, snapshots, percepts and frames."""

from __future__ import annotations

import json
import operator
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np
from sqlalchemy import Connection, insert, select, update

from kb import ontology
from kb.errors import KnowledgeBaseError, UnknownNameError
from kb.ontology import (
    EndReason,
    FrameRecord,
    Percept,
    Snapshot,
    Tracker,
)
from kb.schema import FrameRow, SnapshotRow, TrackerRow
from kb.store.bulk import (
    INDICES,
    POINT,
    SCALAR,
    SERIES_COLUMNS,
    PerceptGroups,
    form_of,
    insert_percepts,
    layout_of,
    series_rows,
)
from kb.store.codecs import (
    _BadValue,
    _blob,
    _did_you_mean,
    _indices,
    _isfinite,
    _number,
    _shown,
    _tracker_number,
)
from kb.store.runs import Runs

_T = TrackerRow.__table__
_S = SnapshotRow.__table__
_F = FrameRow.__table__


@dataclass(frozen=True)
class PerceptSeries:
    """One percept of one subject over a run, in time order.

    ``values`` is float64 (n,) for a scalar percept, (n, 2) for ``loc``, and an object array of
    index tuples for ``supp``.
    """

    run_id: int
    subject: int | None
    name: str
    t: np.ndarray
    values: np.ndarray

    def __len__(self) -> int:
        return len(self.t)

    def percepts(self) -> Iterator[Percept]:
        """The series as ``Percept`` records."""
        for t, v in zip(self.t.tolist(), self.values.tolist(), strict=True):
            yield Percept(self.subject, t, self.name, tuple(v) if isinstance(v, list) else v)


class Streams(Runs):
    """The perception stream of a run, written in batches and read back."""

    def record_batch(
        self,
        run_id: int,
        *,
        trackers: Iterable[Tracker] = (),
        snapshots: Iterable[Snapshot] = (),
        percepts: Iterable[Percept] = (),
        frames: Iterable[FrameRecord] = (),
    ) -> int:
        """Assert one batch of a run's stream in ONE transaction; return the percept rows written.

        Trackers are inserted or updated (end, end reason) first, so the batch's percepts and
        snapshots may name trackers that it introduces. A record that breaks a rule is a
        ``KnowledgeBaseError`` naming it, and nothing of the batch is written.
        """
        keys = dict(self._tracker_keys(run_id))
        written = dict(self._written.setdefault(run_id, {}))
        with self._writing(f"a batch of run {run_id}") as conn:
            self._upsert_trackers(conn, run_id, trackers, keys, written)
            groups = self._percept_rows(run_id, percepts, keys)
            snapshot_rows = self._snapshot_rows(run_id, snapshots, keys)
            frame_rows = self._frame_rows(run_id, frames)
            insert_percepts(conn, run_id, groups)
            if snapshot_rows:
                conn.execute(insert(_S), snapshot_rows)
            if frame_rows:
                conn.execute(insert(_F), frame_rows)
        self._keys[run_id] = keys
        self._written[run_id] = written
        return groups.count

    def assert_trackers(self, run_id: int, trackers: Iterable[Tracker]) -> None:
        """Insert new trackers of a run, or update the end and end reason of known ones."""
        self.record_batch(run_id, trackers=trackers)

    def assert_snapshots(self, run_id: int, snapshots: Iterable[Snapshot]) -> None:
        """Insert snapshots; ``Snapshot.tracker`` is the run's tracker number (or None)."""
        self.record_batch(run_id, snapshots=snapshots)

    def assert_percepts(self, run_id: int, percepts: Iterable[Percept]) -> int:
        """Bulk-insert percepts (one transaction); return the number of rows written."""
        return self.record_batch(run_id, percepts=percepts)

    def assert_frames(self, run_id: int, frames: Iterable[FrameRecord]) -> None:
        """Insert ticks of the raw sensorimotor trace."""
        self.record_batch(run_id, frames=frames)

    def _upsert_trackers(
        self,
        conn: Connection,
        run_id: int,
        trackers: Iterable[Tracker],
        keys: dict[int, int],
        written: dict[int, tuple[float, float | None, str | None]],
    ) -> None:
        for tracker in trackers:
            number = int(tracker.id)  # the record checked its fields when it was built
            started = float(tracker.started)
            ended = None if tracker.ended is None else float(tracker.ended)
            reason = None if tracker.end_reason is None else str(tracker.end_reason)
            state = (started, ended, reason)
            if written.get(number) == state:
                continue
            key = keys.get(number)
            if key is None:
                result = conn.execute(
                    insert(_T),
                    {
                        "run_id": run_id,
                        "number": number,
                        "started": started,
                        "ended": ended,
                        "end_reason": reason,
                    },
                )
                keys[number] = int(result.inserted_primary_key[0])
            else:
                conn.execute(
                    update(_T)
                    .where(_T.c.id == key)
                    .values(started=started, ended=ended, end_reason=reason)
                )
            written[number] = state

    @staticmethod
    def _unknown_tracker(
        run_id: int, index: int, record: object, number: object
    ) -> KnowledgeBaseError:
        return KnowledgeBaseError(
            f"record {index} of the batch, {record}: tracker {number} does not exist in run {run_id} "
            f"(assert it first)"
        )

    def _percept_rows(
        self, run_id: int, percepts: Iterable[Percept], keys: dict[int, int]
    ) -> PerceptGroups:
        """Validate percepts into flat insert values, one group per row layout.

        This is the hot loop of a run's recording: flat lists, and a layout per vector kind that
        binds only the columns it fills. Each name's form comes from ``PERCEPT_KINDS``.
        """
        groups = PerceptGroups()
        targets = {}  # name -> (form, the extend of its layout's flat list)
        kinds = ontology.PERCEPT_KINDS  # read at each batch: the registry is the one place
        for name, kind in kinds.items():
            flat = groups.flat.setdefault(layout_of(kind), [])
            targets[name] = (form_of(kind), flat.extend)
        get = keys.get
        target_of = targets.get
        as_index = operator.index
        beams = self._beam_bound(run_id)
        limit = beams.count
        index = -1
        for index, p in enumerate(percepts):  # noqa: B007 (index names the bad record)
            subject = p.subject
            if subject is None:
                key = None
            else:
                if subject.__class__ is not int:  # True would find tracker 1, 1.0 too
                    subject = _tracker_number(subject, f"record {index} of the batch, {_shown(p)}")
                key = get(subject)
                if key is None:
                    raise self._unknown_tracker(run_id, index, p, subject)
            t = p.t
            name = p.name
            value = p.value
            try:
                if t.__class__ is not float:
                    t = _number(t, "its time")
                if not _isfinite(t):
                    raise _BadValue("its time", t)
                target = target_of(name)
                if target is None:
                    raise KnowledgeBaseError(
                        f"record {index} of the batch, {_shown(p)}: a percept's name must be one of "
                        f"{tuple(kinds)}, actual value: {name!r}"
                    )
                form, add = target
                if form is SCALAR:
                    if value.__class__ is not float:
                        value = _number(value, "its value")
                    if not _isfinite(value):
                        raise _BadValue("its value", value)
                    add((key, t, name, value))
                elif form is POINT:
                    x, y = value
                    if x.__class__ is not float:
                        x = _number(x, "its point", value)
                    if y.__class__ is not float:
                        y = _number(y, "its point", value)
                    if not (_isfinite(x) and _isfinite(y)):
                        raise _BadValue("its point", value)
                    add((key, t, x, y))
                else:  # beam indices
                    indices = list(map(as_index, value))  # C speed; True passes as 1
                    if indices and (min(indices) < 0 or max(indices) >= limit):
                        raise KnowledgeBaseError(
                            f"record {index} of the batch, {_shown(p)}: {beams.rule('its beam indices')}, "
                            f"actual value: {value!r}"
                        )
                    add((key, t, "[" + ",".join(map(str, indices)) + "]"))
            except KnowledgeBaseError:
                raise
            except _BadValue as error:
                raise KnowledgeBaseError(
                    f"record {index} of the batch, {_shown(p)}: {error.what} must be finite numbers "
                    f"(no NaN where a value is required), actual value: {error.value!r}"
                ) from None
            except (TypeError, ValueError, OverflowError):
                kind = kinds.get(name)
                rule = (
                    "its beam indices must be integers"
                    if kind is not None and kind.indices
                    else "its value must be finite numbers (no NaN where a value is required)"
                )
                raise KnowledgeBaseError(
                    f"record {index} of the batch, {_shown(p)}: {rule}, actual value: {value!r}"
                ) from None
        groups.count = index + 1
        return groups

    def _snapshot_rows(
        self, run_id: int, snapshots: Iterable[Snapshot], keys: dict[int, int]
    ) -> list[dict]:
        rows = []
        beams = self._beam_bound(run_id)
        for index, s in enumerate(snapshots):
            record = f"snapshot at t={s.t!r} ({index} of the batch)"
            key = None
            if s.tracker is not None:
                number = _tracker_number(s.tracker, record)
                key = keys.get(number)
                if key is None:
                    raise self._unknown_tracker(run_id, index, record, number)
            cx, cy = s.center
            rows.append(
                {
                    "run_id": run_id,
                    "tracker_id": key,
                    "t": float(s.t),
                    "cx": float(cx),
                    "cy": float(cy),
                    "radius": float(s.radius),
                    "support": _indices(s.support, "a snapshot's support", record, beams),
                    "points": [[float(x), float(y)] for x, y in s.points],
                }
            )
        return rows

    @staticmethod
    def _frame_rows(run_id: int, frames: Iterable[FrameRecord]) -> list[dict]:
        rows = []
        for f in frames:
            (ex, ey, eth), (ox, oy, oth) = f.estimate, f.odometry
            rows.append(
                {
                    "run_id": run_id,
                    "t": float(f.t),
                    "est_x": float(ex), "est_y": float(ey), "est_theta": float(eth),
                    "odo_x": float(ox), "odo_y": float(oy), "odo_theta": float(oth),
                    "drive": float(f.drive),
                    "turn": float(f.turn),
                    "ranges": _blob(f.ranges),
                }
            )  # fmt: skip
        return rows

    def trackers(self, run_id: int) -> tuple[Tracker, ...]:
        """The trackers of a run, by number."""
        with self._engine.connect() as conn:
            rows = conn.execute(
                select(
                    TrackerRow.number, TrackerRow.started, TrackerRow.ended, TrackerRow.end_reason
                )
                .where(TrackerRow.run_id == run_id)
                .order_by(TrackerRow.number)
            )
            return tuple(
                Tracker(number, started, ended, None if reason is None else EndReason(reason))
                for number, started, ended, reason in rows
            )

    def snapshots(self, run_id: int, tracker: int | None = None) -> tuple[Snapshot, ...]:
        """A run's snapshots in time order, or one tracker's."""
        query = (
            select(
                SnapshotRow.t,
                SnapshotRow.support,
                SnapshotRow.cx,
                SnapshotRow.cy,
                SnapshotRow.radius,
                SnapshotRow.points,
                TrackerRow.number,
            )
            .outerjoin(TrackerRow, TrackerRow.id == SnapshotRow.tracker_id)
            .where(SnapshotRow.run_id == run_id)
            .order_by(SnapshotRow.t, SnapshotRow.id)
        )
        if tracker is not None:
            query = query.where(TrackerRow.number == tracker)
        with self._engine.connect() as conn:
            return tuple(
                Snapshot(
                    t, tuple(support), (cx, cy), radius, tuple((x, y) for x, y in points), number
                )
                for t, support, cx, cy, radius, points, number in conn.execute(query)
            )

    def percept_series(self, run_id: int, tracker: int | None, name: str) -> PerceptSeries:
        """One percept of one tracker (its number in the run; None for the robot rho), in time order.

        Raises:
            UnknownNameError: the percept name or the tracker is not known.
        """
        kind = ontology.PERCEPT_KINDS.get(name)
        if kind is None:
            raise UnknownNameError(
                f"no percept is called {name!r}{_did_you_mean(name, ontology.PERCEPT_KINDS)}"
            )
        key = None
        if tracker is not None:
            key = self._tracker_keys(run_id).get(tracker)
            if key is None:
                self._keys.pop(run_id, None)  # another process may have added it since
                key = self._tracker_keys(run_id).get(tracker)
            if key is None:
                raise UnknownNameError(f"no tracker {tracker} in run {run_id}")
        form = form_of(kind)
        rows = series_rows(self._engine, run_id, key, name, SERIES_COLUMNS[form])
        if form is INDICES:
            t = np.array([r[0] for r in rows], dtype=np.float64)
            values = np.empty(len(rows), dtype=object)
            for i, r in enumerate(rows):
                values[i] = tuple(json.loads(r[1]))
        else:
            width = 3 if form is POINT else 2
            table = np.array(rows, dtype=np.float64).reshape(-1, width)
            t = np.ascontiguousarray(table[:, 0])
            values = np.ascontiguousarray(table[:, 1:] if form is POINT else table[:, 1])
        return PerceptSeries(run_id, tracker, name, t, values)

    def frames(self, run_id: int) -> tuple[FrameRecord, ...]:
        """A run's raw trace in time order (``ranges`` as little-endian float32 bytes)."""
        f = FrameRow
        with self._engine.connect() as conn:
            rows = conn.execute(
                select(
                    f.t,
                    f.est_x,
                    f.est_y,
                    f.est_theta,
                    f.odo_x,
                    f.odo_y,
                    f.odo_theta,
                    f.drive,
                    f.turn,
                    f.ranges,
                )
                .where(f.run_id == run_id)
                .order_by(f.t)
            )
            return tuple(
                FrameRecord(t, (ex, ey, eth), (ox, oy, oth), drive, turn, bytes(ranges))
                for t, ex, ey, eth, ox, oy, oth, drive, turn, ranges in rows
            )
