"""A simulated replica of a wheelchair's ROS bag: a building loop of corridors, an off-centre laser, walking people.

The real recording that asked for it: a robotic wheelchair drives a loop of corridors at about
1 m/s among walking people; its laser sits 0.85 m ahead of the base, 0.24 m to the left, turned
42 degrees, 768 beams over 270 degrees at 7.5 Hz, 11 m; beyond range it reads +inf, some readings
are NaN, and the beams at one edge that see the chair's own frame read exactly 0.

``corridor_loop`` builds the frames of such a run, noise and all, with the truth beside them:
the base drives the centre line of a rectangular loop of corridors (``LoopConfig``: their
length, width, door recesses along the walls), rounding each corner on an arc, at ``speed``;
people walk the corridors' centre lines both ways; the wheels' odometry drifts (a seeded share of
each step's travel and turn); the laser is cast at the base's pose composed with ``mount``
(``sim.lidar.cast_rays``). Each frame's odometry is the base's: a bag writer puts the mount
into ``tf_static`` (``base_link`` to the laser's frame), as a real robot's bag has it. No
physics: the people pass through each other and never block the robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.errors import ScenarioError
from sim.lidar import cast_rays
from sim.sensors import LaserScan, Odometry, Pose, SensorFrame

__all__ = ["LoopConfig", "ReplicaRun", "corridor_loop"]


@dataclass(frozen=True)
class LoopConfig:
    """The replica's building, robot, laser and people.

    Args:
        length: m; the loop's outer rectangle (x).
        depth: m; its outer rectangle (y).
        width: m; the corridors' width (the inner block is the rectangle ``width`` in).
        door_every: m; a door recess (``door_width`` wide, 0.3 m deep) into the outer wall
            every this far along it (0: none): what a scan matcher holds on to along a corridor.
        door_width: m.
        speed: m/s, the base's.
        corner_radius: m; the corners' arcs.
        rate: Hz, the laser's.
        mount: the laser on the base (x ahead, y left, m; turned, rad).
        n_beams: the laser's beams, evenly over ``fov``.
        fov: rad.
        range_max: m; beyond, a reading is +inf.
        range_min: m.
        noise: m, the Gaussian noise of each hit.
        nan_share: the share of readings that are NaN (a random beam each time).
        self_beams: the beams at the scan's first edge that see the robot's own frame (read 0).
        people: how many walk (half each way, spread along the loop).
        people_speed: m/s.
        lane: m; each person walks this far to the right of the centre line (the robot
            drives on it).
        person_radius: m; each is a circle.
        odom_drift: the odometry's noise per step, a share of the step's travel and turn.
    """

    length: float = 24.0
    depth: float = 16.0
    width: float = 2.2
    door_every: float = 4.0
    door_width: float = 1.0
    speed: float = 1.0
    corner_radius: float = 0.6
    rate: float = 7.5
    mount: Pose = Pose(0.85, 0.24, math.radians(42.0))
    n_beams: int = 768
    fov: float = math.radians(270.0)
    range_max: float = 11.0
    range_min: float = 0.05
    noise: float = 0.01
    nan_share: float = 0.02
    self_beams: int = 36
    people: int = 4
    people_speed: float = 1.2
    lane: float = 0.6
    person_radius: float = 0.2
    odom_drift: float = 0.02

    def __post_init__(self) -> None:
        if not (self.width > 0 and self.length > 2 * self.width and self.depth > 2 * self.width):
            raise ScenarioError(
                "a loop needs width > 0 and length, depth > 2 * width, actual values: "
                f"{self.length}, {self.depth}, {self.width}"
            )
        if not (0 < self.corner_radius < self.width / 2 + 1e-9 or self.corner_radius == 0):
            raise ScenarioError(
                f"corner_radius must lie in (0, width / 2), actual value: {self.corner_radius}"
            )
        if not (self.speed > 0 and self.rate > 0 and self.n_beams >= 2):
            raise ScenarioError(
                "speed and rate must be positive and n_beams >= 2, actual values: "
                f"{self.speed}, {self.rate}, {self.n_beams}"
            )

    @property
    def loop_length(self) -> float:
        """The centre line's length, m (the straights and the corners' arcs)."""
        a, b = self._straights()
        return 2 * (a + b) + 2 * math.pi * self.corner_radius

    def _straights(self) -> tuple[float, float]:
        h = self.width / 2
        r = self.corner_radius
        return self.length - 2 * h - 2 * r, self.depth - 2 * h - 2 * r


@dataclass(frozen=True)
class ReplicaRun:
    """The replica's frames (the base's odometry, the laser's scans) and the truth beside them.

    Attributes:
        frames: one per scan, from t = 0.
        base: float64 (n, 3), the base's true pose at each frame (world frame).
        laser: float64 (n, 3), the laser's true pose (the base's composed with the mount).
        people: float64 (n, k, 2), the people's true centres.
        config: what built it.
    """

    frames: tuple[SensorFrame, ...]
    base: np.ndarray
    laser: np.ndarray
    people: np.ndarray
    config: LoopConfig


def _centre_line(c: LoopConfig, s: float) -> tuple[float, float, float]:
    """The pose at arc length ``s`` along the loop's centre line, counter-clockwise from the
    middle of its south straight's start (x, y, heading)."""
    h = c.width / 2
    r = c.corner_radius
    a, b = c._straights()
    s = s % c.loop_length
    x0, y0 = h + r, h  # the south straight starts here, heading east
    legs = (
        (a, 0.0),  # east along the south corridor
        (b, math.pi / 2),  # north along the east one
        (a, math.pi),
        (b, 3 * math.pi / 2),
    )
    x, y = x0, y0
    for straight, heading in legs:
        ux, uy = math.cos(heading), math.sin(heading)
        if s <= straight:
            return x + s * ux, y + s * uy, heading
        x, y = x + straight * ux, y + straight * uy
        s -= straight
        # a quarter arc to the left about the centre a radius to the left of the straight's end
        cx, cy = x - r * uy, y + r * ux
        arc = 0.5 * math.pi * r
        if s <= arc:
            phi = heading + (s / r if r > 0 else 0.0)
            return cx + r * math.sin(phi), cy - r * math.cos(phi), heading + s / max(r, 1e-12)
        x, y = cx + r * ux, cy + r * uy
        s -= arc
    return x, y, 0.0


def _walls(c: LoopConfig) -> np.ndarray:
    """The building's walls as segments (x1, y1, x2, y2): the outer wall with door recesses on
    its long sides, and the inner block."""
    w, d, k = c.length, c.depth, c.width
    segs: list[tuple[float, float, float, float]] = []

    def wall_with_doors(x1: float, x2: float, y: float, outward: float) -> None:
        if c.door_every <= 0:
            segs.append((x1, y, x2, y))
            return
        x = x1
        at = x1 + c.door_every
        while at + c.door_width < x2 - 0.5:
            segs.append((x, y, at, y))
            y2 = y + 0.3 * outward
            segs.extend([(at, y, at, y2), (at, y2, at + c.door_width, y2)])
            segs.append((at + c.door_width, y2, at + c.door_width, y))
            x = at + c.door_width
            at = x + c.door_every
        segs.append((x, y, x2, y))

    wall_with_doors(0.0, w, 0.0, -1.0)
    wall_with_doors(0.0, w, d, 1.0)
    segs += [(0.0, 0.0, 0.0, d), (w, 0.0, w, d)]
    segs += [(k, k, w - k, k), (w - k, k, w - k, d - k), (w - k, d - k, k, d - k), (k, d - k, k, k)]
    return np.array(segs, dtype=np.float64)


def corridor_loop(
    seconds: float, config: LoopConfig | None = None, seed: int = 0, start: float = 0.0
) -> ReplicaRun:
    """``seconds`` of the replica's run: one frame per scan at ``config.rate``, the base
    starting ``start`` m along the loop's centre line (0: the south corridor's west end).

    Raises:
        ScenarioError: ``seconds`` not positive.
    """
    c = config if config is not None else LoopConfig()
    if not (math.isfinite(seconds) and seconds > 0):
        raise ScenarioError(f"seconds must be positive, actual value: {seconds}")
    rng = np.random.default_rng(seed)
    walls = _walls(c)
    n = int(seconds * c.rate) + 1
    dt = 1.0 / c.rate
    bearings = -c.fov / 2 + np.arange(c.n_beams) * (c.fov / (c.n_beams - 1))
    starts = np.linspace(0.0, c.loop_length, c.people, endpoint=False) + 0.37 * c.loop_length
    ways = np.where(np.arange(c.people) % 2 == 0, 1.0, -1.0)
    base = np.zeros((n, 3))
    laser = np.zeros((n, 3))
    people = np.zeros((n, c.people, 2))
    frames = []
    odo = None
    last = None
    for k in range(n):
        t = k * dt
        x, y, th = _centre_line(c, start + c.speed * t)
        th = math.remainder(th, 2 * math.pi)
        pose = Pose(x, y, th)
        lp = pose.compose(c.mount)
        base[k] = (x, y, th)
        laser[k] = (lp.x, lp.y, lp.theta)
        circles = np.zeros((c.people, 3))
        for q in range(c.people):
            px, py, heading = _centre_line(c, starts[q] + ways[q] * c.people_speed * t)
            side = -c.lane * ways[q]  # each keeps to the right of its way
            px, py = px - side * math.sin(heading), py + side * math.cos(heading)
            people[k, q] = (px, py)
            circles[q] = (px, py, c.person_radius)
        ranges, hit = cast_rays(lp.x, lp.y, lp.theta, bearings, walls, circles, c.range_max)
        ranges = ranges + c.noise * rng.standard_normal(c.n_beams)
        ranges[(hit < 0) | (ranges >= c.range_max)] = np.inf
        ranges[rng.random(c.n_beams) < c.nan_share] = np.nan
        ranges[: c.self_beams] = 0.0
        # the wheels: the true step in the base's frame, drifted by a seeded share
        if last is None:
            odo = pose
        else:
            step = last.inverse().compose(pose)
            travel = math.hypot(step.x, step.y)
            turn = step.theta
            noisy = Pose(
                step.x * (1 + c.odom_drift * rng.standard_normal()),
                step.y + c.odom_drift * travel * rng.standard_normal(),
                turn + c.odom_drift * (abs(turn) + 0.1 * travel) * rng.standard_normal(),
            )
            odo = odo.compose(noisy)
        last = pose
        scan = LaserScan(
            t,
            ranges.astype(np.float32),
            angle_min=float(bearings[0]),
            angle_increment=float(bearings[1] - bearings[0]),
            range_min=c.range_min,
            range_max=c.range_max,
        )
        frames.append(SensorFrame(t, scan, Odometry(t, odo.x, odo.y, odo.theta)))
    return ReplicaRun(tuple(frames), base, laser, people, c)
