"""Babbling's training data: per-tick records cut into babble steps, with z_t, u_t and delta (Eq 16).

A babble step holds one motor command for ``hold`` seconds (1 s: 10 ticks). The tick record holds,
per tick, the command in force while the tick's frame was sensed (``SensorFrame.command``: the
command applied over the tick that ended there), the robot's pose estimate (loc(rho), head(rho))
and, per tracker seen, its angle, dist and loc(tau). A step runs from tick ``a`` to tick
``a + hold``: every tick of it holds the same command, and it starts where the command started (or
``hold`` ticks after the last step of the same command began), as the babbler draws a command at
each multiple of ``hold``. Steps shorter than ``hold`` (the end of a run) are left out.

Each (step, tracker seen at its start) pair is one sample: z_t its percepts at the step's start,
z_{t+1} at its end (NaN where the tracker is not perceived there: the percept is "not perceived",
bottom, of Eq 15), u_t the command, delta = z_{t+1} - z_t.

loc(tau) is the object's pose from shape matching (Eq 14: the tracker's own ``loc`` percept, which
perception gives a tracker matched to a concept) where there is one, else the centre of the
tracker's snapshot circle (``LOC_SOURCE``); the records say which (``loc_source``: ``EQ14``,
``LOC_SOURCE``, or both joined by ``+`` when some observations had a pose and some not). Each
observation says which it had (``TickLog.obs_eq14``); a step whose start and end had different
sources has no loc(tau) at its end (NaN), as a delta across the two would be the offset between
the object's frame and its visible part's centre, not the object's motion.

The records come from the live loop (``TickLog.add`` per tick) or from a stored run in the knowledge
base (``tick_log_from_kb``: the run's percept series, snapshot centres and the frames' commands).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, fields

import numpy as np

from grounding.objects.percepts import DEFAULT_HOLD  # noqa: F401  (re-exported)
from kb.errors import OntogenyError
from sim.sensors import TICK

LOC_SOURCE = "snapshot-centre"
"""What stands in for loc(tau) without Eq 14: the centre of the tracker's snapshot circle."""
EQ14 = "eq14"
"""loc(tau) from shape matching: the tracker's loc percept (``grounding.shapes.object_pose``)."""


def loc_source_of(eq14: int, centres: int) -> str:
    """What loc(tau) was, given how many observations had an Eq 14 pose and how many did not.

    >>> loc_source_of(0, 5), loc_source_of(5, 0), loc_source_of(2, 3)
    ('snapshot-centre', 'eq14', 'eq14+snapshot-centre')
    """
    if eq14 and centres:
        return f"{EQ14}+{LOC_SOURCE}"
    return EQ14 if eq14 else LOC_SOURCE


def _joined(sources: Iterable[str]) -> str:
    parts = {part for source in sources for part in source.split("+")}
    return loc_source_of(int(EQ14 in parts), int(LOC_SOURCE in parts or not parts))


class ActionDataError(OntogenyError, ValueError):
    """Raised when a run cannot give babbling steps: no commands, no ticks, no trackers."""


@dataclass(frozen=True)
class TickLog:
    """The per-tick record of one run (arrays, so it pickles and concatenates cheaply).

    Args:
        t: float64 (K,), tick times, s.
        drive: float64 (K,), the command in force over the tick that ended at ``t[k]`` (m/s);
            ``drive[0]`` is unused.
        turn: float64 (K,), rad/s, likewise.
        pose: float64 (K, 3), the robot's pose estimate (x, y, theta).
        obs_tick: int64 (N,), the tick index of each tracker observation.
        obs_tracker: int64 (N,), the tracker id.
        obs_angle: float64 (N,), angle, beam-index degrees.
        obs_dist: float64 (N,), dist, m.
        obs_loc: float64 (N, 2), loc(tau) (Eq 14's, else ``LOC_SOURCE``), m.
        loc_source: what loc(tau) is.
        obs_eq14: bool (N,), whether each observation's loc(tau) is Eq 14's (empty: none is).
        unobserved: float64 (K, 2), the part of each tick's pose motion that only odometry
            gave (``grounding.pipeline.Percepts.unobserved``; empty: none, as for a stored run,
            whose knowledge base does not hold it).
    """

    t: np.ndarray
    drive: np.ndarray
    turn: np.ndarray
    pose: np.ndarray
    obs_tick: np.ndarray
    obs_tracker: np.ndarray
    obs_angle: np.ndarray
    obs_dist: np.ndarray
    obs_loc: np.ndarray
    loc_source: str = LOC_SOURCE
    obs_eq14: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    unobserved: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))

    def __len__(self) -> int:
        return len(self.t)

    def blind(self) -> np.ndarray:
        """float64 (K, 2): each tick's pose motion that only odometry gave (zeros: none known)."""
        if len(self.unobserved) == len(self.t):
            return np.asarray(self.unobserved, dtype=np.float64).reshape(-1, 2)
        return np.zeros((len(self.t), 2))

    def eq14(self) -> np.ndarray:
        """bool (N,): whether each observation's loc(tau) is Eq 14's."""
        if len(self.obs_eq14) == len(self.obs_tick):
            return np.asarray(self.obs_eq14, dtype=bool)
        return np.zeros(len(self.obs_tick), dtype=bool)


class TickRecorder:
    """Builds a ``TickLog`` tick by tick from the live loop.

    Args:
        centre_fallback: where a tracker has no Eq 14 pose this tick, loc(tau) is its snapshot
            circle's centre (True) or not perceived, NaN (False: loc(tau) from Eq 14 alone; the
            centre of a view cut by the scan's edge, or of an object beside the robot, moves
            with the robot).

    >>> recorder = TickRecorder()
    >>> len(recorder.log())
    0
    """

    def __init__(self, centre_fallback: bool = True) -> None:
        self.centre_fallback = centre_fallback
        self._t: list[float] = []
        self._u: list[tuple[float, float]] = []
        self._pose: list[tuple[float, float, float]] = []
        self._blind: list[tuple[float, float]] = []
        self._obs: list[tuple[int, int, float, float, float, float, float]] = []
        self._eq14 = 0

    def add(self, t: float, command: object, percepts: object) -> None:
        """Record one tick.

        Args:
            t: the frame's time, s.
            command: the ``MotorCommand`` in force while the frame was sensed.
            percepts: what perception made of the frame (``grounding.pipeline.Percepts``).
        """
        k = len(self._t)
        self._t.append(float(t))
        self._u.append((float(command.drive), float(command.turn)))  # type: ignore[attr-defined]
        pose = percepts.pose  # type: ignore[attr-defined]
        self._pose.append((float(pose[0]), float(pose[1]), float(pose[2])))
        blind = getattr(percepts, "unobserved", (0.0, 0.0))
        self._blind.append((float(blind[0]), float(blind[1])))
        centres = {
            s.tracker: s.center
            for s in percepts.snapshots  # type: ignore[attr-defined]
            if s.tracker is not None
        }
        angle: dict[int, float] = {}
        dist: dict[int, float] = {}
        posed: dict[int, tuple[float, float]] = {}
        for p in percepts.percepts:  # type: ignore[attr-defined]
            if p.subject is None:
                continue
            if p.name == "angle":
                angle[p.subject] = p.value
            elif p.name == "dist":
                dist[p.subject] = p.value
            elif p.name == "loc":  # Eq 14: the tracker is matched to a concept
                posed[p.subject] = p.value
        for tracker, a in angle.items():
            centre = posed.get(tracker, centres.get(tracker))
            if centre is None or tracker not in dist:
                continue
            if tracker not in posed and not self.centre_fallback:
                centre = (np.nan, np.nan)
            self._eq14 += tracker in posed
            self._obs.append(
                (k, tracker, a, dist[tracker], centre[0], centre[1], float(tracker in posed))
            )

    def log(self) -> TickLog:
        """The record so far."""
        obs = np.array(self._obs, dtype=np.float64).reshape(-1, 7)
        u = np.array(self._u, dtype=np.float64).reshape(-1, 2)
        return TickLog(
            t=np.array(self._t, dtype=np.float64),
            drive=np.ascontiguousarray(u[:, 0]),
            turn=np.ascontiguousarray(u[:, 1]),
            pose=np.array(self._pose, dtype=np.float64).reshape(-1, 3),
            obs_tick=obs[:, 0].astype(np.int64),
            obs_tracker=obs[:, 1].astype(np.int64),
            obs_angle=np.ascontiguousarray(obs[:, 2]),
            obs_dist=np.ascontiguousarray(obs[:, 3]),
            obs_loc=np.ascontiguousarray(obs[:, 4:6]),
            loc_source=loc_source_of(self._eq14, len(obs) - self._eq14)
            if self.centre_fallback
            else EQ14,
            obs_eq14=obs[:, 6] > 0.5,
            unobserved=np.array(self._blind, dtype=np.float64).reshape(-1, 2),
        )


def tick_log_from_kb(kb: object, run_id: int) -> TickLog:
    """The tick record of a stored run: its frames' commands, rho's loc and head, each tracker's
    angle and dist, and for loc(tau) its own loc percepts (Eq 14) where stored, else its
    snapshots' centres.

    Args:
        kb: a ``kb.store.KnowledgeBase``.
        run_id: the run.

    Raises:
        ActionDataError: the run has no frames (no motor commands were recorded), or no pose.
    """
    frames = kb.frames(run_id)  # type: ignore[attr-defined]
    if not frames:
        raise ActionDataError(
            f"run {run_id} has no frames: action learning needs the motor command of every tick "
            f"(record the run with its frames)"
        )
    t = np.array([f.t for f in frames], dtype=np.float64)
    drive = np.array([f.drive for f in frames], dtype=np.float64)
    turn = np.array([f.turn for f in frames], dtype=np.float64)
    pose = np.array([f.estimate for f in frames], dtype=np.float64).reshape(-1, 3)
    loc = kb.percept_series(run_id, None, "loc")  # type: ignore[attr-defined]
    head = kb.percept_series(run_id, None, "head")  # type: ignore[attr-defined]
    if len(loc) and len(head):
        k = _ticks_of(t, loc.t)
        ok = k >= 0
        pose[k[ok], 0:2] = loc.values[ok]
        k = _ticks_of(t, head.t)
        ok = k >= 0
        pose[k[ok], 2] = head.values[ok]
    parts: list[np.ndarray] = []
    eq14 = 0
    for tracker in kb.trackers(run_id):  # type: ignore[attr-defined]
        angle = kb.percept_series(run_id, tracker.id, "angle")  # type: ignore[attr-defined]
        dist = kb.percept_series(run_id, tracker.id, "dist")  # type: ignore[attr-defined]
        snaps = kb.snapshots(run_id, tracker.id)  # type: ignore[attr-defined]
        if not len(angle) or not snaps:
            continue
        by_t = {round(s.t, 6): s.center for s in snaps}
        posed = kb.percept_series(run_id, tracker.id, "loc")  # type: ignore[attr-defined]
        eq14_at: dict[float, list[float]] = {}
        if len(posed):
            eq14_at = dict(zip(np.round(posed.t, 6).tolist(), posed.values.tolist(), strict=True))
            eq14 += sum(t_ in by_t for t_ in eq14_at)
            by_t.update(eq14_at)
        d_by_t = dict(zip(np.round(dist.t, 6).tolist(), dist.values.tolist(), strict=True))
        ticks = _ticks_of(t, angle.t)
        for k, ti, a in zip(
            ticks.tolist(), np.round(angle.t, 6).tolist(), angle.values.tolist(), strict=True
        ):
            centre = by_t.get(ti)
            if k < 0 or centre is None or ti not in d_by_t:
                continue
            parts.append(
                np.array([k, tracker.id, a, d_by_t[ti], centre[0], centre[1], ti in eq14_at])
            )
    obs = np.array(parts, dtype=np.float64).reshape(-1, 7)
    order = np.lexsort((obs[:, 1], obs[:, 0]))
    obs = obs[order]
    return TickLog(
        t=t,
        drive=drive,
        turn=turn,
        pose=pose,
        obs_tick=obs[:, 0].astype(np.int64),
        obs_tracker=obs[:, 1].astype(np.int64),
        obs_angle=np.ascontiguousarray(obs[:, 2]),
        obs_dist=np.ascontiguousarray(obs[:, 3]),
        obs_loc=np.ascontiguousarray(obs[:, 4:6]),
        loc_source=loc_source_of(eq14, max(len(obs) - eq14, 0)),
        obs_eq14=obs[:, 6] > 0.5,
    )


def _ticks_of(t: np.ndarray, times: np.ndarray) -> np.ndarray:
    """The index in ``t`` of each of ``times`` (-1 where no tick is within a millisecond)."""
    k = np.clip(np.searchsorted(t, times - 1e-3), 0, max(len(t) - 1, 0))
    ok = np.abs(t[k] - times) <= 1e-3 if len(t) else np.zeros(len(times), dtype=bool)
    return np.where(ok, k, -1)


@dataclass(frozen=True)
class Steps:
    """Babble-step samples (one per step and tracker seen at its start), as parallel arrays.

    ``*0`` is z_t (the step's start), ``*1`` z_{t+1} (its end, NaN when not perceived). ``pose``
    rows are the robot's estimate (x, y, theta): loc(rho) and head(rho). ``group`` tells runs
    (trials) apart; ``tracker`` is the tracker id within its run.
    """

    group: np.ndarray
    tracker: np.ndarray
    t0: np.ndarray
    drive: np.ndarray
    turn: np.ndarray
    angle0: np.ndarray
    angle1: np.ndarray
    dist0: np.ndarray
    dist1: np.ndarray
    loc0: np.ndarray
    loc1: np.ndarray
    pose0: np.ndarray
    pose1: np.ndarray
    steps: int = 0
    """How many babble steps (with or without a tracker) the samples came from."""
    loc_source: str = LOC_SOURCE
    """What the samples' loc(tau) at z_t is (``loc_source_of`` over the samples)."""
    loc_eq14: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    """bool (n,): whether each sample's loc(tau) is Eq 14's (empty: none is)."""
    unobserved: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    """float64 (n, 2): the part of the robot's motion over each sample's step that only
    odometry gave (``TickLog.unobserved`` summed over the step's ticks; empty: none known)."""

    def __len__(self) -> int:
        return len(self.t0)

    def blind(self) -> np.ndarray:
        """float64 (n, 2): each sample's step motion that only odometry gave (zeros: none known)."""
        if len(self.unobserved) == len(self):
            return np.asarray(self.unobserved, dtype=np.float64).reshape(-1, 2)
        return np.zeros((len(self), 2))

    def eq14(self) -> np.ndarray:
        """bool (n,): whether each sample's loc(tau) is Eq 14's."""
        if len(self.loc_eq14) == len(self):
            return np.asarray(self.loc_eq14, dtype=bool)
        return np.zeros(len(self), dtype=bool)

    @property
    def u(self) -> np.ndarray:
        """u_t as (n, 2): drive, turn."""
        return np.column_stack((self.drive, self.turn))

    def z0(self, name: str) -> np.ndarray:
        """The scalar percept ``name`` (angle, dist, or head for head(rho)) at the steps' starts."""
        return self.pose0[:, 2] if name == "head" else getattr(self, f"{name}0")

    def z1(self, name: str) -> np.ndarray:
        """The scalar percept ``name`` at the steps' ends (NaN: not perceived)."""
        return self.pose1[:, 2] if name == "head" else getattr(self, f"{name}1")

    def delta(self, name: str) -> np.ndarray:
        """delta (Eq 16) of ``name``: (n,) for angle and dist, (n, 2) for loc (of tau)."""
        return getattr(self, f"{name}1") - getattr(self, f"{name}0")

    def take(self, mask: np.ndarray) -> Steps:
        """The samples where ``mask`` holds."""
        arrays = {
            f.name: getattr(self, f.name)[mask]
            for f in fields(self)
            if f.name not in ("steps", "loc_source", "loc_eq14", "unobserved")
        }
        return Steps(
            **arrays,
            steps=self.steps,
            loc_source=self.loc_source,
            loc_eq14=self.eq14()[mask],
            unobserved=self.blind()[mask],
        )

    @staticmethod
    def concat(parts: Sequence[Steps]) -> Steps:
        """The samples of several runs together (their ``group`` ids kept as given)."""
        if not parts:
            return steps_from_log(_EMPTY_LOG)
        arrays = {
            f.name: np.concatenate([getattr(p, f.name) for p in parts])
            for f in fields(Steps)
            if f.name not in ("steps", "loc_source", "loc_eq14", "unobserved")
        }
        return Steps(
            **arrays,
            steps=sum(p.steps for p in parts),
            loc_source=_joined(p.loc_source for p in parts),
            loc_eq14=np.concatenate([p.eq14() for p in parts]),
            unobserved=np.concatenate([p.blind() for p in parts]).reshape(-1, 2),
        )


def step_bounds(log: TickLog, hold: float = DEFAULT_HOLD) -> list[tuple[int, int]]:
    """The babble steps of a record as (start tick, end tick) pairs, each ``hold`` long.

    >>> log = TickRecorder().log()
    >>> step_bounds(log)
    []
    """
    h = max(1, round(hold / TICK))
    n = len(log)
    bounds: list[tuple[int, int]] = []
    if n < h + 1:
        return bounds
    u = np.column_stack((log.drive, log.turn))
    k = 1
    while k < n:
        start = k
        while k + 1 < n and np.array_equal(u[k + 1], u[start]) and k + 1 - start < h:
            k += 1
        # Ticks start..k hold one command: the step runs from tick start - 1 to tick k.
        if k - start + 1 == h:
            bounds.append((start - 1, k))
        k += 1
    return bounds


def steps_from_log(log: TickLog, hold: float = DEFAULT_HOLD, group: int = 0) -> Steps:
    """Cut a tick record into babble steps and pair each with the trackers seen at its start."""
    bounds = step_bounds(log, hold)
    seen: dict[tuple[int, int], int] = {
        (k, tr): i
        for i, (k, tr) in enumerate(
            zip(log.obs_tick.tolist(), log.obs_tracker.tolist(), strict=True)
        )
    }
    at_tick: dict[int, list[int]] = {}
    for i, k in enumerate(log.obs_tick.tolist()):
        at_tick.setdefault(k, []).append(i)
    rows0: list[int] = []
    rows1: list[int] = []
    step_of: list[int] = []
    for j, (a, b) in enumerate(bounds):
        for i in at_tick.get(a, ()):
            rows0.append(i)
            rows1.append(seen.get((b, int(log.obs_tracker[i])), -1))
            step_of.append(j)
    i0 = np.array(rows0, dtype=np.int64)
    i1 = np.array(rows1, dtype=np.int64)
    ab = np.array(bounds, dtype=np.int64).reshape(-1, 2)[np.array(step_of, dtype=np.int64)]
    a, b = ab[:, 0], ab[:, 1]
    ok = i1 >= 0
    safe = np.where(ok, i1, 0)
    eq14 = log.eq14()
    # loc(tau) at the end only from the same source as at the start (module docstring)
    same_source = ok & (eq14[safe] == eq14[i0]) if len(eq14) else ok
    # the odometry-only motion over each step: the ticks a + 1 .. b
    blind = np.vstack((np.zeros((1, 2)), np.cumsum(log.blind(), axis=0)))

    def end(values: np.ndarray, where: np.ndarray = ok) -> np.ndarray:
        if values.ndim == 1:
            return np.where(where, values[safe] if len(values) else np.nan, np.nan)
        out = values[safe] if len(values) else np.zeros((len(safe), values.shape[1]))
        return np.where(where[:, None], out, np.nan)

    return Steps(
        group=np.full(len(i0), group, dtype=np.int64),
        tracker=log.obs_tracker[i0],
        t0=log.t[a],
        drive=log.drive[b],
        turn=log.turn[b],
        angle0=log.obs_angle[i0],
        angle1=end(log.obs_angle),
        dist0=log.obs_dist[i0],
        dist1=end(log.obs_dist),
        loc0=log.obs_loc[i0].reshape(-1, 2),
        loc1=end(log.obs_loc, same_source).reshape(-1, 2),
        pose0=log.pose[a].reshape(-1, 3),
        pose1=log.pose[b].reshape(-1, 3),
        steps=len(bounds),
        loc_source=_sample_source(log, eq14, i0),
        loc_eq14=eq14[i0] if len(eq14) else np.zeros(0, dtype=bool),
        unobserved=(blind[b + 1] - blind[a + 1]).reshape(-1, 2),
    )


def _sample_source(log: TickLog, eq14: np.ndarray, rows: np.ndarray) -> str:
    """What the samples' loc(tau) at z_t is: the log's when none has a loc at all."""
    posed = int(eq14[rows].sum()) if len(eq14) else 0
    centres = int((~eq14[rows] & np.isfinite(log.obs_loc[rows, 0])).sum()) if len(eq14) else 0
    return loc_source_of(posed, centres) if posed or centres else log.loc_source


def steps_from_logs(logs: Iterable[TickLog], hold: float = DEFAULT_HOLD) -> Steps:
    """The samples of several runs, each its own group (0, 1, ...)."""
    return Steps.concat([steps_from_log(log, hold, group) for group, log in enumerate(logs)])


_EMPTY_LOG = TickRecorder().log()
