"""Benchmark of the Gymnasium environments: environment steps per second, perception included, one core.

Each registered environment (``ontogeny.gym``) is reset with a seed and stepped ``--steps`` times
by a seeded random policy (the action space's sample); a truncated or terminated episode is reset
with the next seed. Every step runs the simulator for a tick and the whole perception pipeline
(map, localization, trackers, percepts) on its frame, builds the observation and the ``info``
with the simulator's truth. After a warm-up (numba's kernels loaded, a few steps), the figures are
steps per wall second and per CPU second of this process (``time.process_time``): on a machine
shared with other work the CPU figure is the one to compare; numba is held to one thread.

    python bench/gym_steps.py                 # figures as text
    python bench/gym_steps.py --json          # one JSON object
    python bench/gym_steps.py --steps 2000 --env Ontogeny/Face-v0
"""

from __future__ import annotations

import os

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import gymnasium  # noqa: E402

import ontogeny.gym  # noqa: E402

TARGET = 1000.0
"""Steps per second the environments aim at, with perception, on one core."""


def measure(env_id: str, steps: int, seed: int = 0) -> dict[str, float | int | str]:
    """Steps per wall and per CPU second of one environment under a random policy."""
    env = gymnasium.make(env_id)
    env.action_space.seed(seed)
    env.reset(seed=seed)
    for _ in range(20):  # warm-up
        env.step(env.action_space.sample())
    episode = seed
    env.reset(seed=episode)
    resets = 0
    wall, cpu = time.perf_counter(), time.process_time()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            episode += 1
            resets += 1
            env.reset(seed=episode)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    env.close()
    return {
        "env": env_id,
        "steps": steps,
        "resets": resets,
        "wall_s": round(wall, 3),
        "cpu_s": round(cpu, 3),
        "steps_per_s": round(steps / wall, 1),
        "steps_per_cpu_s": round(steps / cpu, 1),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1000, help="steps per environment")
    parser.add_argument("--env", action="append", help="an environment id (default: all)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    ids = args.env or list(ontogeny.gym.ENV_IDS.values())
    rows = [measure(env_id, args.steps, args.seed) for env_id in ids]
    summary = {
        "envs": rows,
        "target_steps_per_s": TARGET,
        "min_steps_per_cpu_s": min(r["steps_per_cpu_s"] for r in rows),
        "meets_target_per_cpu_s": all(r["steps_per_cpu_s"] >= TARGET for r in rows),
        "load_average": os.getloadavg()[0],
        "numba_threads": os.environ.get("NUMBA_NUM_THREADS"),
    }
    if args.json:
        print(json.dumps(summary))
        return 0
    for r in rows:
        print(
            f"{r['env']:24s} {r['steps_per_s']:8.1f} steps/s wall, {r['steps_per_cpu_s']:8.1f} "
            f"per CPU s ({r['steps']} steps, {r['resets']} resets)"
        )
    print(
        f"target {TARGET:g} steps/s with perception on one core: "
        f"{'met' if summary['meets_target_per_cpu_s'] else 'NOT met'} per CPU second "
        f"(load average {summary['load_average']:.1f})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
