"""One occasion of the classification experiment: a fresh world and map, one object, its shape.

The experimenter (this module, which may read the simulator) builds a room with one object of a
kind at a random position and heading, placed at ``PLACE_AT`` s after the robot has seen the floor
clear, sweeping its beams to and fro (an object present from the start would be part of the static
map, not a tracker). The robot then holds still, babbles, and runs the pre-wired inspection (``grounding.shapes.inspection``); the
shape is made from the views *it* kept, with its own pose estimates (``grounding.shapes.shape``). The
truth is read only to record where the object really was, for scoring.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from grounding.actions.babbling import Babbler
from grounding.loop import ClosedLoop, Hold
from grounding.objects.snapshots import SnapshotConfig
from grounding.pipeline import Perception, PerceptionConfig
from grounding.shapes.inspection import Inspection
from grounding.shapes.shape import ShapeConfig, ShapeModel, consistent_shape
from kb.errors import ShapeError
from kb.ontology import SituatedView
from ontogeny.experiments.kinds_file import kind_spec, kind_table
from ontogeny.experiments.kinds_file import symmetry_order as outline_symmetry
from sim.lidar import LidarConfig
from sim.objects import CATALOGUE, ObjectKind
from sim.odometry import OdometryNoise
from sim.scenario import Scenario, scenario_from_dict
from sim.sensors import STOP, TICK, MotorCommand, Pose
from sim.world import World

ROOM = 8.0
"""m: the square room of every occasion (room to circle an object anywhere in its middle)."""
PLACE_AT = 2.0
"""s: when the experimenter places the object (the robot has seen the floor clear by then)."""
STILL_UNTIL = 2.5
BABBLE_FOR = 1.0
MAX_SECONDS = 150.0
START = 1.4
"""m from the object's centre where the robot starts, facing it: near enough that a 10 cm tube
spans the 4 beams a tracker needs to be born."""
POSE_SECONDS = 20.0
"""s of babbling around the object once its shape is known, scoring loc and head (Eq 14)."""

PERCEPTION = PerceptionConfig(snapshots=SnapshotConfig(merge=0.45))
"""The pipeline of the experiment: clusters within 0.45 m are one snapshot, so the four legs of a
chair (0.38 m apart) are one object; with one object in the room nothing else is merged."""


@dataclass(frozen=True)
class Occasion:
    """What one occasion produced: the learned shape (None when none could be made) and truth."""

    kind: str
    occasion: int
    seed: int
    shape: ShapeModel | None
    views: int
    trackers: tuple[int, ...]
    truth: Pose
    seconds: float
    wall_s: float
    error: str = ""
    loc_errors: tuple[float, ...] = ()
    """m, per tick of the babbling after learning: loc(tau) (Eq 14) against the truth."""
    head_errors: tuple[float, ...] = ()
    """rad, likewise head(tau), modulo the kind's symmetry (empty for a round kind)."""
    kept: tuple[SituatedView, ...] = ()
    """The views the shape was made from (only when asked for: ``run_occasion``'s ``keep_views``)."""


def occasion_scenario(
    kind: str, seed: int, spec: ObjectKind | None = None
) -> tuple[Scenario, Pose]:
    """The room of one occasion: the object's random pose and the robot ``START`` from it, facing it.

    ``spec``: the kind itself when it is not the catalogue's (a scenario file's own kind).
    """
    rng = np.random.default_rng(seed)
    ox, oy = (float(v) for v in rng.uniform(3.2, 4.8, size=2))
    heading = float(rng.uniform(-math.pi, math.pi))
    around = float(rng.uniform(-math.pi, math.pi))
    rx, ry = ox + START * math.cos(around), oy + START * math.sin(around)
    data = {
        "description": f"one {kind} for the classification experiment (seed {seed})",
        "room": {"width": ROOM, "height": ROOM},
        "robot": {"x": rx, "y": ry, "theta": around + math.pi},
        "objects": [
            {"name": "object", "kind": kind, "x": ox, "y": oy, "theta": heading, "present": False}
        ],
        "events": [{"t": PLACE_AT, "action": "place", "object": "object"}],
    }
    if spec is not None and spec.name not in CATALOGUE:
        data["kinds"] = [kind_table(spec)]
    return scenario_from_dict(data, f"classify({kind}, {seed})"), Pose(ox, oy, heading)


def run_occasion(
    kind: str,
    occasion: int,
    seed: int,
    *,
    max_seconds: float = MAX_SECONDS,
    shape_config: ShapeConfig | None = None,
    pose_seconds: float = POSE_SECONDS,
    spec: ObjectKind | None = None,
    lidar: LidarConfig | None = None,
    odometry: OdometryNoise | None = None,
    keep_views: bool = False,
) -> Occasion:
    """Run one occasion (module doc) and return its shape; ``spec``: the kind itself when it is
    not the catalogue's; ``lidar`` and ``odometry``: the world's laser and odometry noise (the
    simulator's defaults when None); ``keep_views``: also return the kept views (``Occasion.kept``)."""
    start = time.perf_counter()
    scenario, truth = occasion_scenario(kind, seed, spec)
    world = World(scenario, seed=seed, lidar=lidar, odometry=odometry)
    perception = Perception(scenario.robot, replace(PERCEPTION))
    loop = ClosedLoop(world, perception, first=world.frame)
    inspection = Inspection()
    babbler = Babbler(seed + 1)
    ticks = round(max_seconds / TICK)
    still = Hold(STOP)
    seconds = 0.0
    for phase, driver, until in (
        # Before the object comes, the robot sweeps its beams a little to and fro: from one
        # still pose some cells between beams are never crossed, never ever-clear, and an
        # object's readings there would be static and eat it into the map.
        ("look", Hold(MotorCommand(0.0, 0.3)), PLACE_AT / 2),
        ("look back", Hold(MotorCommand(0.0, -0.3)), PLACE_AT),
        ("still", still, STILL_UNTIL),
        ("babble", babbler, STILL_UNTIL + BABBLE_FOR),
        ("inspect", inspection, max_seconds),
    ):
        n = max(0, min(ticks, round((until - seconds) / TICK)))
        for _frame, percepts in loop.run(driver, n):
            seconds = percepts.t
            if percepts.t >= PLACE_AT:
                inspection.observe(percepts)
            if phase == "inspect" and inspection.done:
                break
    views = inspection.views
    shape = None
    error = ""
    tracker = inspection.trackers[-1] if inspection.trackers else -1
    kept = views.of_tracker(tracker)
    try:
        shape = consistent_shape(kept, shape_config)
    except ShapeError as failure:
        error = str(failure)
    loc_errors: list[float] = []
    head_errors: list[float] = []
    if shape is not None and pose_seconds > 0:
        loc_errors, head_errors = _score_object_pose(
            loop, world, perception, shape, tracker, spec or kind, seed, pose_seconds
        )
    return Occasion(
        kind,
        occasion,
        seed,
        shape,
        len(views.views),
        tuple(inspection.trackers),
        truth,
        seconds,
        time.perf_counter() - start,
        error,
        tuple(loc_errors),
        tuple(head_errors),
        kept if keep_views else (),
    )


def symmetry_order(kind: str | ObjectKind) -> int:
    """How many times the kind's outline maps onto itself in a turn (0: round, any angle),
    computed from the outline itself (``ontogeny.experiments.kinds_file.symmetry_order``)."""
    return outline_symmetry(kind_spec(kind))


def _score_object_pose(
    loop: ClosedLoop,
    world: World,
    perception: Perception,
    shape: ShapeModel,
    tracker: int,
    kind: str | ObjectKind,
    seed: int,
    seconds: float,
) -> tuple[list[float], list[float]]:
    """Babble around the object with its shape known (Eq 14 each tick); score against truth.

    The model's frame sits at ``shape.origin`` in the map; where that frame truly is follows the
    object's true pose by a fixed offset, measured once here from the truth (evaluation only).
    """
    from grounding.shapes.object_pose import ObjectPoses

    objects = ObjectPoses()
    objects.match(tracker, 0, shape, shape.origin)
    perception.objects = objects
    offset = world.truth().objects["object"].pose.relative(shape.origin)
    order = symmetry_order(kind)
    loc_errors, head_errors = [], []
    for _frame, percepts in loop.run(Babbler(seed + 2), round(seconds / TICK)):
        estimate = {
            p.name: p.value
            for p in percepts.percepts
            if p.subject is not None and p.name in ("loc", "head")
        }
        if "loc" not in estimate:
            continue
        frame = Pose(*estimate["loc"], estimate["head"])  # type: ignore[misc]
        where = world.truth().objects["object"].pose.compose(offset)
        loc_errors.append(math.dist((frame.x, frame.y), (where.x, where.y)))
        if order:
            period = 2 * math.pi / order
            gap = (frame.theta - where.theta) % period
            head_errors.append(min(gap, period - gap))
    perception.objects = None
    return loc_errors, head_errors
