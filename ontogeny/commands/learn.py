"""``ontogeny learn``: the robot babbles, perceives, and asserts what it perceived into the KB."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

from kb.ontology import FrameRecord, Place, Run
from kb.store import DEFAULT_URL, KnowledgeBase
from ontogeny.experience import Experience, free_space_center
from ontogeny.options import (
    DbOption,
    OptionError,
    ScenarioOption,
    SeedOption,
    check_seconds,
    check_seed,
)


def _frame_record(frame, percepts) -> FrameRecord:  # noqa: ANN001 - a SensorFrame, a Percepts
    odometry = frame.odometry
    return FrameRecord(
        t=frame.t,
        estimate=tuple(percepts.pose),
        odometry=(odometry.x, odometry.y, odometry.theta),
        drive=frame.command.drive,
        turn=frame.command.turn,
        ranges=frame.scan.ranges.tobytes(),
    )


def learn_run(
    kb: KnowledgeBase,
    experience: Experience,
    seconds: float | None,
    *,
    frames: bool = False,
    every: int = 100,
    console: Console | None = None,
) -> dict[str, object]:
    """Record one run of experience in ``kb``; return its summary.

    Every ``every`` ticks the buffered trackers, snapshots and percepts are committed in one
    transaction, so a run killed part way keeps every batch committed before the kill.
    """
    run_id = kb.begin_run(
        Run(
            experience.source,
            experience.seed,
            {"seconds": seconds, "frames": frames, "n_beams": experience.first.scan.n},
        )
    )
    total = experience.ticks(seconds)
    ticks = 0
    t = 0.0
    with (
        kb.writer(run_id, every=every) as writer,
        Progress(
            TextColumn("learning {task.fields[source]}"),
            BarColumn(),
            TextColumn("{task.completed}/{task.total} ticks, {task.fields[trackers]} trackers"),
            TimeRemainingColumn(),
            console=console or Console(stderr=True),
            transient=True,
        ) as progress,
    ):
        task = progress.add_task("learn", total=total, source=experience.source, trackers=0)
        seen: set[int] = set()
        for frame, percepts, _truth in experience.run(seconds):
            writer.add_tick(percepts, frame=_frame_record(frame, percepts) if frames else None)
            seen.update(tracker.id for tracker in percepts.trackers)
            ticks += 1
            t = frame.t
            if ticks % 10 == 0 or ticks == total:
                progress.update(task, completed=ticks, trackers=len(seen))
        last = experience.finish(t)
        if last is not None:
            writer.add_tick(last)
        writer.close(end_run=True)
    center = free_space_center(experience.perception)
    if center is not None:
        kb.assert_places([Place("center", *center)])
    return {
        "run": run_id,
        "source": experience.source,
        "seed": experience.seed,
        "ticks": ticks,
        "seconds": round(t, 3),
        "trackers": len(seen),
        "percept_rows": writer.rows,
        "batches": writer.batches,
        "center": center,
    }


def register(app: typer.Typer) -> None:
    """Add ``learn`` to ``app``."""

    @app.command()
    def learn(
        scenario: ScenarioOption = "recycle-bin",
        seconds: Annotated[
            float | None,
            typer.Option(help="Seconds of experience [default: 60; a log: all of it]."),
        ] = None,
        seed: SeedOption = 0,
        log: Annotated[
            Path | None, typer.Option(help="Learn from a recorded log instead of the simulator.")
        ] = None,
        db: DbOption = DEFAULT_URL,
        frames: Annotated[
            bool, typer.Option(help="Also store the raw sensorimotor trace (frames).")
        ] = False,
        every: Annotated[int, typer.Option(help="Ticks per committed batch.")] = 100,
    ) -> None:
        """Babble in a scenario (or replay a log), perceive, and record the run in the KB."""
        check_seconds(seconds)
        check_seed(seed)
        if every < 1:
            raise OptionError(f"--every must be a positive number of ticks, actual value: {every}")
        experience = (
            Experience.from_log(log)
            if log is not None
            else Experience.in_world(scenario, seed=seed)
        )
        console = Console()
        with KnowledgeBase.open(db) as kb:
            summary = learn_run(kb, experience, seconds, frames=frames, every=every)
        console.print(
            f"run {summary['run']}: {summary['ticks']} ticks of {summary['source']}, "
            f"{summary['trackers']} trackers, {summary['percept_rows']} percepts in "
            f"{summary['batches']} batches -> {db}"
        )
        if summary["center"] is not None:
            console.print(f"place center = {summary['center']} (centroid of the ever-clear cells)")
