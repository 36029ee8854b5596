"""Learning a run: the robot's experience asserted into the knowledge base, tick by tick.

The application's library for ``ontogeny learn``, the demo and the experiments (which must not
import a command module).
"""

from __future__ import annotations

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

from grounding.pipeline import Percepts
from kb.ontology import FrameRecord, Place, Run
from kb.store import KnowledgeBase
from ontogeny.experience import Experience, free_space_center
from sim.sensors import LaserScan, SensorFrame


def frame_record(frame: SensorFrame, percepts: Percepts, *, scan: bool) -> FrameRecord:
    """One tick of the sensorimotor trace: the estimate, the odometry, the motor command in force
    while the frame was sensed (held over the tick before it), and the scan when ``scan``."""
    odometry = frame.odometry
    return FrameRecord(
        t=frame.t,
        estimate=tuple(percepts.pose),
        odometry=(odometry.x, odometry.y, odometry.theta),
        drive=frame.command.drive,
        turn=frame.command.turn,
        ranges=frame.scan.ranges.tobytes() if scan else b"",
    )


def _layout(scan: LaserScan) -> dict[str, float | int]:
    """The run's laser layout, as ROS's LaserScan gives it: what turns a support's beam indices
    into bearings (``angle_min + i * angle_increment``)."""
    return {
        "n_beams": scan.n,
        "angle_min": float(scan.angle_min),
        "angle_increment": float(scan.angle_increment),
        "range_min": float(scan.range_min),
        "range_max": float(scan.range_max),
    }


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

    Every tick's trackers, snapshots and percepts, and its frame record (pose estimate, odometry
    and motor command: what action learning needs from a stored run), with the scan only when
    ``frames``. Every ``every`` ticks the buffered trackers, snapshots and percepts are committed in one
    transaction, so a run killed part way keeps every batch committed before the kill.
    """
    run_id = kb.begin_run(
        Run(
            experience.source,
            experience.seed,
            {
                "seconds": seconds,
                "frames": frames,
                "n_beams": experience.first.scan.n,
                "laser": _layout(experience.first.scan),
            },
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
            writer.add_tick(percepts, frame=frame_record(frame, percepts, scan=frames))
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
