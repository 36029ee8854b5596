"""``ontogeny learn``: the robot's development in a world (``ontogeny.development``), or a recording's run.

``--minutes M`` (the default, 20): every phase, each committed on its own. ``--seconds S`` keeps the
earlier behaviour scripts use: babble ``S`` seconds and record the run's trackers, snapshots,
percepts and motor commands only. A recording (``--log``, ``--bag``) is recorded the same way, and
what it cannot give is said.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from kb.store import DEFAULT_URL, KnowledgeBase
from ontogeny.development import Development, console_progress, print_learned
from ontogeny.experience import Experience
from ontogeny.experiments.actions import default_workers
from ontogeny.learning import learn_run
from ontogeny.options import (
    BagOption,
    DbOption,
    FovOption,
    LaserMountOption,
    LogOption,
    OdomTopicOption,
    OptionError,
    OutOption,
    RangeMaxOption,
    ScanTopicOption,
    ScenarioOption,
    SeedOption,
    WorkersOption,
    check_minutes,
    check_seconds,
    check_seed,
    check_workers,
    out_dir,
)
from ontogeny.recording import recording_of

DEFAULT_MINUTES = 20.0
RECORDING_CANNOT = (
    "from a recording the robot cannot act, so it did not inspect objects (no shapes, no "
    "concepts), and its motor commands are not recorded (no actions, no pushability): only "
    "trackers, snapshots, percepts and the place center were learned"
)


def register(app: typer.Typer) -> None:
    """Add ``learn`` to ``app``."""

    @app.command()
    def learn(
        scenario: ScenarioOption = "recycle-bin",
        minutes: Annotated[
            float | None,
            typer.Option(help="Simulated minutes of development \\[default: 20]."),
        ] = None,
        seconds: Annotated[
            float | None,
            typer.Option(
                help="Record S seconds of babbling only (trackers, percepts, commands; a log: "
                "all of it), the earlier behaviour."
            ),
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
        workers: WorkersOption = None,
        out: OutOption = Path("out"),
    ) -> None:
        """The robot's development in a world, into the KB.

        Map the room, babble, inspect each new object and learn its shape, form concepts
        (joining the KB's), learn actions from every babbling run, pushability per concept,
        places; each phase committed on its own. --seconds only records a run; --log/--bag
        replay a recording.
        """
        check_seconds(seconds)
        check_seed(seed)
        check_minutes(minutes)
        check_workers(workers)
        if minutes is not None and seconds is not None:
            raise OptionError(
                f"--minutes (a development) and --seconds (a recorded run only) exclude each "
                f"other, actual values: {minutes:g} and {seconds:g}"
            )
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
        if recording is None and seconds is None:
            out_dir(out)
            with KnowledgeBase.open(db) as kb, console_progress(console) as progress:
                development = Development(
                    kb, experience, minutes or DEFAULT_MINUTES, scenario,
                    say=lambda line: console.print(line, highlight=False), every=every,
                    workers=workers or default_workers(), progress=progress,
                )  # fmt: skip
                learned = development.run()
                print_learned(console, kb, learned, out, db)
            return
        with KnowledgeBase.open(db) as kb:
            summary = learn_run(kb, experience, seconds, frames=frames, every=every)
        console.print(
            f"run {summary['run']}: {summary['ticks']} ticks of {summary['source']}, "
            f"{summary['trackers']} trackers, {summary['percept_rows']} percepts in "
            f"{summary['batches']} batches -> {db}"
        )
        if summary["center"] is not None:
            console.print(f"place center = {summary['center']} (centroid of the ever-clear cells)")
        if recording is not None:
            console.print(f"not learned: {RECORDING_CANNOT}")
