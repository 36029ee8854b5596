"""``ontogeny sim``: run a scenario for a while, draw the world, print what happened."""

from __future__ import annotations

import math
import re
import time
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from grounding.actions.babbling import Babbler
from ontogeny.options import (
    ScenarioOption,
    SeedOption,
    check_finite,
    check_seconds,
    check_seed,
    out_dir,
)
from sim.sensors import MAX_DRIVE, MAX_TURN, TICK, MotorCommand, SensorFrame
from sim.world import Truth, World


def random_walk(seed: int, ticks: int) -> list[MotorCommand]:
    """The paper's motor babbling (``grounding.actions.babbling.Babbler``), seeded, for ``ticks`` ticks."""
    babbler = Babbler(seed)
    return [babbler.at(k * TICK) for k in range(ticks)]


def register(app: typer.Typer) -> None:
    """Add ``sim`` to ``app``."""

    @app.command("sim")
    def sim(
        scenario: ScenarioOption = "recycle-bin",
        seconds: Annotated[float, typer.Option(help="Simulated time to run, s.")] = 20.0,
        seed: SeedOption = 0,
        out: Annotated[Path, typer.Option(help="Folder for the picture.")] = Path("out"),
        drive: Annotated[
            float | None,
            typer.Option(help=f"Drive at this constant speed, m/s (clipped to +-{MAX_DRIVE:g})."),
        ] = None,
        turn: Annotated[
            float | None,
            typer.Option(help=f"Turn at this constant rate, rad/s (clipped to +-{MAX_TURN:g})."),
        ] = None,
    ) -> None:
        """Run a scenario; write a PNG and print a summary.

        The robot babbles, or drives and turns at constant rates (--drive, --turn).
        """
        check_seconds(seconds)
        check_seed(seed)
        check_finite(drive, "--drive")
        check_finite(turn, "--turn")
        out_dir(out)
        world = World(scenario, seed=seed)
        ticks = max(1, round(seconds / TICK))
        if drive is None and turn is None:
            commands = random_walk(seed, ticks)
            how = f"motor babbling over the paper's commands, seed {seed}"
        else:
            command = MotorCommand(drive or 0.0, turn or 0.0)
            commands = [command] * ticks
            how = f"constant drive {command.drive:g} m/s, turn {command.turn:g} rad/s"

        start = world.truth()
        trail = np.empty((ticks + 1, 2))
        trail[0] = start.robot.x, start.robot.y
        began = time.perf_counter()
        for i, command in enumerate(commands, start=1):
            frame = world.step(command)
            pose = world.robot.pose
            trail[i] = pose.x, pose.y
        wall = time.perf_counter() - began
        end = world.truth()

        from ontogeny.pictures.world import save_world

        stem = re.sub(r"[^A-Za-z0-9_.-]+", "-", world.scenario.name).strip("-") or "scenario"
        picture = save_world(out / f"sim-{stem}.png", end, world.scenario, frame.scan, trail=trail)
        _summary(world, start, end, frame, how, wall, picture)


def _summary(
    world: World,
    start: Truth,
    end: Truth,
    frame: SensorFrame,
    how: str,
    wall: float,
    picture: Path,
) -> None:
    console = Console()
    sc = world.scenario
    odo = frame.odometry
    err = math.hypot(odo.x - end.robot.x, odo.y - end.robot.y)
    dtheta = math.degrees((odo.theta - end.robot.theta + math.pi) % (2 * math.pi) - math.pi)
    head = Table(title=f"ontogeny sim: {sc.name}", show_header=False)
    head.add_row("room", f"{sc.width:g} x {sc.height:g} m, {len(sc.furniture)} furniture")
    head.add_row("driven by", how)
    head.add_row("simulated", f"{end.t:g} s ({round(end.t / TICK)} ticks)")
    head.add_row("wall time", f"{wall:.3f} s ({end.t / wall:,.0f} x real time)")
    head.add_row(
        "robot",
        f"({start.robot.x:.2f}, {start.robot.y:.2f}) -> ({end.robot.x:.2f}, {end.robot.y:.2f}), "
        f"heading {math.degrees(end.robot.theta):.0f} deg",
    )
    head.add_row(
        "odometry", f"({odo.x:.2f}, {odo.y:.2f}): off by {err:.2f} m and {dtheta:+.1f} deg"
    )
    seen = sorted({name for name in end.beam_object if name is not None})
    head.add_row("last scan sees", ", ".join(seen) or "walls only")
    fired = [e for e in sc.events if e.t <= end.t + 1e-9]
    head.add_row(
        "events fired", ", ".join(f"{e.action} {e.object} at {e.t:g} s" for e in fired) or "none"
    )
    head.add_row("picture", str(picture))
    console.print(head)
    if end.objects:
        table = Table(title="objects")
        for column in ("name", "kind", "start (x, y)", "end (x, y)", "moved (m)", "present"):
            table.add_column(column)
        for name, obj in end.objects.items():
            first = start.objects[name]
            moved = math.hypot(obj.pose.x - first.pose.x, obj.pose.y - first.pose.y)
            table.add_row(
                name,
                obj.kind,
                f"({first.pose.x:.2f}, {first.pose.y:.2f})",
                f"({obj.pose.x:.2f}, {obj.pose.y:.2f})",
                f"{moved:.2f}",
                "yes" if obj.present else "no",
            )
        console.print(table)
