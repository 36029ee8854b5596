"""People tracking on a real annotated bag, scored by CLEAR MOT against its annotations.

The bag (default ``../shared/data/person_following_outdoor_1.bag``, from the leg_tracker
benchmarks: a laser-only recording, so the pipeline runs on scan matching alone) is replayed
through ``grounding.pipeline.Perception`` as ``ontogeny perceive --bag`` does. At each scan, the
hypotheses are the snapshots that carry a tracker (every tracked object in view: the pipeline
does not tell people from other moving things), put in the laser's frame by the pose they were
seen from; the truth is the ``/ground_truth_people_tracks`` message (``leg_tracker/Person``: id
and position in the laser's frame) recorded within ``--sync`` seconds of the scan. Only scans
with an annotation are scored. Matching within ``--gate`` m (``ontogeny.experiments.mot``).

Two selections of hypotheses are scored: ``every_tracked`` (every tracked snapshot) and
``min_readings`` (those of at least ``--min-readings`` readings: evidence enough for a person,
where outdoor clutter at the edge of the range gives trackers of a few readings). Each is scored
over the whole bag and over its two halves in time: ``dev`` (the first, where
``--min-readings`` was chosen: the least of recall and precision at its highest) and ``test``
(the second, never looked at while choosing). The run itself is one replay of the whole bag.
``--no-reach-correction`` turns off the trackers' reach by the pose's correction
(``PerceptionConfig.reach_correction``), for its ablation.

    python bench/people_mot.py            # figures as text
    python bench/people_mot.py --json     # one JSON object
"""

from __future__ import annotations

import os
import sys

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

BAG = ROOT.parent / "shared" / "data" / "person_following_outdoor_1.bag"
TRUTH_TOPIC = "/ground_truth_people_tracks"


def annotations(
    bag: Path, scan_topic: str
) -> tuple[np.ndarray, list[tuple[int, int, float, float]]]:
    """The scans' record times in the frames' order (by header stamp), and each annotation
    as (record time ns, id, x, y)."""
    from rosbags.highlevel import AnyReader

    scans: list[tuple[int, int]] = []
    truth: list[tuple[int, int, float, float]] = []
    with AnyReader([bag]) as reader:
        wanted = [c for c in reader.connections if c.topic in (scan_topic, TRUTH_TOPIC)]
        if not any(c.topic == TRUTH_TOPIC for c in wanted):
            raise SystemExit(f"{bag}: no {TRUTH_TOPIC} topic to score against")
        for c, recorded, raw in reader.messages(connections=wanted):
            msg = reader.deserialize(raw, c.msgtype)
            if c.topic == scan_topic:
                stamp = msg.header.stamp
                ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
                scans.append((ns or recorded, recorded))
            else:
                p = msg.pose.position
                truth.append((recorded, int(msg.id), float(p.x), float(p.y)))
    scans.sort()
    return np.array([r for _, r in scans], dtype=np.int64), truth


def run(
    bag: Path,
    gate: float,
    sync: float,
    seconds: float | None = None,
    min_readings: int = 12,
    reach_correction: bool = True,
) -> dict:
    from grounding.jit import loaded_kernels, warm_up
    from grounding.scan import ScanSpec
    from ontogeny.experience import Experience
    from ontogeny.experiments.mot import clear_mot
    from ontogeny.recording import Recording

    experience = Experience.from_recording(Recording(bag, "bag"))
    contents = experience.body.contents
    recorded, truth = annotations(bag, contents.scan_topic)
    frames = experience.body.frames
    if len(recorded) != len(frames) + contents.dropped:
        raise SystemExit(f"{bag}: {len(recorded)} scans but {len(frames)} frames")
    perception = experience.perception
    if not reach_correction:
        perception.config = replace(perception.config, reach_correction=False)
    warm_up(ScanSpec.of(frames[0].scan))
    kernels = loaded_kernels()
    by_scan: dict[int, list[tuple[int, tuple[float, float]]]] = {}
    for ns, tid, x, y in truth:
        k = int(np.clip(np.searchsorted(recorded, ns), 1, len(recorded) - 1))
        k = k if abs(recorded[k] - ns) <= abs(recorded[k - 1] - ns) else k - 1
        if abs(recorded[k] - ns) <= sync * 1e9:
            by_scan.setdefault(k, []).append((tid, (x, y)))
    scored: list[tuple[float, list, list]] = []
    seen: set[int] = set()
    start = time.perf_counter()
    t0 = frames[0].t
    for k, frame in enumerate(frames):
        if seconds is not None and frame.t - t0 > seconds:
            break
        percepts = perception.update(frame)
        seen.update(int(s.tracker) for s in percepts.snapshots if s.tracker is not None)
        if k not in by_scan:
            continue
        x, y, th = percepts.pose
        c, s = math.cos(th), math.sin(th)
        hyps = []
        for snap in percepts.snapshots:
            if snap.tracker is None:
                continue
            dx, dy = snap.center[0] - x, snap.center[1] - y
            hyps.append((int(snap.tracker), (c * dx + s * dy, -s * dx + c * dy), len(snap.support)))
        scored.append((frame.t, by_scan[k], hyps))
    wall = time.perf_counter() - start
    t_mid = (frames[0].t + frames[min(perception.frames, len(frames)) - 1].t) / 2

    def score(least: int, part: str) -> dict:
        chosen = [
            (truth, [(i, xy) for i, xy, n in hyps if n >= least])
            for t, truth, hyps in scored
            if part == "all" or (t < t_mid) == (part == "dev")
        ]
        return clear_mot(chosen, gate).as_dict()

    selections = {"every_tracked": 1, "min_readings": min_readings}
    splits = {
        name: {part: score(least, part) for part in ("all", "dev", "test")}
        for name, least in selections.items()
    }
    return {
        "bag": str(bag),
        "scans": perception.frames,
        "seconds": seconds,
        "annotations": len(truth),
        "annotated_scans": len(scored),
        "odometry": contents.odometry,
        "motion_prior": perception.config.motion_prior,
        "trackers": len(seen),
        "map_cells": int(perception.grid.log_odds.size),
        "map_rolls": int(perception.grid.rolls),
        "wall_s": wall,
        "includes_compilation": loaded_kernels() > kernels,
        "min_readings": min_readings,
        "reach_correction": perception.config.reach_correction,
        "split_t_s": t_mid - frames[0].t,
        # the headline: every tracked snapshot over the whole bag (as before); the
        # selections and splits below
        **splits["every_tracked"]["all"],
        "selections": splits,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--bag", type=Path, default=BAG, help="the annotated ROS bag")
    parser.add_argument("--gate", type=float, default=0.5, help="matching distance, m")
    parser.add_argument("--sync", type=float, default=0.06, help="annotation to scan, s")
    parser.add_argument(
        "--seconds", type=float, default=None, help="replay only the bag's first seconds"
    )
    parser.add_argument(
        "--min-readings", type=int, default=12, help="the min_readings selection's least support"
    )
    parser.add_argument(
        "--no-reach-correction",
        action="store_true",
        help="trackers do not reach farther by the pose's correction (PerceptionConfig)",
    )
    args = parser.parse_args(argv)
    if not args.bag.exists():
        print(f"skipped: {args.bag} is not there (the shared data are absent)", file=sys.stderr)
        return 0
    out = run(
        args.bag, args.gate, args.sync, args.seconds, args.min_readings,
        not args.no_reach_correction,
    )  # fmt: skip
    if args.json:
        print(json.dumps(out))
    else:
        for key, value in out.items():
            if key == "selections":
                continue
            print(f"{key:<22} {value:.4f}" if isinstance(value, float) else f"{key:<22} {value}")
        for name, parts in out["selections"].items():
            for part, m in parts.items():
                print(
                    f"{name:<14} {part:<5} recall {m['recall'] or 0:.3f} precision "
                    f"{m['precision'] or 0:.3f} MOTA {m['mota'] or 0:.3f} id switches "
                    f"{m['id_switches']} ({m['frames']} scans)"
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
