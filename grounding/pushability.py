"""Which objects the push action moves: its reliability per concept, from the babbling samples.

Beyond the paper. A *push* is a sample in which the learned push action (loc(tau) dir[head(rho)])
applies: its context holds at z_t and u_t is its control law's command m. It *moved* the object
when q_b held over the step. Grouped by the concept of each sample's tracker, moved / pushes is
the action's reliability on that concept: near 1 for a bin, near 0 for a crate the robot only
stalls against. The grouping key is the caller's: a concept id once shape concepts exist (Eq 10),
a label told by the experimenter before (the evaluation keys it by the object's kind, from the
simulator's truth, and says so).
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence

import numpy as np

from grounding.action_data import Steps
from grounding.actions import in_context, label, uses_law
from kb.ontology import Action, Behaviour
from kb.pushability import Pushability


def push_records(
    steps: Steps,
    action: Action,
    keys: Sequence[Hashable | None],
    *,
    source: str = "robot",
) -> tuple[Pushability, ...]:
    """The push action's tries and successes per key (None keys are left out).

    Args:
        steps: the babbling samples.
        action: the learned push action (a dir description).
        keys: one key per sample: the concept id or label of its tracker.
        source: who gave the keys (``robot``: its concepts; ``truth``: the experimenter).

    Raises:
        ValueError: ``keys`` and ``steps`` differ in length, or the action is not a dir action.
    """
    if len(keys) != len(steps):
        raise ValueError(
            f"one key per sample is needed, actual lengths: {len(keys)} keys, {len(steps)} samples"
        )
    if action.description.behaviour is not Behaviour.DIR:
        raise ValueError(f"pushability needs the push action (dir), actual: {action.description}")
    tried = in_context(steps, action.context) & uses_law(steps, action.control_law)
    moved = label(steps, action.description)
    counts: dict[Hashable, list[int]] = {}
    for i in np.flatnonzero(tried).tolist():
        key = keys[i]
        if key is None:
            continue
        c = counts.setdefault(key, [0, 0])
        c[0] += 1
        c[1] += int(moved[i])
    return tuple(
        Pushability(key if isinstance(key, (int, str)) else str(key), n, m, source)  # type: ignore[arg-type]
        for key, (n, m) in sorted(counts.items(), key=lambda item: str(item[0]))
    )
