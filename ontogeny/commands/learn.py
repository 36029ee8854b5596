"""``ontogeny learn``: the robot babbles, perceives, and asserts what it perceived into the KB."""

from __future__ import annotations

from typing import Annotated

import typer
from rich.console import Console

from kb.store import DEFAULT_URL, KnowledgeBase
from ontogeny.experience import Experience
from ontogeny.learning import learn_run
from ontogeny.options import (
    BagOption,
    DbOption,
    FovOption,
    LaserMountOption,
    LogOption,
    OdomTopicOption,
    OptionError,
    RangeMaxOption,
    ScanTopicOption,
    ScenarioOption,
    SeedOption,
    check_seconds,
    check_seed,
)
from ontogeny.recording import recording_of


def register(app: typer.Typer) -> None:
    """Add ``learn`` to ``app``."""

    @app.command()
    def learn(
        scenario: ScenarioOption = "recycle-bin",
        seconds: Annotated[
            float | None,
            typer.Option(help="Seconds of experience \\[default: 60; a log: all of it]."),
        ] = None,
        seed: SeedOption = 0,
        log: LogOption = None,
        bag: BagOption = None,
        fov: FovOption = None,
        range_max: RangeMaxOption = None,
        scan_topic: ScanTopicOption = None,
        odom_topic: OdomTopicOption = None,
        laser_mount: LaserMountOption = None,
        db: DbOption = DEFAULT_URL,
        frames: Annotated[
            bool,
            typer.Option(
                help="Also store every scan in the trace (the pose estimates, odometry and motor "
                "commands of every tick are always stored)."
            ),
        ] = False,
        every: Annotated[int, typer.Option(help="Ticks per committed batch.")] = 100,
    ) -> None:
        """Perceive a run (or a log or bag) and record it in the KB.

        Babble in a scenario (or replay a log or a ROS bag), perceive, and record the run.
        """
        check_seconds(seconds)
        check_seed(seed)
        if every < 1:
            raise OptionError(f"--every must be a positive number of ticks, actual value: {every}")
        recording = recording_of(
            log,
            bag,
            fov=fov,
            range_max=range_max,
            scan_topic=scan_topic,
            odom_topic=odom_topic,
            laser_mount=laser_mount,
        )
        experience = Experience.of(scenario, seed=seed, recording=recording)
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
