"""CLEAR MOT (Bernardin and Stiefelhagen, 2008): multiple-object tracking scored against annotations.

Per frame, the annotated objects (truth) and the tracker's hypotheses, each an id and a position,
are matched within ``gate`` metres: a correspondence of the previous frame is kept while its pair
is still within the gate, then the rest are matched at least total distance
(``scipy.optimize.linear_sum_assignment``). A truth object matched to another hypothesis than it
was last matched to is an id switch. Over all frames:

- recall = matches / truth objects; precision = matches / hypotheses;
- MOTA = 1 - (misses + false positives + id switches) / truth objects;
- MOTP = the mean distance of the matches, m.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

Point = tuple[float, float]
Frame = tuple[Sequence[tuple[int, Point]], Sequence[tuple[int, Point]]]
"""One frame: the truth's (id, (x, y)) and the hypotheses' (id, (x, y)), in one frame of
reference (m)."""


@dataclass(frozen=True)
class MotScore:
    """CLEAR MOT over a run (see the module's docstring)."""

    frames: int
    truth: int
    hypotheses: int
    matches: int
    misses: int
    false_positives: int
    id_switches: int
    recall: float | None
    precision: float | None
    mota: float | None
    motp_m: float | None
    gate_m: float

    def as_dict(self) -> dict[str, float | int | None]:
        """The figures by name (JSON-ready)."""
        return asdict(self)


def clear_mot(frames: Iterable[Frame], gate: float = 0.5) -> MotScore:
    """Score ``frames`` (truth and hypotheses per frame) by CLEAR MOT, matching within ``gate`` m."""
    if not (math.isfinite(gate) and gate > 0):
        raise ValueError(f"the matching gate must be a positive distance, actual value: {gate}")
    last: dict[int, int] = {}  # truth id -> the hypothesis id it was last matched to
    n_frames = n_truth = n_hyp = n_match = n_switch = 0
    dist_sum = 0.0
    for truth, hyps in frames:
        n_frames += 1
        n_truth += len(truth)
        n_hyp += len(hyps)
        if not truth or not hyps:
            continue
        t_pos = np.array([p for _, p in truth], dtype=np.float64).reshape(-1, 2)
        h_pos = np.array([p for _, p in hyps], dtype=np.float64).reshape(-1, 2)
        d = np.hypot(t_pos[:, None, 0] - h_pos[None, :, 0], t_pos[:, None, 1] - h_pos[None, :, 1])
        pairs: list[tuple[int, int]] = []
        free_t = set(range(len(truth)))
        free_h = set(range(len(hyps)))
        h_index = {hid: j for j, (hid, _) in enumerate(hyps)}
        for i, (tid, _) in enumerate(truth):  # keep last frame's correspondences in the gate
            j = h_index.get(last.get(tid, -1))
            if j is not None and j in free_h and d[i, j] <= gate:
                pairs.append((i, j))
                free_t.discard(i)
                free_h.discard(j)
        if free_t and free_h:
            rows, cols = sorted(free_t), sorted(free_h)
            sub = d[np.ix_(rows, cols)]
            cost = np.where(sub <= gate, sub, 1e6)
            for a, b in zip(*linear_sum_assignment(cost), strict=True):
                if sub[a, b] <= gate:
                    pairs.append((rows[a], cols[b]))
        for i, j in pairs:
            tid, hid = truth[i][0], hyps[j][0]
            if tid in last and last[tid] != hid:
                n_switch += 1
            last[tid] = hid
            n_match += 1
            dist_sum += float(d[i, j])
    misses = n_truth - n_match
    false_positives = n_hyp - n_match
    return MotScore(
        frames=n_frames,
        truth=n_truth,
        hypotheses=n_hyp,
        matches=n_match,
        misses=misses,
        false_positives=false_positives,
        id_switches=n_switch,
        recall=n_match / n_truth if n_truth else None,
        precision=n_match / n_hyp if n_hyp else None,
        mota=1.0 - (misses + false_positives + n_switch) / n_truth if n_truth else None,
        motp_m=dist_sum / n_match if n_match else None,
        gate_m=float(gate),
    )
