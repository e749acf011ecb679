"""Soak test: a million env steps of harsh actions, counting NaNs, divergences and memory.

    python scripts/soak.py --steps 1000000 --num-envs 64 --json results/soak.json

Steps the native vector env of ``--env-id`` (default DuckSwim-v2, ``duck_env.ENV_ID``) with
half its vehicles on uniform random actions and half on bang-bang (±1, switching every 0.1 s), with
next-step autoreset, and reports: non-finite observations and rewards (must be 0),
observations outside the declared bounds (must be 0), divergences, episodes, and the
process's resident memory at the start and the end (flat means no leak). A benchmark
(not a unit test): it takes minutes; the numbers go into docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import json
import resource
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import duck_env


def resident_mb() -> float:
    """Current resident set size (MB), from /proc (Linux), else the peak."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env-id", default=duck_env.ENV_ID, choices=duck_env.ENV_IDS)
    parser.add_argument("--steps", type=int, default=1_000_000, help="env steps, all vehicles")
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--randomize", action="store_true", help="randomized water")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    n = args.num_envs
    kwargs = {"randomize": True} if args.randomize else {}
    venv = gym.make_vec(args.env_id, num_envs=n, vectorization_mode="vector_entry_point",
                        **kwargs)
    space = venv.single_observation_space
    rng = np.random.default_rng(args.seed)
    obs, _ = venv.reset(seed=args.seed)
    dt = venv.unwrapped.dt
    switch = max(1, round(0.1 / dt))
    calls = -(-args.steps // n)
    memory_start = resident_mb()
    counts = {"nonfinite_observations": 0, "nonfinite_rewards": 0,
              "observations_out_of_bounds": 0, "divergences": 0, "episodes": 0}
    start = time.perf_counter()
    for call in tqdm(range(calls), desc=f"soak N={n}", unit="call", mininterval=2.0):
        actions = rng.uniform(-1.0, 1.0, (n, 2))
        sign = 1.0 if (call // switch) % 2 == 0 else -1.0
        actions[n // 2:] = sign * np.array([1.0, -1.0])
        obs, rewards, terminated, truncated, info = venv.step(actions)
        finite = np.isfinite(obs).all(axis=1)
        counts["nonfinite_observations"] += int((~finite).sum())
        counts["nonfinite_rewards"] += int((~np.isfinite(rewards)).sum())
        inside = (obs >= space.low).all(axis=1) & (obs <= space.high).all(axis=1)
        counts["observations_out_of_bounds"] += int((~inside).sum())
        counts["divergences"] += int(np.asarray(info["diverged"]).sum())
        counts["episodes"] += int((terminated | truncated).sum())
    wall = time.perf_counter() - start
    venv.close()
    report = {"env_id": args.env_id, "num_envs": n, "env_steps": calls * n,
              "randomize": args.randomize, **counts,
              "memory_start_mb": round(memory_start, 1), "memory_end_mb": round(resident_mb(), 1),
              "wall_s": round(wall, 1), "env_steps_per_s": round(calls * n / wall)}
    print(json.dumps(report, indent=2))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=2))
    return report


if __name__ == "__main__":
    main()
