"""Benchmark of shapes: the shape distance d(A, B) (Eq 13) and a consistent shape, on one core.

Shapes of 20 views each (``ontogeny.experiments.synthetic_views``: the simulator's ray caster, 1 cm
range noise, 1 cm / 0.01 rad pose noise) of every catalogue kind, two occasions per kind at
different poses; d is timed on every pair of them (after a warm-up, so numba's compilation is
excluded), a consistent shape on each. Prints the medians and quartiles, and beside them the
same pairs timed by the previous optimiser (``shape_distance_baseline``: the ranking in full and
scipy's least squares by finite differences) with how far the two minima differ.

With ``--near`` the shapes also include near neighbours of catalogue kinds (a cylinder and a
recycle bin 5, 10, 15 and 25 % larger, an octagon and a dodecagon beside the trash can,
``ontogeny.experiments.near_neighbours``). The search as the classification experiment runs it
(``shape_distance(..., beyond=far_cutoff, thorough=True)``: far pairs given up on after the
first pass, a poor d or a pair of alike size given up on searched again thoroughly) is timed
beside the first pass alone and the whole search, in the same run, and every pair is checked: a pair searched whole
has the same d, a pair given up on is truly beyond the cutoff; and the least share of its best
start's cost that a refined cost came to (``near_ratio_min``: ``FAR_RATIO`` must stay below it).

    python bench/bench_shapes.py            # figures as text
    python bench/bench_shapes.py --json     # one JSON object
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from grounding.shapes.shape import consistent_shape, pack  # noqa: E402
from grounding.shapes.shape_search import (  # noqa: E402
    FAR_RATIO,
    search_stages,
    shape_distance,
    shape_distance_baseline,
)
from ontogeny.experiments.classify import far_cutoff  # noqa: E402
from ontogeny.experiments.synthetic_views import circle_views  # noqa: E402
from sim.objects import CATALOGUE  # noqa: E402
from sim.sensors import Pose  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--views", type=int, default=20, help="views per shape")
    parser.add_argument("--pairs", type=int, default=120, help="pairs timed at most")
    parser.add_argument("--near", action="store_true", help="add near neighbours of kinds")
    parser.add_argument("--no-baseline", action="store_true", help="skip the scipy baseline")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {0})
    raw = []
    kinds: list = sorted(CATALOGUE)
    if args.near:
        from ontogeny.experiments.near_neighbours import near_kinds

        kinds += list(near_kinds().values())
    for k, kind in enumerate(kinds):
        for occasion in range(2):
            pose = Pose(float(occasion), float(k), 0.7 * k + occasion)
            raw.append(
                pack(
                    circle_views(
                        kind, pose, n_views=args.views, pose_noise=(0.01, 0.01),
                        rng=[k, occasion], start=0.4 * occasion,
                    )
                )
            )  # fmt: skip
    consistent_shape(raw[0])  # compile
    fit_times, shapes = [], []
    for model in raw:
        start = time.perf_counter()
        shapes.append(consistent_shape(model))
        fit_times.append(time.perf_counter() - start)
    shape_distance(shapes[0], shapes[1])  # compile
    shape_distance_baseline(shapes[0], shapes[1])
    pairs = [(i, j) for i in range(len(shapes)) for j in range(i + 1, len(shapes))]
    rng = np.random.default_rng(0)
    chosen = [pairs[p] for p in rng.permutation(len(pairs))[: args.pairs]]
    times, old_times, ratios, fast_times, exact_times = [], [], [], [], []
    first_times: list[float] = []
    given_up = wrong = lowered = 0
    least = []
    for i, j in chosen:
        start = time.perf_counter()
        whole = shape_distance(shapes[i], shapes[j])
        new = whole.distance
        times.append(time.perf_counter() - start)
        cutoff = far_cutoff(shapes[i], shapes[j])
        start = time.perf_counter()
        fast = shape_distance(shapes[i], shapes[j], beyond=cutoff)
        first_times.append(time.perf_counter() - start)
        start = time.perf_counter()
        thorough = shape_distance(shapes[i], shapes[j], beyond=cutoff, thorough=True)
        fast_times.append(time.perf_counter() - start)
        lowered += thorough.exact and thorough.distance < min(new, fast.distance)
        if fast.exact:
            exact_times.append(first_times[-1])
            wrong += fast.distance != new
        else:
            given_up += 1
            wrong += not (new > cutoff and fast.distance > cutoff)
        stages = search_stages(shapes[i], shapes[j])
        least.append(stages.refined / min(stages.rough, stages.coarse))
        if args.no_baseline:
            continue
        start = time.perf_counter()
        old = shape_distance_baseline(shapes[i], shapes[j]).distance
        old_times.append(time.perf_counter() - start)
        ratios.append(new / old)
    if args.no_baseline:
        old_times, ratios = times, [1.0]
    q = np.quantile(np.array(times) * 1e3, [0.25, 0.5, 0.75])
    qo = np.quantile(np.array(old_times) * 1e3, [0.25, 0.5, 0.75])
    qr = np.quantile(np.array(ratios), [0.0, 0.5, 0.9, 1.0])
    qf = np.quantile(np.array(fast_times) * 1e3, [0.25, 0.5, 0.75])
    q1 = np.quantile(np.array(first_times) * 1e3, [0.25, 0.5, 0.75])
    result = {
        "views_per_shape": args.views,
        "near_neighbours": args.near,
        "shape_distance_experiment_ms_median": float(qf[1]),
        "shape_distance_experiment_ms_quartiles": [float(qf[0]), float(qf[2])],
        "shape_distance_first_pass_ms_median": float(q1[1]),
        "shape_distance_first_pass_ms_quartiles": [float(q1[0]), float(q1[2])],
        "pairs_lowered_by_the_thorough_search": int(lowered),
        "shape_distance_searched_whole_ms_median": 1e3 * float(np.median(exact_times))
        if exact_times
        else None,
        "pairs_given_up": given_up,
        "pairs_decided_differently": wrong,
        "near_ratio_min": float(min(least)),
        "far_ratio": FAR_RATIO,
        "pairs": len(times),
        "shape_distance_ms_median": float(q[1]),
        "shape_distance_ms_quartiles": [float(q[0]), float(q[2])],
        "baseline_shape_distance_ms_median": float(qo[1]),
        "baseline_shape_distance_ms_quartiles": [float(qo[0]), float(qo[2])],
        "speedup_median": float(np.median(np.array(old_times) / np.array(times))),
        "d_over_baseline_d_min_median_p90_max": [float(x) for x in qr],
        "consistent_shape_ms_median": 1e3 * statistics.median(fit_times),
        "shapes": len(shapes),
        "command": "python bench/bench_shapes.py --json" + (" --near" if args.near else ""),
    }
    if args.json:
        print(json.dumps(result, indent=1))
    else:
        print(
            f"d(A, B), {args.views}-view shapes, {len(times)} pairs: median "
            f"{result['shape_distance_ms_median']:.1f} ms (quartiles {q[0]:.1f}..{q[2]:.1f}); "
            f"baseline optimiser on the same pairs: {qo[1]:.1f} ms ({qo[0]:.1f}..{qo[2]:.1f}), "
            f"speedup {result['speedup_median']:.1f}x; d / baseline d: min {qr[0]:.3f}, median "
            f"{qr[1]:.3f}, 90 % {qr[2]:.3f}, max {qr[3]:.3f}; a consistent shape: median "
            f"{result['consistent_shape_ms_median']:.0f} ms"
        )
        print(
            f"as the experiment runs it (far pairs given up on after the first pass, a poor or "
            f"given-up pair of alike size searched again thoroughly): median {qf[1]:.2f} ms "
            f"(quartiles {qf[0]:.2f}..{qf[2]:.2f}), {lowered} pairs lowered; the first pass "
            f"alone {q1[1]:.2f} ms; {given_up} of {len(times)} "
            f"pairs given up on, {wrong} decided differently; least refined / first-pass cost "
            f"{result['near_ratio_min']:.2f} (FAR_RATIO {FAR_RATIO})"
        )


if __name__ == "__main__":
    main()
