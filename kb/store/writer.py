"""RunWriter: a run's perception stream, buffered tick by tick and committed in batches."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Protocol

from kb.errors import KnowledgeBaseError
from kb.ontology import FrameRecord, Percept, Snapshot, Tracker


class BatchSink(Protocol):
    """The part of ``kb.store.KnowledgeBase`` a writer uses: a batch's assertion, a run's end."""

    def record_batch(
        self,
        run_id: int,
        *,
        trackers: Iterable[Tracker] = (),
        snapshots: Iterable[Snapshot] = (),
        percepts: Iterable[Percept] = (),
        frames: Iterable[FrameRecord] = (),
    ) -> int: ...

    def end_run(self, run_id: int) -> None: ...


class PerceptsLike(Protocol):
    """What ``RunWriter.add_tick`` reads of one tick of perception (``grounding.pipeline.Percepts``)."""

    t: float
    trackers: Sequence[Tracker]
    ended: Sequence[Tracker]
    snapshots: Sequence[Snapshot]
    percepts: Sequence[Percept]


class RunWriter:
    """Buffers a run's perception stream tick by tick and commits it in batches.

    Each ``add`` is one tick; every ``every`` ticks the buffered trackers (their latest state),
    snapshots, percepts and frames go to the knowledge base in ONE transaction. ``close``
    commits what is left. Used as a context manager it closes even when the loop fails, so
    nothing perceived before the failure is lost.

    >>> from kb.ontology import Percept, Run, Tracker
    >>> from kb.store import KnowledgeBase
    >>> with KnowledgeBase.open("sqlite://") as kb:
    ...     run = kb.begin_run(Run("empty-room"))
    ...     with kb.writer(run, every=10) as writer:
    ...         for i in range(25):
    ...             _ = writer.add(i * 0.1, trackers=[Tracker(1, 0.0)], percepts=[Percept(1, i * 0.1, "dist", 2.0)])
    ...     (writer.batches, writer.rows)
    (3, 25)
    """

    def __init__(self, kb: BatchSink, run_id: int, *, every: int = 100) -> None:
        if every < 1:
            raise KnowledgeBaseError(
                f"a writer's batch size (ticks) must be positive, actual value: {every}"
            )
        self.kb = kb
        self.run_id = run_id
        self.every = every
        self.batches = 0
        """Batches committed so far."""
        self.rows = 0
        """Percept rows committed so far."""
        self._ticks = 0
        self._trackers: dict[int, Tracker] = {}
        self._snapshots: list[Snapshot] = []
        self._percepts: list[Percept] = []
        self._frames: list[FrameRecord] = []

    def add(
        self,
        t: float,
        *,
        trackers: Iterable[Tracker] = (),
        ended: Iterable[Tracker] = (),
        snapshots: Iterable[Snapshot] = (),
        percepts: Iterable[Percept] = (),
        frame: FrameRecord | None = None,
    ) -> int | None:
        """Buffer one tick at time ``t``; return the batch number if this tick committed a batch."""
        for tracker in trackers:
            self._trackers[tracker.id] = tracker
        for tracker in ended:
            self._trackers[tracker.id] = tracker
        self._snapshots.extend(snapshots)
        self._percepts.extend(percepts)
        if frame is not None:
            self._frames.append(frame)
        self._ticks += 1
        return self.flush() if self._ticks >= self.every else None

    def add_tick(self, tick: PerceptsLike, *, frame: FrameRecord | None = None) -> int | None:
        """Buffer one tick of perception (``grounding.pipeline.Percepts`` or alike)."""
        return self.add(
            tick.t,
            trackers=tick.trackers,
            ended=tick.ended,
            snapshots=tick.snapshots,
            percepts=tick.percepts,
            frame=frame,
        )

    def flush(self) -> int | None:
        """Commit the buffer as one batch; return its number (1, 2, ...), None if it was empty.

        A batch the knowledge base refuses is dropped whole (nothing of it is written) and the
        ``KnowledgeBaseError`` naming the bad record is raised.
        """
        if not (self._trackers or self._snapshots or self._percepts or self._frames):
            self._ticks = 0
            return None
        trackers, snapshots = list(self._trackers.values()), self._snapshots
        percepts, frames = self._percepts, self._frames
        self._trackers, self._snapshots, self._percepts, self._frames = {}, [], [], []
        self._ticks = 0
        self.rows += self.kb.record_batch(
            self.run_id, trackers=trackers, snapshots=snapshots, percepts=percepts, frames=frames
        )
        self.batches += 1
        return self.batches

    def close(self, *, end_run: bool = False) -> None:
        """Commit what is buffered; with ``end_run`` also record the run's end."""
        self.flush()
        if end_run:
            self.kb.end_run(self.run_id)

    def __enter__(self) -> RunWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
