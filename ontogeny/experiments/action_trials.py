"""Babbling trials for action learning: the experimenter puts an object near the robot, it babbles.

One trial is one configuration (the paper: "the experimenter changed the environment between
trials"): the default 6 x 4 m room, the robot at a random pose at least ``WALL_CLEARANCE`` from the
walls, and one object of a random kind (a heavy, unpushable one in ``HEAVY_SHARE`` of the trials)
that the experimenter places at ``PLACE_AT`` s near the robot, where the robot has seen clear floor:
in ``WIDE_SHARE`` of the trials anywhere within ``WIDE_BEARING`` of straight ahead (off to the
side: driving at it hardly shortens its dist, pushing it slides it off the robot's front, which is
what gives the approach and the push their angle windows), else within ``BEARING`` of ahead; against its front in ``TOUCH_SHARE`` of the
trials (its outline within ``TOUCH_GAP`` of the robot's disc), else ``GAP`` away. The robot holds
still until ``BABBLE_FROM`` s (it looks at the room, then at the new object) and babbles from then
on. Short trials with the object close make turning, approaching and pushing all frequent: random
babbling alone seldom reaches contact (with 30 s trials and the object 0.05 to 0.9 m off, 5 of
212 samples were a push: contact, object ahead, driving on).

A trial runs in a worker process and returns its tick record (``grounding.action_data.TickLog``)
and, from the simulator's truth (evaluation only), the kind of object each tracker was on.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
import pymunk

from grounding.action_data import TickLog, TickRecorder
from grounding.babbling import Babbler
from grounding.loop import ClosedLoop
from grounding.pipeline import Perception, Percepts
from sim.objects import CATALOGUE
from sim.robot import ROBOT_RADIUS
from sim.scenario import Scenario, scenario_from_dict
from sim.sensors import STOP, TICK, MotorCommand, Pose
from sim.world import World

PUSHABLE_KINDS = (
    "recycle-bin",
    "box-small",
    "box-medium",
    "box-long",
    "box-wide",
    "cylinder",
    "trash-can",
    "triangle",
    "l-shape",
    "hexagon",
)
"""Kinds the experimenter brings that the robot can push (the chair's 2 cm legs and the 5 cm tube
are left out: the first is four objects to the laser, the second a few beams)."""
HEAVY_KINDS = ("crate", "filing-cabinet")
"""Kinds too heavy to push (``sim.objects.ObjectKind.pushable`` is False)."""
HEAVY_SHARE = 0.25
"""The share of trials with a heavy object."""
ROOM = (6.0, 4.0)
WALL_CLEARANCE = 0.9
"""m between the robot's start and every wall."""
GAP = (0.05, 1.5)
"""m between the robot's disc and the object's outline when it is not placed touching (far
objects make the approach's lower dist bound matter: with 0.05 to 0.6 m it was not significant on
one seed in five)."""
TOUCH_SHARE = 0.5
"""The share of trials in which the object is put against the robot's front (a gap below
``TOUCH_GAP``): pushing needs contact, which babbling alone reaches seldom."""
TOUCH_GAP = 0.03
"""m: at most this between the robot's disc and a touching object's outline."""
BEARING = math.radians(25.0)
"""The object is placed within this of straight ahead, rad (outside the wide trials)."""
WIDE_BEARING = math.radians(80.0)
"""In the wide trials the object is placed within this of straight ahead, rad (the laser sees
90 degrees to either side)."""
WIDE_SHARE = 0.25
"""The share of trials whose object is placed over the wide range of bearings (5 seeds of 30
minutes: with 0.25, II has a window around 90 on 3 seeds; with 0, on none; with 0.5, on 1, and
the pushes in context, fewer on-axis, move the pushable kinds less often)."""
PLACE_AT = 1.0
"""s: when the experimenter places the object."""
BABBLE_FROM = 2.0
"""s: when the robot starts babbling (it has seen the object for a second)."""


@dataclass(frozen=True)
class TrialSpec:
    """One trial: which seed series it belongs to, its index, its length in simulated seconds."""

    seed: int
    index: int
    seconds: float
    heavy_share: float = HEAVY_SHARE


@dataclass(frozen=True)
class TrialResult:
    """What a trial returns: its tick record, the object's kind, each tracker's kind (truth).

    ``tracker_kind`` maps a tracker id to the kind of object most of its support beams hit
    (``"none"``: a wall or nothing: a phantom); ``object_xy`` where the object really was. ``cpu_s`` is the CPU time the trial took in its
    process (one core; other work on the machine does not count); ``simulated_s`` its length.
    """

    spec: TrialSpec
    kind: str
    log: TickLog
    tracker_kind: dict[int, str] = field(default_factory=dict)
    object_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    """float (K, 2): the object's true centroid at each tick (NaN before it is placed)."""
    simulated_s: float = 0.0
    cpu_s: float = 0.0


def trial_rng(spec: TrialSpec) -> np.random.Generator:
    """The trial's own generator: the same (seed, index) gives the same trial."""
    return np.random.default_rng([spec.seed, spec.index, 0xAC7])


def trial_scenario(spec: TrialSpec) -> Scenario:
    """The trial's configuration: robot pose, object kind, and where the experimenter puts it."""
    rng = trial_rng(spec)
    width, height = ROOM
    heavy = rng.random() < spec.heavy_share
    kinds = HEAVY_KINDS if heavy else PUSHABLE_KINDS
    kind = kinds[int(rng.integers(len(kinds)))]
    radius = CATALOGUE[kind].radius
    for _ in range(200):
        robot = Pose(
            float(rng.uniform(WALL_CLEARANCE, width - WALL_CLEARANCE)),
            float(rng.uniform(WALL_CLEARANCE, height - WALL_CLEARANCE)),
            float(rng.uniform(-math.pi, math.pi)),
        )
        gap = (0.0, TOUCH_GAP) if rng.random() < TOUCH_SHARE else GAP
        clearance = float(rng.uniform(*gap))
        spread = WIDE_BEARING if rng.random() < WIDE_SHARE else BEARING
        bearing = float(rng.uniform(-spread, spread))
        theta = float(rng.uniform(-math.pi, math.pi))
        x, y = _in_front(kind, robot, bearing, theta, clearance)
        if radius + 0.05 < x < width - radius - 0.05 and radius + 0.05 < y < height - radius - 0.05:
            break
    else:  # pragma: no cover - a 6 x 4 m room always has room
        raise RuntimeError(f"no placement for trial {spec}")
    data = {
        "description": f"action babbling trial {spec.index} of seed {spec.seed}: a {kind}",
        "room": {"width": width, "height": height},
        "robot": {"x": robot.x, "y": robot.y, "theta": robot.theta},
        "objects": [
            {
                "name": "object",
                "kind": kind,
                "x": x,
                "y": y,
                "theta": theta,
                "present": False,
            }
        ],
        "events": [{"t": PLACE_AT, "action": "place", "object": "object"}],
    }
    return scenario_from_dict(data, f"trial({spec.seed}, {spec.index})")


def _in_front(
    kind: str, robot: Pose, bearing: float, theta: float, clearance: float
) -> tuple[float, float]:
    """Where to put an object of ``kind`` (turned to ``theta``) on the ray at ``bearing`` from
    the robot so that its outline is ``clearance`` m from the robot's disc."""
    heading = robot.theta + bearing
    reach = ROBOT_RADIUS + CATALOGUE[kind].radius + clearance
    for _ in range(4):  # the outline's distance along the ray, refined
        x = robot.x + reach * math.cos(heading)
        y = robot.y + reach * math.sin(heading)
        _, shapes = CATALOGUE[kind].build(Pose(x, y, theta), pymunk.Body.KINEMATIC)
        for shape in shapes:
            shape.cache_bb()
        nearest = min(s.point_query((robot.x, robot.y)).distance for s in shapes)
        reach -= nearest - ROBOT_RADIUS - clearance
    return robot.x + reach * math.cos(heading), robot.y + reach * math.sin(heading)


class LookThenBabble:
    """A driver: hold still until ``start`` s, then babble (periods stay aligned to ``hold``)."""

    def __init__(self, babbler: Babbler, start: float) -> None:
        self.babbler = babbler
        self.start = start

    def command(self, percepts: Percepts) -> MotorCommand:
        t = percepts.t
        return STOP if t < self.start - 1e-9 else self.babbler.at(t)


def run_trial(spec: TrialSpec) -> TrialResult:
    """Run one trial (in any process): babble, perceive, record every tick."""
    clock = time.process_time()
    scenario = trial_scenario(spec)
    world_seed = int(trial_rng(spec).integers(2**31))
    world = World(scenario, seed=world_seed)
    perception = Perception(scenario.robot)
    driver = LookThenBabble(Babbler(world_seed + 1), BABBLE_FROM)
    recorder = TickRecorder()
    votes: dict[int, Counter[str]] = {}
    object_xy: list[tuple[float, float]] = []
    kind = scenario.objects[0].kind
    ticks = round(spec.seconds / TICK)
    loop = ClosedLoop(world, perception, world.frame)
    for frame, percepts in loop.run(driver, ticks + 1):
        recorder.add(frame.t, frame.command, percepts)
        thing = world.truth().objects["object"]
        object_xy.append((thing.pose.x, thing.pose.y) if thing.present else (math.nan, math.nan))
        if percepts.snapshots:
            beams = world.truth().beam_object
            for snapshot in percepts.snapshots:
                if snapshot.tracker is None:
                    continue
                hit = Counter(beams[i] for i in snapshot.support).most_common(1)[0][0]
                votes.setdefault(snapshot.tracker, Counter())[kind if hit else "none"] += 1
    tracker_kind = {tracker: c.most_common(1)[0][0] for tracker, c in votes.items()}
    return TrialResult(
        spec,
        kind,
        recorder.log(),
        tracker_kind,
        np.array(object_xy, dtype=np.float64).reshape(-1, 2),
        simulated_s=ticks * TICK,
        cpu_s=time.process_time() - clock,
    )
