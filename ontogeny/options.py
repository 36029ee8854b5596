"""The command line's shared options and the rules their values must keep, checked before any work.

Each check raises ``OptionError`` (an ``OntogenyError``) naming the option, the rule and the value,
so every command refuses bad input the same way, before it writes anything.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from kb.errors import OntogenyError
from kb.store import DEFAULT_URL

MAX_SECONDS = 1_000_000.0
"""The longest run a command accepts, s (about 11.6 days of experience)."""
MAX_SEED = 2**63 - 1

DbOption = Annotated[str, typer.Option("--db", help="The knowledge base: any SQLAlchemy URL.")]
OutOption = Annotated[Path, typer.Option(help="Folder for the pictures.")]
ABLATE_HELP_NAMES = "binding-margin, stop-margin, furniture, tie-rule, settle, hidden, nav-stall, look-round, settle-unreachable, detour, dwell, breadth-first, split-heir, trim"
"""``planner.ablation.ABLATIONS``' names, as the help lists them (written out: importing the
planner would cost every command its start-up; a test keeps the two the same)."""
AblateOption = Annotated[
    str,
    typer.Option(
        help="Switch off the planner's stated constants, comma-separated: "
        f"{ABLATE_HELP_NAMES} (an ablation)."
    ),
]
ScenarioOption = Annotated[
    str,
    typer.Option(
        help="A built-in scenario (empty-room, recycle-bin, clutter, push, custom-kind, hall, "
        "corridor, walking, l-room, pillars), random(SEED), or a TOML file."
    ),
]
SeedOption = Annotated[int, typer.Option(help="Seeds the world's noise and the babbling.")]
WorkersOption = Annotated[
    int | None,
    typer.Option(
        help="Processes for the experimenter's trials (the results do not depend on it) "
        "\\[default: the cores, at most 2]."
    ),
]
DEFAULT_DB = DEFAULT_URL


class OptionError(OntogenyError, ValueError):
    """Raised when a command-line option's value breaks its rule."""


MAX_MINUTES = 1440.0
"""The longest development a command takes, simulated minutes (a day)."""


def check_minutes(value: float | None, option: str = "--minutes") -> float | None:
    """Simulated minutes: None (the command's default) or finite, positive and at most MAX_MINUTES."""
    if value is None:
        return None
    if not math.isfinite(value) or value <= 0 or value > MAX_MINUTES:
        raise OptionError(
            f"{option} must be a positive number of minutes up to {MAX_MINUTES:g}, "
            f"actual value: {value:g}"
        )
    return value


def check_workers(value: int | None, option: str = "--workers") -> int | None:
    """Worker processes: None (the default) or a positive whole number."""
    if value is not None and value < 1:
        raise OptionError(f"{option} must be a positive number of processes, actual value: {value}")
    return value


def check_seconds(value: float | None, option: str = "--seconds") -> float | None:
    """A duration: None (the command's default) or finite, positive and at most MAX_SECONDS."""
    if value is None:
        return None
    if not math.isfinite(value) or value <= 0 or value > MAX_SECONDS:
        raise OptionError(
            f"{option} must be a positive number of seconds up to {MAX_SECONDS:g}, "
            f"actual value: {value:g}"
        )
    return float(value)


def check_seed(value: int, option: str = "--seed") -> int:
    """A seed: a whole number from 0 to 2**63 - 1 (numpy's and SQL's integers)."""
    if not 0 <= value <= MAX_SEED:
        raise OptionError(
            f"{option} must be a whole number from 0 to 2**63 - 1, actual value: {value}"
        )
    return value


def check_finite(value: float | None, option: str) -> float | None:
    """A number that must be finite when given."""
    if value is not None and not math.isfinite(value):
        raise OptionError(f"{option} must be a finite number, actual value: {value}")
    return value


def out_dir(path: Path, option: str = "--out") -> Path:
    """The folder for a command's pictures: made if missing; anything else there is an error."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OptionError(
            f"{option} must name a folder that can be made or written, actual value: {str(path)!r} "
            f"({error.strerror or error})"
        ) from None
    if not path.is_dir():
        raise OptionError(f"{option} must name a folder, actual value: {str(path)!r} (a file)")
    return path


LogOption = Annotated[
    Path | None,
    typer.Option(
        help="Replay a recorded text log instead (DP-SLAM or CARMEN).", show_default=False
    ),
]
BagOption = Annotated[
    Path | None,
    typer.Option(
        help="Replay a ROS 1 (.bag) or ROS 2 (folder) bag instead: its LaserScan and odometry.",
        show_default=False,
    ),
]
FovOption = Annotated[
    float | None,
    typer.Option(
        help="A log's laser field of view, degrees, centred ahead (default: 180).",
        show_default=False,
    ),
]
RangeMaxOption = Annotated[
    float | None,
    typer.Option(
        help="The no-return reading of a recording's laser, m (default: a log 8.183, a bag the "
        "messages' range_max).",
        show_default=False,
    ),
]
ScanTopicOption = Annotated[
    str | None,
    typer.Option(help="A bag's LaserScan topic (default: its only one).", show_default=False),
]
OdomTopicOption = Annotated[
    str | None,
    typer.Option(
        help="A bag's nav_msgs/Odometry topic (default: /odom, else tf).", show_default=False
    ),
]
LaserMountOption = Annotated[
    str | None,
    typer.Option(
        help="The laser's pose on the robot's base in a bag, x,y,theta (m, m, rad) "
        "(default: from tf_static).",
        show_default=False,
    ),
]
ExecutorOption = Annotated[
    str,
    typer.Option(
        "--executor",
        help="Where the trials run: process (a pool on this machine) or ray (pip install "
        "'ontogeny\\[cluster]'); the same trials and seeds either way.",
    ),
]
AddressOption = Annotated[
    str | None,
    typer.Option(
        "--address",
        help="An existing Ray cluster (e.g. ray://head:10001 or auto) for --executor ray "
        "(default: a local Ray of --workers CPUs).",
        show_default=False,
    ),
]
FootprintOption = Annotated[
    str | None,
    typer.Option(
        help="The robot's body as the laser sees it, a box xmin,ymin,xmax,ymax in the "
        "laser's frame (m): readings inside it are masked (default: none masked).",
        show_default=False,
    ),
]
