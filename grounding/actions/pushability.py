"""Which objects the push action moves: its reliability per concept, over push episodes.

Beyond the paper. A *push step* is a babbling sample in which the learned push action
(loc(tau) dir[head(rho)]) applies: its context holds at z_t and u_t is its control law's command m.
Consecutive push steps on one tracker (each starting where the last ended, with loc(tau)
perceived where they join: across a tick without it, as on a re-match to another concept, whose
frame is not the old one's, the two ends are not in one frame) make one *push episode*, and the episode, not the 1 s step, is one try: a step can end before the robot reaches
the object, and a heavy object is told by stalling the robot, which shows over the whole push.

An episode *moved* the object when, by what the robot perceives over it (from its first step's
start to its last step's end, along the robot's heading at the start, h), one of two rules
(``RULES``) holds:

- ``effect`` (when loc(tau) is Eq 14's, ``steps.loc_source == "eq14"``): the push action's own
  effect q_b held over the episode: loc(tau)'s displacement is longer than epsilon and within
  epsilon' of h (the action's reliability is how often its description came true).
- ``with-robot`` (the snapshot-centre stand-in): the robot advanced (its own displacement along h,
  loc(rho), exceeds epsilon) and the object went with it (its displacement along h is at least
  ``WITH_ROBOT``, 3/4, of the robot's). A snapshot circle's centre shifts by half the robot's
  travel as the robot drives past an object beside it, which q_b would count as moved; Eq 14's
  loc does not, and there this rule only miscounts pushes that slide the object off the robot's
  front (it moves less than 3/4 as far).

Both are kept on ``PushEpisodes`` (``effect``, ``with_robot``); ``moved`` is the chosen one. A
heavy object stalls the robot: its loc stays put, unless the robot's pose estimate advances while
the wheels slip (Eq 14's loc is the pose estimate composed with the object's pose relative to
the robot, so it follows that error).

An episode is judged only where the scan saw the robot's motion (``judged``). Where the object
the robot presses against hides the far wall and the side walls run along the push, the scan
says nothing along it, and the localizer keeps odometry's motion there (its ``unobserved``
motion, summed over the episode: ``Steps.blind``). A stalled robot whose wheels slip and a robot
pushing a light box then look alike: the same scan, the same odometry. The rule is applied twice,
to what was perceived and with the unobserved motion taken back out (the robot stalled: loc(tau)
and loc(rho) both less that motion); when the two disagree the episode cannot tell, and is
left out of the counts (``unjudged``) rather than counted as moved by the wheels' word.

Grouped by the concept of each episode's tracker, moved / episodes is the action's reliability
on that concept. The grouping key is the caller's: a concept id once shape concepts exist (Eq 10),
a label told by the experimenter before (the evaluation keys it by the object's kind, from the
simulator's truth, and says so). Nothing here reads the simulator.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field

import numpy as np

from grounding.actions.action_data import DEFAULT_HOLD, EQ14, Steps
from grounding.actions.learning import ActionLearningError, in_context, uses_law
from kb.ontology import Action, Behaviour
from kb.pushability import Pushability

WITH_ROBOT = 0.75
"""An object moved with the robot when its displacement along the heading is at least this share
of the robot's own."""
RULES = ("effect", "with-robot")
"""The rules an episode's moving is judged by (module doc)."""


@dataclass(frozen=True)
class PushEpisodes:
    """The push episodes of some babbling samples, as parallel arrays (one row an episode).

    ``first`` and ``last`` are sample indices (the last step whose end is perceived);
    ``object_along`` and ``robot_along`` the displacements along the heading at the start, m.
    """

    first: np.ndarray
    last: np.ndarray
    steps: np.ndarray
    object_along: np.ndarray
    robot_along: np.ndarray
    moved: np.ndarray
    effect: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    """bool: the push's q_b held over the episode."""
    with_robot: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    """bool: the robot advanced and the object at least ``WITH_ROBOT`` as far."""
    rule: str = "with-robot"
    judged: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    """bool: the rule gives the same answer with and without the unobserved motion (module doc)."""
    unobserved_along: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """The robot's motion along the heading over the episode that only odometry gave, m."""

    def __len__(self) -> int:
        return len(self.first)


def push_episodes(
    steps: Steps,
    action: Action,
    *,
    hold: float = DEFAULT_HOLD,
    with_robot: float = WITH_ROBOT,
    rule: str | None = None,
) -> PushEpisodes:
    """Chain the push steps of ``action`` into episodes and judge each (module docstring).

    ``rule``: one of ``RULES``; None: ``effect`` when the samples' loc(tau) is Eq 14's alone,
    else ``with-robot``.

    Raises:
        ActionLearningError: the action is not a dir action (not a push), or the rule is unknown.
    """
    if rule is None:
        rule = "effect" if steps.loc_source == EQ14 else "with-robot"
    if rule not in RULES:
        raise ActionLearningError(
            f"a push is judged by one of {', '.join(RULES)}, actual: {rule!r}"
        )
    if action.description.behaviour is not Behaviour.DIR:
        raise ActionLearningError(
            f"pushability needs the push action (dir), actual: {action.description}"
        )
    tried = np.flatnonzero(in_context(steps, action.context) & uses_law(steps, action.control_law))
    order = tried[np.lexsort((steps.t0[tried], steps.tracker[tried], steps.group[tried]))]
    chains: list[list[int]] = []
    for i in order.tolist():
        if chains:
            j = chains[-1][-1]
            if (
                steps.group[i] == steps.group[j]
                and steps.tracker[i] == steps.tracker[j]
                and abs(steps.t0[i] - steps.t0[j] - hold) < 1e-6
                and np.isfinite(steps.loc1[j]).all()
                and np.isfinite(steps.loc0[i]).all()
            ):
                chains[-1].append(i)
                continue
        chains.append([i])
    first: list[int] = []
    last: list[int] = []
    count: list[int] = []
    blind_steps = steps.blind()
    blind: list[np.ndarray] = []
    for chain in chains:
        while len(chain) > 1 and not np.isfinite(steps.loc0[chain[0]]).all():
            chain.pop(0)  # loc(tau) not perceived at the start: the episode starts a step later
        while len(chain) > 1 and not np.isfinite(steps.loc1[chain[-1]]).all():
            chain.pop()  # the object not perceived at the end: the episode ends a step sooner
        if not (
            np.isfinite(steps.loc0[chain[0]]).all() and np.isfinite(steps.loc1[chain[-1]]).all()
        ):
            continue  # not perceived at the start or the end: nothing to judge
        first.append(chain[0])
        last.append(chain[-1])
        count.append(len(chain))
        blind.append(blind_steps[chain].sum(axis=0))
    a = np.array(first, dtype=np.int64)
    b = np.array(last, dtype=np.int64)
    theta = steps.pose0[a, 2]
    heading = np.column_stack((np.cos(theta), np.sin(theta)))
    obj = np.einsum("ij,ij->i", steps.loc1[b] - steps.loc0[a], heading)
    rob = np.einsum("ij,ij->i", steps.pose1[b, :2] - steps.pose0[a, :2], heading)
    along_robot = (rob > action.description.epsilon) & (obj >= with_robot * rob)
    delta = steps.loc1[b] - steps.loc0[a]
    effect = _effect(delta, heading, action)
    # the robot stalled while odometry alone said it moved: loc(rho) and Eq 14's loc(tau) both
    # less the unobserved motion
    unseen = np.array(blind, dtype=np.float64).reshape(-1, 2)
    unseen_along = np.einsum("ij,ij->i", unseen, heading)
    stalled_effect = _effect(delta - unseen, heading, action)
    rob_s, obj_s = rob - unseen_along, obj - unseen_along
    stalled_along = (rob_s > action.description.epsilon) & (obj_s >= with_robot * rob_s)
    moved = effect if rule == "effect" else along_robot
    judged = effect == stalled_effect if rule == "effect" else along_robot == stalled_along
    return PushEpisodes(
        a,
        b,
        np.array(count, dtype=np.int64),
        obj,
        rob,
        moved,
        effect,
        along_robot,
        rule,
        judged,
        unseen_along,
    )


def _effect(delta: np.ndarray, heading: np.ndarray, action: Action) -> np.ndarray:
    """bool: the push's q_b held over each displacement ``delta`` of loc(tau): longer than
    epsilon and within epsilon' of the ``heading``."""
    obj = np.einsum("ij,ij->i", delta, heading)
    norm = np.linalg.norm(delta, axis=1)
    cosine = obj / np.where(norm > 0, norm, 1.0)
    slack = action.description.epsilon_prime or 0.0
    return (norm > action.description.epsilon) & (cosine > 1.0 - slack)


def push_records(
    steps: Steps,
    action: Action,
    keys: Sequence[Hashable | None],
    *,
    source: str = "robot",
    hold: float = DEFAULT_HOLD,
) -> tuple[Pushability, ...]:
    """The push action's episodes and the moved ones per key (None keys, and episodes that
    cannot tell, ``PushEpisodes.judged``, are left out).

    Args:
        steps: the babbling samples.
        action: the learned push action (a dir description).
        keys: one key per sample: the concept id or label of its tracker (an episode takes
            its first sample's).
        source: who gave the keys (``robot``: its concepts; ``truth``: the experimenter).
        hold: seconds a babble step lasts (consecutive steps start this far apart).

    Raises:
        ActionLearningError: ``keys`` and ``steps`` differ in length, or the action is not a
            dir action.
    """
    if len(keys) != len(steps):
        raise ActionLearningError(
            f"one key per sample is needed, actual lengths: {len(keys)} keys, {len(steps)} samples"
        )
    episodes = push_episodes(steps, action, hold=hold)
    counts: dict[Hashable, list[int]] = {}
    for i, moved, judged in zip(
        episodes.first.tolist(), episodes.moved.tolist(), episodes.judged.tolist(), strict=True
    ):
        key = keys[i]
        if key is None or not judged:
            continue
        c = counts.setdefault(key, [0, 0])
        c[0] += 1
        c[1] += int(moved)
    return tuple(
        Pushability(key if isinstance(key, (int, str)) else str(key), n, m, source)  # type: ignore[arg-type]
        for key, (n, m) in sorted(counts.items(), key=lambda item: str(item[0]))
    )
