"""Sweep of the classification experiment under harder sensing: accuracy and novelty per cell.

Laser range noise 1, 2 and 3 cm, odometry noise x1 and x2 (its standard deviations), shapes from
5, 10 and 20 views (``ontogeny.experiments.sweep``): the catalogue's kinds on ``--occasions``
occasions each under every sensing (the robot's own views and poses in the simulator; fewer
occasions than ``eval classify``'s 5, so the sweep runs in minutes), each cell scored as
``eval classify`` scores (3-fold stratified CV x 3 seeds, eta from the training folds; novelty
with each kind held out). Writes one PNG (``--out``) and, with ``--json``, the cells.

    python bench/concept_sweep.py --split test --json
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ontogeny.experiments.sweep import SweepConfig, run_sweep, sensings  # noqa: E402

TARGET_LASER = 0.02
TARGET_ACCURACY = 0.95


def save_sweep(result: dict, path: Path) -> Path:
    """Accuracy at one example per kind and novelty against the views, a line per sensing."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharex=True)
    keys = (("accuracy_one_example", "accuracy, 1 example per kind"),
            ("novel_kind_new_concept_share", "novel kinds forming new concepts"))  # fmt: skip
    for s in result["sensings"]:
        cells = [
            c for c in result["cells"]
            if c["laser_noise_m"] == s["laser_noise_m"] and c["odometry_times"] == s["odometry_times"]
        ]  # fmt: skip
        label = f"laser {100 * s['laser_noise_m']:.0f} cm, odometry x{s['odometry_times']:g}"
        style = "--" if s["odometry_times"] > 1 else "-"
        for ax, (key, _) in zip(axes, keys, strict=True):
            ax.plot([c["views"] for c in cells], [100 * c[key] for c in cells], style, marker="o",
                    label=label)  # fmt: skip
    for ax, (_, title) in zip(axes, keys, strict=True):
        ax.set_title(title)
        ax.set_xlabel("views per shape")
        ax.set_ylabel("%")
        ax.set_xticks(result["views"])
        ax.grid(alpha=0.3)
    axes[0].axhline(100 * TARGET_ACCURACY, color="grey", lw=0.8)
    axes[1].legend(fontsize=8)
    fig.suptitle(
        f"{len(result['kinds'])} kinds x {result['occasions_per_kind']} occasions per cell, "
        f"{result['split']} split"
    )
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--split", choices=("dev", "test"), default="test")
    parser.add_argument("--occasions", type=int, default=3, help="per kind and sensing")
    parser.add_argument("--folds", type=int, default=3)
    parser.add_argument("--seeds", type=int, default=3, help="cross-validation seeds 0 .. N-1")
    parser.add_argument("--seed", type=int, default=0, help="seeds the occasions' worlds")
    parser.add_argument("--kinds", help="comma-separated catalogue kinds [default: all]")
    parser.add_argument("--full", action="store_true", help="every laser noise x odometry")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default="out/sweep", help="folder of the PNG")
    parser.add_argument("--cache", default="out/sweep-cache", help="folder for the cells' shapes")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    extra = {"kinds": tuple(k.strip() for k in args.kinds.split(","))} if args.kinds else {}
    config = SweepConfig(
        occasions=args.occasions, folds=args.folds, seeds=tuple(range(args.seeds)),
        seed=args.seed, split=args.split, workers=args.workers, sensings=sensings(args.full),
        **extra,
    )  # fmt: skip

    def progress(stage: str, done: int, total: int) -> None:
        if done == total or done % max(1, total // 20) == 0:
            print(f"{stage}: {done}/{total}", file=sys.stderr, flush=True)

    cache = Path(args.cache) if args.cache else None
    calibration = None
    if args.split != "dev":  # the ratio rule's eta and rho from the dev sweep's cells
        dev = run_sweep(replace(config, split="dev"), progress, cache)
        calibration = [c["ratio_rule"] for c in dev["cells"]]
    result = run_sweep(config, progress, cache, calibration)
    result["picture"] = str(save_sweep(result, Path(args.out) / "concept_sweep.png"))
    target = [c for c in result["cells"] if c["laser_noise_m"] == TARGET_LASER
              and c["odometry_times"] == 1.0 and c["views"] == max(config.views)]  # fmt: skip
    result["target_2cm_accuracy_one_example"] = (
        target[0]["accuracy_one_example"] if target else None
    )
    result["target_met"] = bool(target) and target[0]["accuracy_one_example"] >= TARGET_ACCURACY
    result["command"] = "python bench/concept_sweep.py " + " ".join(sys.argv[1:])
    if args.json:
        print(json.dumps(result, indent=1, default=float))
        return
    print(f"{result['split']} split, {result['wall_s']:.0f} s; picture {result['picture']}")
    for c in result["cells"]:
        print(
            f"laser {100 * c['laser_noise_m']:.0f} cm, odometry x{c['odometry_times']:g}, "
            f"{c['views']:2d} views: accuracy {100 * c['accuracy_one_example']:.1f} % "
            f"(2 examples {100 * (c['accuracy_two_examples'] or 0):.1f} %), novelty "
            f"{100 * c['novel_kind_new_concept_share']:.1f} %, AUC {c['same_vs_different_auc']:.3f}, "
            f"{c['shapes_missing']} shapes missing"
        )


if __name__ == "__main__":
    main()
