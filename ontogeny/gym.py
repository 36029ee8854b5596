"""Gymnasium environments of the world: the robot's own senses in, motor commands out.

Importing this module registers ``Ontogeny/Babble-v0`` (the recycle-bin room, no task: reward 0)
and one environment per Table 1 task, ``Ontogeny/Face-v0``, ``Ontogeny/Approach-v0`` and
``Ontogeny/Push-v0`` (the push room from Figure 7's start, the bin at a heading drawn from the
reset's seed, as ``ontogeny eval tasks`` sets each trial up).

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

import math
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from grounding.actions.control_law import percept_of
from grounding.loop import ClosedLoop, Hold
from grounding.objects.percepts import Percepts
from grounding.pipeline import Perception
from kb.ontology import PerceptGoal
from sim.objects import CATALOGUE
from sim.scenario import Scenario, load_scenario
from sim.sensors import STOP, TICK, MotorCommand
from sim.world import World

TASKS = ("face", "approach", "push")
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
PIXELS_PER_M = 50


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
            raise ValueError(f"task must be one of {sorted(ENV_IDS)}, actual value: {task!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(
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

        return scenario_for(self.task, 0, seed)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """A fresh world and a fresh mind; the task's object appears at t = 3 s and the episode
        starts a second later, as ``ontogeny goal`` gives its goal. The seed draws the world's
        noise and (for the tasks) the bin's heading."""
        super().reset(seed=seed)
        from ontogeny.planning import settle_time

        world_seed = int(self.np_random.integers(2**31 - 1))
        if self.task != "babble":
            self._scenario = self._task_scenario(world_seed)
        self.world = World(self._scenario, seed=world_seed)
        self.loop = ClosedLoop(self.world, Perception(self._scenario.robot), self.world.frame)
        start = settle_time(self._scenario) if self.task != "babble" else 0.0
        self.percepts = next(self.loop.run(Hold(STOP), 1)).percepts
        while self.percepts.t < start - 1e-9:
            self.percepts = next(self.loop.run(Hold(STOP), 1)).percepts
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
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(2), ACTION_LOW, ACTION_HIGH)
        command = MotorCommand(float(a[0]), float(a[1]))
        self.percepts = next(self.loop.run(Hold(command), 1)).percepts
        self._bind()
        self.steps += 1
        reward, terminated = 0.0, False
        if self.goal is not None:
            error = self.own_error()
            if error is None:
                reward = -1.0
            else:
                reward = -min(1.0, error / ERROR_SCALE[self.task])
                terminated = self.done()
        truncated = not terminated and self.steps >= self.max_steps
        return self._observation(), float(reward), terminated, truncated, self._info()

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

    def _row(self, tracker: int | None) -> np.ndarray:
        row = np.zeros(ROW, dtype=np.float32)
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
        from planner.backchain import aim_of

        value = self.own_value()
        return self.goal is not None and aim_of(self.goal).done(self.goal, value)

    def _observation(self) -> dict[str, np.ndarray]:
        assert self.loop is not None and self.loop.frame is not None and self.percepts is not None
        frame = self.loop.frame
        scan = np.asarray(frame.scan.ranges, dtype=np.float32)
        scan = np.clip(
            np.nan_to_num(scan, nan=self._range_max, posinf=self._range_max, neginf=0.0),
            0.0,
            self._range_max,
        ).astype(np.float32)
        o = frame.odometry
        pose = self.percepts.pose
        tracked = np.zeros((MAX_TRACKED, ROW), dtype=np.float32)
        for i, (_, t) in enumerate(self._in_view()[:MAX_TRACKED]):
            tracked[i] = self._row(t)
        return {
            "scan": scan,
            "odometry": np.array([o.x, o.y, o.theta], dtype=np.float32),
            "pose": np.array([pose[0], pose[1], pose[2]], dtype=np.float32),
            "tracked": tracked,
            "object": self._row(self.tracker),
        }

    # --- evaluation only --------------------------------------------------------------------

    def _info(self) -> dict[str, Any]:
        """The simulator's truth (evaluation only) and the robot's own account beside it."""
        assert self.world is not None and self.percepts is not None
        truth = self.world.truth()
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
            info["own_error"] = self.own_error()
            info["truth_error"] = self.truth_error()
        return info

    def truth_error(self) -> float | None:
        """The goal's error against the simulator's truth (Table 1's measures; evaluation only)."""
        from ontogeny.experiments.tasks import GOAL_XY, outline_distance
        from sim.sensors import Pose

        assert self.world is not None and self.goal is not None
        truth = self.world.truth()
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
