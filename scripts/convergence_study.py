"""Time-step convergence of the paper's drive: 30-s distance vs physics time step.

The control step stays fixed (frame_skip scales with 1/timestep), so only the physics
integration changes. Prints one row per time step with the change from the previous
(twice as long) step. ``tests/test_convergence.py`` checks the default step and its half.

    python scripts/convergence_study.py --timesteps 0.005 0.0025 0.00125 0.000625
"""

from __future__ import annotations

import argparse
import dataclasses

import gymnasium as gym
from tqdm import tqdm

import duck_env  # noqa: F401  (registers the env)
from agents import SinusoidalPolicy
from agents.evaluation import rollout
from duck_env import DuckConfig


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--timesteps", type=float, nargs="+",
                        default=[0.005, 0.0025, 0.00125, 0.000625])
    parser.add_argument("--periods", type=float, nargs="+", default=[1.0, 2.0])
    parser.add_argument("--control-step", type=float, default=0.02, help="s")
    parser.add_argument("--seconds", type=float, default=30.0)
    args = parser.parse_args(argv)

    base = DuckConfig()
    jobs = [(p, h) for p in args.periods for h in args.timesteps]
    distance = {}
    for period, h in tqdm(jobs, desc="runs", unit="run"):
        frame_skip = round(args.control_step / h)
        if abs(frame_skip * h - args.control_step) > 1e-12:
            raise SystemExit(f"--control-step {args.control_step} is not a multiple of {h}")
        env = gym.make("duck_env/DuckSwim-v0", config=dataclasses.replace(base, timestep=h),
                       frame_skip=frame_skip, episode_seconds=args.seconds,
                       reset_noise_scale=0.0)
        summary, _ = rollout(env, SinusoidalPolicy(env, period_s=period), seed=0)
        distance[period, h] = summary.distance
        env.close()
    print("\n| t0 (s) | timestep (s) | distance (m) | change from 2x step |\n|---|---|---|---|")
    for period in args.periods:
        previous = None
        for h in args.timesteps:
            d = distance[period, h]
            change = "" if previous is None else f"{100 * (d / previous - 1):+.2f}%"
            print(f"| {period:g} | {h:g} | {d:.4f} | {change} |")
            previous = d


if __name__ == "__main__":
    main()
