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

loc(tau) and head(tau) come from shape matching (Eq 14, ``loc_source="eq14"``, the default): each
worker first learns one shape per kind the experimenter brings, once, from one inspection
occasion each (``ontogeny.experiments.occasions``: the robot circles the object and makes its
shape from its own views; seeded by ``SHAPE_SEED`` alone, so the shapes do not depend on the run's
seed or the number of workers), each shape one concept, labelled with its kind as the
experimenter names what the robot saw. In a trial, every tracker's views are matched by Eq 14
against every concept's shape, their match costs accumulated per concept, and the tracker is
followed (and re-matched as more of it is seen) as its concept of least accumulated cost, when
that is at most ``planner.binding.MATCH_BOUND`` (``grounding.shapes.recognition``), by
``grounding.shapes.object_pose.ObjectPoses`` on the loop's perception, so the recorded loc(tau) is Eq
14's. ``loc_source="snapshot-centre"`` keeps the stand-in (the snapshot circle's centre).

A trial runs in a worker process and returns its tick record (``grounding.actions.action_data.TickLog``),
the concept the robot matched each tracker to and, from the simulator's truth (evaluation only),
the kind of object each tracker was on.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from dataclasses import dataclass, field
from functools import cache

import numpy as np
import pymunk

from grounding.actions.action_data import (
    EQ14,
    LOC_SOURCE,
    ActionDataError,
    TickLog,
    TickRecorder,
)
from grounding.actions.babbling import Babbler
from grounding.loop import ClosedLoop
from grounding.pipeline import Perception, Percepts
from grounding.shapes.recognition import Recognizer, pooled
from grounding.shapes.shape import ShapeModel
from kb.errors import ShapeError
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
LOC_SOURCES = (EQ14, LOC_SOURCE)
"""Where loc(tau) comes from in the trials: Eq 14 (the default) or the snapshot circle's centre."""
SHAPE_SEED = 7_331
"""The inspection occasions' seed (one occasion per kind, ``learn_kind_shapes``)."""
PUSH_COMMAND = MotorCommand(0.2, 0.0)
"""What the robot does in a push trial from ``BABBLE_FROM`` on: drive ahead, one of the babbled
commands (Figure 5's push law)."""
PUSH_SECONDS = 5.0
"""Simulated seconds of a push trial: 1 s looking, 1 s seeing the object, 3 s (3 steps) ahead."""
PUSH_TRIALS = 3
"""Push trials per kind per seed (``push_specs``)."""
PUSH_INDEX = 100_000
"""Push trials' indices start here (their generators differ from every babbling trial's)."""


@dataclass(frozen=True)
class TrialSpec:
    """One trial: which seed series it belongs to, its index, its length in simulated seconds."""

    seed: int
    index: int
    seconds: float
    heavy_share: float = HEAVY_SHARE
    loc_source: str = EQ14
    kind: str | None = None
    """The kind the experimenter brings (None: drawn, a heavy one in ``heavy_share``)."""
    push: bool = False
    """A push trial (``push_specs``): the object always against the robot's front, within
    ``BEARING`` of ahead, and the robot drives ahead (``PUSH_COMMAND``) instead of babbling."""
    room: tuple[float, float] = ROOM
    """The empty room's width and height, m (``ontogeny learn``: the scenario's own room)."""
    push_command: tuple[float, float] | None = None
    """(drive, turn) a push trial gives (None: ``PUSH_COMMAND``; ``ontogeny learn``: its
    learned push action's control law)."""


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
    ticks: tuple = ()
    """With ``record``: every tick's (trackers, ended, snapshots, percepts, frame record), as a
    ``kb.store.RunWriter`` takes them (``ontogeny learn`` stores each trial as a run)."""
    tracker_concept: dict[int, str] = field(default_factory=dict)
    """The concept (its label) the robot followed each tracker as at the trial's end (Eq 14 ran
    on it); others none."""
    robot_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    """float (K, 2): the robot's true position at each tick (evaluation only)."""
    switches: int = 0
    """How many times a tracker was re-matched to another concept as more of it was seen."""
    shapes_cpu_s: float = 0.0
    """CPU seconds this process spent learning the kinds' shapes before this trial (the first
    trial of each worker; not in ``cpu_s``)."""
    tracker_views: dict[int, dict[str, list[float]]] = field(default_factory=dict)
    """Each tracker's match cost on each of its views, per concept (label) still tried on it
    (``grounding.shapes.recognition.Evidence.views``, the dropped concepts left out): what
    ``grounding.shapes.recognition.decide`` keys the object by."""


def trial_rng(spec: TrialSpec) -> np.random.Generator:
    """The trial's own generator: the same (seed, index) gives the same trial."""
    return np.random.default_rng([spec.seed, spec.index, 0xAC7])


def trial_scenario(spec: TrialSpec) -> Scenario:
    """The trial's configuration: robot pose, object kind, and where the experimenter puts it."""
    rng = trial_rng(spec)
    width, height = spec.room
    heavy = rng.random() < spec.heavy_share
    kinds = HEAVY_KINDS if heavy else PUSHABLE_KINDS
    kind = kinds[int(rng.integers(len(kinds)))]
    kind = spec.kind or kind  # drawn all the same: the generator's sequence does not change
    radius = CATALOGUE[kind].radius
    for _ in range(200):
        robot = Pose(
            float(rng.uniform(WALL_CLEARANCE, width - WALL_CLEARANCE)),
            float(rng.uniform(WALL_CLEARANCE, height - WALL_CLEARANCE)),
            float(rng.uniform(-math.pi, math.pi)),
        )
        gap = (0.0, TOUCH_GAP) if rng.random() < TOUCH_SHARE or spec.push else GAP
        clearance = float(rng.uniform(*gap))
        spread = WIDE_BEARING if rng.random() < WIDE_SHARE and not spec.push else BEARING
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
    body, shapes = _probe(kind)
    for _ in range(4):  # the outline's distance along the ray, refined
        x = robot.x + reach * math.cos(heading)
        y = robot.y + reach * math.sin(heading)
        body.position = (x, y)  # as ``build`` puts a new body: position, then angle
        body.angle = theta
        for shape in shapes:
            shape.cache_bb()
        nearest = min(s.point_query((robot.x, robot.y)).distance for s in shapes)
        reach -= nearest - ROBOT_RADIUS - clearance
    return robot.x + reach * math.cos(heading), robot.y + reach * math.sin(heading)


@cache
def _probe(kind: str) -> tuple[pymunk.Body, tuple[pymunk.Shape, ...]]:
    """A kinematic body of ``kind`` and its shapes, in no space, that ``_in_front`` moves to
    each spot it tries: one per kind and process instead of four new ones a try (a kinematic
    body's centre of gravity stays at its origin, so its pose alone places its shapes)."""
    return CATALOGUE[kind].build(Pose(0.0, 0.0, 0.0), pymunk.Body.KINEMATIC)


def push_specs(seed: int, per_kind: int = PUSH_TRIALS, loc_source: str = EQ14) -> list[TrialSpec]:
    """A seed's push trials: ``per_kind`` of every kind the experimenter brings.

    Babbling reaches a push seldom (about one push episode in ten trials with the object against
    the robot), so a kind's pushability rested on a few episodes (the l-shape's on 3, a 6-79 %
    interval). In a push trial the experimenter puts the object against the robot's front and
    the robot drives ahead for 3 steps; its samples are not learned from (the actions come from
    babbling alone), only judged by the learned push action (``grounding.actions.pushability``: its
    context and control law must hold, as for a babbled push).
    """
    return [
        TrialSpec(seed, PUSH_INDEX + i, PUSH_SECONDS, loc_source=loc_source, kind=kind, push=True)
        for i, kind in enumerate(
            kind for kind in PUSHABLE_KINDS + HEAVY_KINDS for _ in range(per_kind)
        )
    ]


class LookThenPush:
    """A driver: hold still until ``start`` s, then drive ahead (``push``: ``PUSH_COMMAND``)."""

    def __init__(self, start: float, push: MotorCommand = PUSH_COMMAND) -> None:
        self.start = start
        self.push = push

    def command(self, percepts: Percepts) -> MotorCommand:
        return STOP if percepts.t < self.start - 1e-9 else self.push


class LookThenBabble:
    """A driver: hold still until ``start`` s, then babble (periods stay aligned to ``hold``)."""

    def __init__(self, babbler: Babbler, start: float) -> None:
        self.babbler = babbler
        self.start = start

    def command(self, percepts: Percepts) -> MotorCommand:
        t = percepts.t
        return STOP if t < self.start - 1e-9 else self.babbler.at(t)


@cache
def learn_kind_shapes(seed: int = SHAPE_SEED) -> dict[str, ShapeModel]:
    """One shape per kind the experimenter brings, each from one inspection occasion (module
    doc), in its object frame centred on its readings' enclosing circle; learned once per process.

    Raises:
        ShapeError: an occasion made no shape.
    """
    from ontogeny.experiments.occasions import run_occasion
    from planner.binding import centred

    shapes: dict[str, ShapeModel] = {}
    for kind in PUSHABLE_KINDS + HEAVY_KINDS:
        occasion = run_occasion(kind, 0, seed, pose_seconds=0.0)
        if occasion.shape is None:
            raise ShapeError(f"the {kind}'s inspection occasion made no shape: {occasion.error}")
        shapes[kind] = centred(occasion.shape.in_object_frame())
    return shapes


def _hits_object(owners: list[int], support: tuple[int, ...]) -> bool:
    """Whether what most of the support's beams hit is an object (``World.beam_owners``: > 0),
    a tie going to what the first of them hit (as ``Counter.most_common`` breaks it)."""
    hits = [owners[i] for i in support]
    if max(hits) > 1:  # two objects or more among them: count each
        return Counter(hits).most_common(1)[0][0] > 0
    on = len(hits) - hits.count(0)
    off = len(hits) - on
    return on > off or (on == off and hits[0] > 0)


def run_trial(
    spec: TrialSpec, shapes: dict[str, ShapeModel] | None = None, record: bool = False
) -> TrialResult:
    """Run one trial (in any process): babble, perceive, record every tick.

    Args:
        spec: the trial.
        shapes: the concepts' shapes the robot recognises trackers by, by label (None: one per
            kind, ``learn_kind_shapes``; ``ontogeny learn``: the robot's own concepts, by id).
        record: also return every tick as the knowledge base stores it (``TrialResult.ticks``).
    """
    if spec.loc_source not in LOC_SOURCES:
        raise ActionDataError(
            f"loc(tau) comes from one of {', '.join(LOC_SOURCES)}, actual: {spec.loc_source!r}"
        )
    shapes_cpu = 0.0
    if spec.loc_source == EQ14 and shapes is None:
        clock = time.process_time()
        shapes = learn_kind_shapes()  # once per process: later calls cost nothing
        shapes_cpu = time.process_time() - clock
    clock = time.process_time()
    scenario = trial_scenario(spec)
    world_seed = int(trial_rng(spec).integers(2**31))
    world = World(scenario, seed=world_seed)
    perception = Perception(scenario.robot)
    recognizer = Recognizer(shapes, perception) if spec.loc_source == EQ14 else None
    push = PUSH_COMMAND if spec.push_command is None else MotorCommand(*spec.push_command)
    driver = (
        LookThenPush(BABBLE_FROM, push)
        if spec.push
        else LookThenBabble(Babbler(world_seed + 1), BABBLE_FROM)
    )
    recorder = TickRecorder(centre_fallback=spec.loc_source != EQ14)
    votes: dict[int, Counter[str]] = {}
    object_xy: list[tuple[float, float]] = []
    robot_xy: list[tuple[float, float]] = []
    kind = scenario.objects[0].kind
    ticks = round(spec.seconds / TICK)
    loop = ClosedLoop(world, perception, world.frame)
    absent = (math.nan, math.nan)
    robot_body = world.robot.body
    kept: list[tuple] = []
    if record:
        from ontogeny.learning import frame_record
    for frame, percepts in loop.run(driver, ticks + 1):
        recorder.add(frame.t, frame.command, percepts)
        if record:
            kept.append(
                (
                    tuple(percepts.trackers),
                    tuple(percepts.ended),
                    tuple(percepts.snapshots),
                    tuple(percepts.percepts),
                    frame_record(frame, percepts, scan=False),
                )
            )
        if recognizer is not None:
            recognizer.observe(percepts)
        # truth, for evaluation only
        object_xy.append(world.object_position("object") or absent)
        robot_xy.append(robot_body.position)
        if percepts.snapshots:
            owners: list[int] | None = None
            for snapshot in percepts.snapshots:
                if snapshot.tracker is None:
                    continue
                if owners is None:
                    owners = world.beam_owners().tolist()
                label = kind if _hits_object(owners, snapshot.support) else "none"
                tally = votes.get(snapshot.tracker)
                if tally is None:
                    tally = votes[snapshot.tracker] = Counter()
                tally[label] += 1
    tracker_kind = {tracker: c.most_common(1)[0][0] for tracker, c in votes.items()}
    return TrialResult(
        spec,
        kind,
        recorder.log(),
        tracker_kind,
        np.array(object_xy, dtype=np.float64).reshape(-1, 2),
        simulated_s=ticks * TICK,
        cpu_s=time.process_time() - clock,
        ticks=tuple(kept),
        tracker_concept=dict(recognizer.concept) if recognizer is not None else {},
        robot_xy=np.array(robot_xy, dtype=np.float64).reshape(-1, 2),
        shapes_cpu_s=shapes_cpu,
        switches=len(recognizer.switches) if recognizer is not None else 0,
        tracker_views=_views(recognizer),
    )


def _views(recognizer: Recognizer | None) -> dict[int, dict[str, list[float]]]:
    if recognizer is None:
        return {}
    return {
        tracker: {recognizer.labels[c]: list(v) for c, v in pooled([evidence]).items()}
        for tracker, evidence in recognizer.evidence.items()
    }
