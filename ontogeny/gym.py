"""Gymnasium environments of the world: the robot's own senses in, motor commands out.

Importing this module registers ``Ontogeny/Babble-v0`` (the recycle-bin room, no task: reward 0)
and one environment per Table 1 task, ``Ontogeny/Face-v0``, ``Ontogeny/Approach-v0`` and
``Ontogeny/Push-v0`` (the push room from Figure 7's start, the bin at a heading drawn from the
reset's seed, as ``ontogeny eval tasks`` sets each trial up, except that the experimenter places
the bin at ``PLACE_AT`` = 1 s instead of 3 s: a reset replays 2 s of perception, not 4).

>>> import gymnasium as gym
>>> import ontogeny.gym  # registers the environments
>>> env = gym.make("Ontogeny/Face-v0")
>>> obs, info = env.reset(seed=0)
>>> sorted(obs)
['object', 'odometry', 'pose', 'scan', 'tracked']

Each step holds the action (drive m/s, turn rad/s; clipped to the babbling range
``Box([-0.2, -0.4], [0.2, 0.4])``) for one tick (0.1 s), runs the perception pipeline
(``grounding.pipeline.Perception``: map, localization, trackers, percepts) on the frame, and
observes what the robot itself senses:

- ``scan``: the laser's 181 ranges, m (no return and invalid readings as ``range_max``);
- ``odometry``: the wheels' cumulative pose (x, y, theta), m and rad;
- ``pose``: the robot's own pose estimate (scan matched to its map, seeded by odometry);
- ``tracked``: up to ``MAX_TRACKED`` trackers in view, nearest first, one row each:
  (1, angle deg, dist m, loc x, loc y), rows of zeros for none;
- ``object``: the same row for the task's object: the tracker bound to it, the nearest in view
  at the reset (``planner.NearestInView``, as the planner binds without a concept), rebound to
  the nearest in view when it is lost.

The reward is minus the task's percept goal's error (``PerceptGoal.error``) on the robot's own
percept, scaled by ``ERROR_SCALE``; an episode terminates when the goal is reached by that
percept as the planner judges it (``OntogenyEnv.done``) and is truncated after ``MAX_STEPS``. ``info`` carries the simulator's truth for evaluation only
(the robot's and objects' true poses, the goal's error against the truth): an agent that reads
it is not using the robot's own senses. ``render_mode="rgb_array"`` draws the room, the objects'
true outlines, the robot and its scan as a numpy raster.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from grounding.actions.control_law import percept_of
from grounding.loop import ClosedLoop, Hold
from grounding.objects.percepts import Percepts
from grounding.pipeline import Perception
from kb.errors import ConfigurationError
from kb.ontology import PerceptGoal
from sim.objects import CATALOGUE
from sim.odometry import wrap_angle
from sim.scenario import Scenario, load_scenario
from sim.sensors import STOP, TICK, MotorCommand, Pose
from sim.world import Truth, World

TASKS = ("face", "approach", "push")
_UNSET: Any = object()
ENV_IDS = {
    "babble": "Ontogeny/Babble-v0",
    "face": "Ontogeny/Face-v0",
    "approach": "Ontogeny/Approach-v0",
    "push": "Ontogeny/Push-v0",
}
MAX_STEPS = {"babble": 600, "face": 300, "approach": 600, "push": 3000}
"""Ticks before an episode is truncated: 60 s of babbling; Table 1's budgets for the tasks."""
ERROR_SCALE = {"face": 90.0, "approach": 3.0, "push": 3.0}
"""The goal error (deg or m) that costs a reward of -1 a tick."""
MAX_TRACKED = 4
ROW = 5
"""A tracker's row: seen (0 or 1), angle (deg), dist (m), loc x, loc y (m)."""
ACTION_LOW = np.array([-0.2, -0.4], dtype=np.float32)
ACTION_HIGH = np.array([0.2, 0.4], dtype=np.float32)
LOW, HIGH = ACTION_LOW.tolist(), ACTION_HIGH.tolist()
PIXELS_PER_M = 50
PLACE_AT = 1.0
"""When a task's bin is placed, s (``ontogeny eval tasks``: 3 s). Ten scans of the empty room
suffice: the floor under the bin is marked ever-clear and the bin is tracked from its first
scans (the reset's object row, the control laws' success, alike for 0.5, 1 and 3 s); the
episode starts ``planning.SETTLE`` (1 s) later, so a reset costs 20 ticks of perception, not 40."""


class OntogenyEnv(gymnasium.Env):
    """The simulated robot as a Gymnasium environment (module doc).

    Args:
        task: ``babble`` (no goal), ``face``, ``approach`` or ``push``.
        scenario: the scenario for ``babble`` (a name, path or ``Scenario``; default
            ``recycle-bin``); the tasks build theirs from the reset's seed.
        render_mode: None or ``"rgb_array"``.
        max_steps: ticks before truncation (default ``MAX_STEPS[task]``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": round(1 / TICK)}

    def __init__(
        self,
        task: str = "babble",
        scenario: str | Scenario | None = None,
        render_mode: str | None = None,
        max_steps: int | None = None,
    ) -> None:
        if task not in ENV_IDS:
            raise ConfigurationError(
                f"task must be one of {sorted(ENV_IDS)}, actual value: {task!r}"
            )
        if render_mode not in (None, "rgb_array"):
            raise ConfigurationError(
                f"render_mode must be None or 'rgb_array', actual value: {render_mode!r}"
            )
        self.task = task
        self.render_mode = render_mode
        self.max_steps = MAX_STEPS[task] if max_steps is None else int(max_steps)
        if task == "babble":
            self._scenario = (
                scenario
                if isinstance(scenario, Scenario)
                else load_scenario(scenario or "recycle-bin")
            )
        else:
            from ontogeny.experiments.tasks import goal_of

            self._scenario = self._task_scenario(0)
            self.goal: PerceptGoal | None = goal_of(task)
        if task == "babble":
            self.goal = None
        else:
            from planner.backchain import aim_of

            self._aim = aim_of(self.goal)
        first = World(self._scenario, seed=0).frame.scan  # the laser's layout
        beams, self._range_max = len(first.ranges), float(first.range_max)
        self.action_space = spaces.Box(ACTION_LOW, ACTION_HIGH, dtype=np.float32)
        big = np.float32(1e6)
        self.observation_space = spaces.Dict(
            {
                "scan": spaces.Box(0.0, self._range_max, (beams,), dtype=np.float32),
                "odometry": spaces.Box(-big, big, (3,), dtype=np.float32),
                "pose": spaces.Box(-big, big, (3,), dtype=np.float32),
                "tracked": spaces.Box(-big, big, (MAX_TRACKED, ROW), dtype=np.float32),
                "object": spaces.Box(-big, big, (ROW,), dtype=np.float32),
            }
        )
        self.world: World | None = None
        self.loop: ClosedLoop | None = None
        self.percepts: Percepts | None = None
        self.tracker: int | None = None
        self.steps = 0
        self._cache: tuple[Percepts, dict[int | None, dict[str, object]]] | None = None

    # --- building the world -----------------------------------------------------------------

    def _task_scenario(self, seed: int) -> Scenario:
        from ontogeny.experiments.tasks import scenario_for

        scenario = scenario_for(self.task, 0, seed)
        events = tuple(dataclasses.replace(e, t=PLACE_AT) for e in scenario.events)
        return dataclasses.replace(scenario, events=events)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """A fresh world and a fresh mind; the task's object appears at ``PLACE_AT`` (1 s) and the
        episode starts a second later, as ``ontogeny goal`` gives its goal. The seed draws the world's
        noise and (for the tasks) the bin's heading."""
        super().reset(seed=seed)
        from ontogeny.planning import settle_time

        world_seed = int(self.np_random.integers(2**31 - 1))
        if self.task != "babble":
            self._scenario = self._task_scenario(world_seed)
        self.world = World(self._scenario, seed=world_seed)
        self._names = tuple(self.world.truth().objects)
        self.loop = ClosedLoop(self.world, Perception(self._scenario.robot), self.world.frame)
        start = settle_time(self._scenario) if self.task != "babble" else 0.0
        settle = Hold(STOP)
        self.percepts = next(self.loop.run(settle, 1)).percepts
        while self.percepts.t < start - 1e-9:
            self.percepts = next(self.loop.run(settle, 1)).percepts
        self.tracker = None
        self._bind()
        self.steps = 0
        return self._observation(), self._info()

    def step(
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Hold ``action`` (drive m/s, turn rad/s) for one tick; what the robot senses after it."""
        if self.loop is None:
            raise RuntimeError("step() before reset(): call reset() first")
        drive, turn = np.asarray(action, dtype=np.float64).reshape(2).tolist()
        command = MotorCommand(min(max(drive, LOW[0]), HIGH[0]), min(max(turn, LOW[1]), HIGH[1]))
        self.percepts = next(self.loop.run(Hold(command), 1)).percepts
        self._bind()
        self.steps += 1
        reward, terminated, value = 0.0, False, None
        if self.goal is not None:
            value = self.own_value()
            if value is None:
                reward = -1.0
            else:
                reward = -min(1.0, self.goal.error(value) / ERROR_SCALE[self.task])
                terminated = self._aim.done(self.goal, value)
        truncated = not terminated and self.steps >= self.max_steps
        return self._observation(), float(reward), terminated, truncated, self._info(value)

    # --- what the robot senses --------------------------------------------------------------

    def _bind(self) -> None:
        """Keep the bound tracker while it is alive; else the nearest in view."""
        p = self.percepts
        assert p is not None
        alive = {t.id for t in p.trackers}
        if self.tracker is not None and self.tracker in alive:
            return
        seen = self._in_view()
        self.tracker = seen[0][1] if seen else None

    def _by_subject(self) -> dict[int | None, dict[str, object]]:
        """This tick's percepts by subject, read once (``Percepts.of`` scans them all each call)."""
        if self._cache is not None and self._cache[0] is self.percepts:
            return self._cache[1]
        by: dict[int | None, dict[str, object]] = {}
        assert self.percepts is not None
        for p in self.percepts.percepts:
            by.setdefault(p.subject, {})[p.name] = p.value
        self._cache = (self.percepts, by)
        return by

    def _in_view(self) -> list[tuple[float, int]]:
        p = self.percepts
        assert p is not None
        by = self._by_subject()
        out = []
        for snapshot in p.snapshots:
            dist = (
                by.get(snapshot.tracker, {}).get("dist") if snapshot.tracker is not None else None
            )
            if dist is not None:
                out.append((float(dist), snapshot.tracker))  # type: ignore[arg-type]
        return sorted(out)

    def _row(self, tracker: int | None, row: np.ndarray) -> np.ndarray:
        """Fill ``row`` (zeros) with the tracker's row; return it."""
        if tracker is None or self.percepts is None:
            return row
        values = self._by_subject().get(tracker, {})
        angle, dist = values.get("angle"), values.get("dist")
        if angle is None or dist is None:
            return row
        row[:3] = (1.0, angle, dist)
        loc = values.get("loc")
        if loc is None:
            loc = next(
                (s.center for s in self.percepts.snapshots if s.tracker == tracker), None
            )  # as ``percept_of`` does without Eq 14's loc
        if loc is not None:
            row[3:] = loc
        return row

    def own_value(self) -> float | tuple[float, float] | None:
        """The task's percept of the bound object, as the robot perceives it (None: not seen)."""
        if self.goal is None or self.tracker is None or self.percepts is None:
            return None
        return percept_of(self.percepts, self.tracker, self.goal.percept)

    def own_error(self) -> float | None:
        """The goal's error on the robot's own percept (None: the object is not seen)."""
        value = self.own_value()
        return None if value is None or self.goal is None else self.goal.error(value)

    def done(self) -> bool:
        """The goal is reached as the planner's executor judges it: it holds by the robot's own
        percept, at the backchainer's aim (``planner.backchain.aim_of``: a ``within`` goal near
        its centre, a bound just past it), not at the edge where the truth may still disagree."""
        value = self.own_value()
        return self.goal is not None and self._aim.done(self.goal, value)

    def _observation(self) -> dict[str, np.ndarray]:
        assert self.loop is not None and self.loop.frame is not None and self.percepts is not None
        frame = self.loop.frame
        # Fresh arrays each step (an agent may keep them), filled in place: no temporaries.
        scan = np.array(frame.scan.ranges, dtype=np.float32)
        np.fmin(scan, self._range_max, out=scan)  # NaN and +inf read range_max (fmin skips NaN)
        np.maximum(scan, 0.0, out=scan)  # -inf and below zero read 0
        o = frame.odometry
        pose = self.percepts.pose
        tracked = np.zeros((MAX_TRACKED, ROW), dtype=np.float32)
        for i, (_, t) in enumerate(self._in_view()[:MAX_TRACKED]):
            self._row(t, tracked[i])
        return {
            "scan": scan,
            "odometry": np.array((o.x, o.y, o.theta), dtype=np.float32),
            "pose": np.array(pose[:3], dtype=np.float32),
            "tracked": tracked,
            "object": self._row(self.tracker, np.zeros(ROW, dtype=np.float32)),
        }

    # --- evaluation only --------------------------------------------------------------------

    def _truth(self) -> Truth:
        """``world.truth()`` without its beams' owners (``beam_object`` empty), which nothing here
        reads: the robot's and each object's true pose, read once a step."""
        assert self.world is not None
        pose = self.world.robot.pose
        objects = {name: self.world.object_truth(name) for name in self._names}
        return Truth(self.world.t, Pose(pose.x, pose.y, wrap_angle(pose.theta)), objects, ())

    def _info(self, value: Any = _UNSET) -> dict[str, Any]:
        """The simulator's truth (evaluation only) and the robot's own account beside it;
        ``value``: this tick's ``own_value()`` when the caller has it already."""
        assert self.world is not None and self.percepts is not None
        truth = self._truth()
        info: dict[str, Any] = {
            "t": float(self.percepts.t),
            "tracker": self.tracker,
            "truth_robot": tuple(float(v) for v in truth.robot),
            "truth_objects": {
                name: (float(o.pose.x), float(o.pose.y), float(o.pose.theta))
                for name, o in truth.objects.items()
                if o.present
            },
        }
        if self.goal is not None:
            if value is _UNSET:
                value = self.own_value()
            info["own_error"] = None if value is None else self.goal.error(value)
            info["truth_error"] = self.truth_error(truth)
        return info

    def truth_error(self, truth: Any = None) -> float | None:
        """The goal's error against the simulator's truth (Table 1's measures; evaluation only);
        ``truth``: this tick's ``world.truth()`` when the caller has it already."""
        from ontogeny.experiments.tasks import GOAL_XY, outline_distance

        assert self.world is not None and self.goal is not None
        truth = self._truth() if truth is None else truth
        bin_ = truth.objects.get("recycle-bin")
        if bin_ is None or not bin_.present:
            return None
        robot = Pose(*truth.robot)
        if self.task == "face":
            seen = robot.relative(Pose(bin_.pose.x, bin_.pose.y, 0.0))
            return self.goal.error(90.0 + math.degrees(math.atan2(seen.y, seen.x)))
        if self.task == "approach":
            return self.goal.error(outline_distance("recycle-bin", bin_.pose, (robot.x, robot.y)))
        return max(0.0, math.dist((bin_.pose.x, bin_.pose.y), GOAL_XY) - self.goal.tolerance)

    def render(self) -> np.ndarray | None:
        """The frame as an RGB array: the room, the objects' true outlines, the robot, its scan."""
        if self.render_mode != "rgb_array" or self.world is None:
            return None
        sc = self._scenario
        w, h = round(sc.width * PIXELS_PER_M), round(sc.height * PIXELS_PER_M)
        image = np.full((h, w, 3), 255, dtype=np.uint8)
        ys, xs = np.mgrid[0:h, 0:w]
        px = (xs + 0.5) / PIXELS_PER_M
        py = (h - ys - 0.5) / PIXELS_PER_M
        truth = self.world.truth()
        kinds = getattr(sc, "kinds", CATALOGUE)
        for o in truth.objects.values():
            if not o.present:
                continue
            kind = kinds.get(o.kind)
            inside = self._inside(kind, o.pose, px, py) if kind is not None else None
            if inside is None:
                inside = np.hypot(px - o.pose.x, py - o.pose.y) <= 0.2
            image[inside] = (150, 150, 150)
        rx, ry, rt = truth.robot
        image[np.hypot(px - rx, py - ry) <= 0.2] = (60, 90, 200)
        for s in np.linspace(0.0, 0.2, 12):
            self._dot(image, rx + s * math.cos(rt), ry + s * math.sin(rt), (255, 255, 255))
        scan = self.loop.frame.scan if self.loop is not None and self.loop.frame else None
        if scan is not None:
            r = np.asarray(scan.ranges, dtype=np.float64)
            bearings = scan.angle_min + scan.angle_increment * np.arange(len(r))
            ok = np.isfinite(r) & (r < scan.range_max) & (r > scan.range_min)
            for rr, b in zip(r[ok], bearings[ok], strict=True):
                self._dot(
                    image, rx + rr * math.cos(rt + b), ry + rr * math.sin(rt + b), (220, 30, 30)
                )
        image[:2], image[-2:], image[:, :2], image[:, -2:] = 0, 0, 0, 0
        return image

    @staticmethod
    def _inside(kind: Any, pose: Any, px: np.ndarray, py: np.ndarray) -> np.ndarray:
        c, s = math.cos(pose.theta), math.sin(pose.theta)
        dx, dy = px - pose.x, py - pose.y
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        inside = np.zeros(px.shape, dtype=bool)
        for polygon in kind.polygons:
            pts = np.asarray(polygon, dtype=np.float64)
            inner = np.ones(px.shape, dtype=bool)
            for a, b in zip(pts, np.roll(pts, -1, axis=0), strict=True):
                inner &= (b[0] - a[0]) * (ly - a[1]) - (b[1] - a[1]) * (lx - a[0]) >= 0.0
            inside |= inner
        for cx, cy, r in kind.circles:
            inside |= np.hypot(lx - cx, ly - cy) <= r
        return inside

    def _dot(self, image: np.ndarray, x: float, y: float, colour: tuple[int, int, int]) -> None:
        h, w = image.shape[:2]
        i, j = int(h - y * PIXELS_PER_M), int(x * PIXELS_PER_M)
        image[max(0, i - 1) : min(h, i + 2), max(0, j - 1) : min(w, j + 2)] = colour


def register() -> None:
    """Register the environments with Gymnasium (done on import; again is harmless)."""
    for task, env_id in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=OntogenyEnv, kwargs={"task": task})


register()
