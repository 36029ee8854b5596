"""A short run's percept series, pinned: refactors of the loop, the map and the store change nothing.

The digest covers every tick's pose estimate, snapshots (support, circle), trackers (ids, ends) and
percepts of 30 s of babbling in ``recycle-bin`` (seed 0) and of the first 300 frames of ``loop5``.
A change that alters them on purpose updates the digest and says why in its commit.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

from ontogeny.experience import Experience

LOOP5 = Path(__file__).resolve().parents[3] / "shared" / "data" / "loop5.log"

WORLD_DIGEST = "284a3d7d322b4d402c5633cedd9e33b2ee4e304efca75b620ecc2e1ff4a6ae85"
LOG_DIGEST = "3b221449ab196f2bb64bea9740f96c3e825a7028707675169fff302b6a5932ca"


def digest(experience: Experience, seconds: float | None, ticks: int | None = None) -> str:
    h = hashlib.sha256()
    for k, (_frame, percepts, _truth) in enumerate(experience.run(seconds)):
        if ticks is not None and k >= ticks:
            break
        h.update(np.asarray(percepts.pose, dtype=np.float64).round(9).tobytes())
        for s in percepts.snapshots:
            h.update(
                repr(
                    (
                        s.t,
                        s.support,
                        round(s.center[0], 9),
                        round(s.center[1], 9),
                        round(s.radius, 9),
                        s.tracker,
                    )
                ).encode()
            )
        for tr in percepts.trackers + percepts.ended:
            h.update(repr((tr.id, tr.started, tr.ended, str(tr.end_reason))).encode())
        for p in percepts.percepts:
            value = p.value if isinstance(p.value, tuple) else (p.value,)
            h.update(
                repr((p.subject, p.t, p.name, tuple(round(float(v), 9) for v in value))).encode()
            )
        h.update(np.asarray(percepts.dynamic, dtype=np.uint8).tobytes())
    return h.hexdigest()


def test_world_run_is_unchanged():
    assert digest(Experience.in_world("recycle-bin", seed=0), 30.0) == WORLD_DIGEST


@pytest.mark.skipif(not LOOP5.exists(), reason="../shared/data/loop5.log is absent")
def test_log_run_is_unchanged():
    assert digest(Experience.from_log(LOOP5), None, ticks=300) == LOG_DIGEST
