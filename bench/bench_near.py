"""Benchmark of near neighbours: the smallest difference the shape concepts tell apart.

The catalogue's 14 kinds and their near neighbours (``ontogeny.experiments.near_neighbours``: a
cylinder and a recycle bin 5, 10, 15 and 25 % larger, an octagon and a dodecagon beside the trash
can), ``--occasions`` shapes of each from 20 views cast from the kind's geometry (the simulator's
ray caster, ``--noise`` m range noise, 1 cm / 0.01 rad pose noise per view), the occasion seeds of
``--split`` (dev and test never meet). On the matrix of d (computed as ``eval classify`` does),
two membership tests are run through the classification experiment's protocol (5-fold CV x 3
seeds, one to four examples per kind; novelty with each kind held out):

- ``eta``: Eq 10 with eta calibrated by Youden's J on same- vs different-kind pairs;
- ``ratio``: the inconsistency ratio (cross part of d over the shapes' own inconsistency) at most
  rho, with d at most ``ETA_LOOSE_TIMES`` eta.

eta and rho are calibrated on the dev split and applied unchanged to the split asked for (on
dev itself for ``--split dev``). Reported: the curve and novelty of both (over all kinds, and
over the catalogue plus the near neighbours >= 10 % apart), the AUCs, the ROC of d and of the
ratio for each kind and its nearest other kind, and for each near neighbour the share of its and
its base kind's test shapes told apart at one example per kind: the smallest difference told
apart >= 95 % of the time.

    python bench/bench_near.py --split test --json
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from ontogeny.experiments.classify import distance_matrix, same_vs_different  # noqa: E402
from ontogeny.experiments.near_neighbours import (  # noqa: E402
    ETA_LOOSE_TIMES,
    RatioRule,
    calibrate_rho,
    cross_matrix,
    learning_curve,
    near_list,
    novelty,
    pair_rocs,
    ratio_matrix,
    synthetic_shapes,
)
from sim.objects import CATALOGUE  # noqa: E402

TOLD_APART = 0.95


def _split(split: str, args: argparse.Namespace, kinds: list) -> tuple:
    shapes, labels = synthetic_shapes(
        kinds, args.occasions, split, views=args.views, noise=args.noise,
        pose_noise=(args.pose_noise, args.pose_noise), workers=args.workers,
        cache=Path(args.cache),
    )  # fmt: skip
    cached = (
        Path(args.cache) / f"near-matrix-{split}-{args.views}-{args.noise}-{args.pose_noise}.npz"
    )
    if cached.is_file():
        data = np.load(cached)
        matrix, times = data["matrix"], list(data["times"])
    else:
        matrix, times = distance_matrix(shapes, args.workers)
        np.savez(cached, matrix=matrix, times=np.array(times))
    return shapes, labels, matrix, ratio_matrix(matrix, shapes), times, cross_matrix(matrix, shapes)


def apart_set(near) -> list[str]:
    """The near neighbours >= 10 % from their base and from every other one kept: taken by size,
    each kept when >= 10 % larger than the one kept before it (of its base)."""
    kept: list = []
    for n in sorted(near, key=lambda n: (n.base, n.difference)):
        if n.difference < 0.10 - 1e-9:
            continue
        before = [o for o in kept if o.base == n.base]
        if not before or (1 + n.difference) / (1 + before[-1].difference) - 1 >= 0.10 - 1e-9:
            kept.append(n)
    return [n.kind.name for n in kept]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--split", choices=("dev", "test"), default="test")
    parser.add_argument("--occasions", type=int, default=5)
    parser.add_argument("--views", type=int, default=20)
    parser.add_argument("--noise", type=float, default=0.01, help="laser range noise, m")
    parser.add_argument("--pose-noise", type=float, default=0.01, help="per view, m and rad")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--cache", default="out/near-cache", help="folder for the shapes")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    start = time.perf_counter()
    near = near_list()
    kinds = [CATALOGUE[k] for k in sorted(CATALOGUE)] + [n.kind for n in near]
    dev = _split("dev", args, kinds)
    eta = float(same_vs_different(dev[2], dev[1])["eta"])
    rho = calibrate_rho(dev[2], dev[3], dev[1])
    shapes, labels, matrix, ratios, times, cross = (
        dev if args.split == "dev" else _split(args.split, args, kinds)
    )
    rules = {
        "eta": RatioRule(eta),
        "ratio": RatioRule(ETA_LOOSE_TIMES * eta, rho),
        "ratio_cross": RatioRule(ETA_LOOSE_TIMES * eta, rho, by_cross=True),
    }
    target_kinds = sorted(CATALOGUE) + [n.kind.name for n in near if n.difference >= 0.10 - 1e-9]
    # The same, but only near neighbours >= 10 % from every other kind of the set too (the 15 %
    # ones are 4.5 % from the 10 % ones, and are left out).
    apart_kinds = sorted(CATALOGUE) + apart_set(near)

    def subset(names: list[str]) -> tuple:
        keep = [i for i, label in enumerate(labels) if label in names]
        cut = np.ix_(keep, keep)
        return matrix[cut], ratios[cut], [labels[i] for i in keep], cross[cut]

    sets = {"targets_set": subset(target_kinds), "targets_set_apart": subset(apart_kinds)}
    roc = same_vs_different(matrix, labels)
    result: dict = {
        "split": args.split,
        "occasions_per_kind": args.occasions,
        "views": args.views,
        "laser_noise_m": args.noise,
        "pose_noise": args.pose_noise,
        "kinds": len(set(labels)),
        "eta_dev": eta,
        "rho_dev": rho,
        "same_vs_different_auc": roc["auc"],
        "shape_distance_ms_median": 1e3 * float(np.median(times)),
        "pair_rocs": pair_rocs(matrix, ratios, labels),
        "rules": {},
    }
    for name, rule in rules.items():
        curve, per_kind = learning_curve(matrix, ratios, labels, rule, cross=cross)
        share, _ = novelty(matrix, ratios, labels, rule)
        told = []
        for n in near:
            # The two kinds alone: the share of their test shapes classified right at one
            # example per kind, and the share of the near kind's shapes a concept of the base
            # alone would not admit (novelty).
            two = [i for i, label in enumerate(labels) if label in (n.kind.name, n.base)]
            cut = np.ix_(two, two)
            pair = (matrix[cut], ratios[cut], [labels[i] for i in two])
            pair_curve, _ = learning_curve(*pair, rule, cross=cross[cut])
            told.append(
                {
                    "kind": n.kind.name,
                    "base": n.base,
                    "difference": n.difference,
                    "told_apart": pair_curve[0]["accuracy_mean"],
                    "novel_share": novelty(*pair, rule)[0],
                }
            )
        smallest = {}
        for base in sorted({n.base for n in near}):
            apart = [
                t["difference"] for t in told if t["base"] == base and t["told_apart"] >= TOLD_APART
            ]
            smallest[base] = min(apart) if apart else None
        result["rules"][name] = {
            "curve": curve,
            "novel_kind_new_concept_share": share,
            "accuracy_one_example_by_kind": per_kind,
            "told_apart": told,
            "smallest_difference_told_apart": smallest,
        }
        for key, (m, r, names, c) in sets.items():
            t_curve, t_per_kind = learning_curve(m, r, names, rule, cross=c)
            result["rules"][name][key] = {
                "kinds": len(set(names)),
                "names": sorted(set(names)),
                "curve": t_curve,
                "novel_kind_new_concept_share": novelty(m, r, names, rule)[0],
                "same_vs_different_auc": same_vs_different(m, names)["auc"],
                "same_vs_different_auc_ratio": same_vs_different(r, names)["auc"],
                "same_vs_different_auc_cross": same_vs_different(c, names)["auc"],
                "accuracy_one_example_by_kind": t_per_kind,
            }
    result["wall_s"] = time.perf_counter() - start
    result["command"] = "python bench/bench_near.py " + " ".join(sys.argv[1:])
    if args.json:
        print(json.dumps(result, indent=1))
        return
    print(f"split {args.split}: eta {eta:.3g}, rho {rho:.3g} (from dev); AUC {roc['auc']:.4f}")
    for p in result["pair_rocs"]:
        print(f"  {p['pair']}: AUC d {p['auc_d']:.3f}, ratio {p['auc_ratio']:.3f}")
    for name, r in result["rules"].items():
        c = r["curve"]
        t = r["targets_set_apart"]
        print(
            f"{name}: accuracy {100 * c[0]['accuracy_mean']:.1f} / {100 * c[1]['accuracy_mean']:.1f} % "
            f"(1 / 2 examples), novelty {100 * r['novel_kind_new_concept_share']:.1f} %; on the "
            f"{t['kinds']} kinds all >= 10 % apart: {100 * t['curve'][0]['accuracy_mean']:.1f} / "
            f"{100 * t['curve'][1]['accuracy_mean']:.1f} %, novelty "
            f"{100 * t['novel_kind_new_concept_share']:.1f} %, AUC {t['same_vs_different_auc']:.4f}; "
            f"smallest told apart: {r['smallest_difference_told_apart']}"
        )
        for x in r["told_apart"]:
            print(
                f"    {x['kind']} vs {x['base']} ({100 * x['difference']:.1f} %): {100 * x['told_apart']:.0f} %"
            )


if __name__ == "__main__":
    main()
