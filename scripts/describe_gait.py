"""What a gait does: shaft range per foot, share of the cycle spent on the power stroke,
fin range, and how often the servo drive's travel limit overrode the policy's command.

One seeded DuckSwim-v1 episode per model (deterministic policy, v1's reset noise); the
figures are over its last 10 s (500 control steps), once the gait is steady.

    python scripts/describe_gait.py agents/pretrained/ppo_duckswim_v1 \
        agents/pretrained/ppo_duckswim_v1_energy
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

from agents.evaluation.rollouts import rollout
from agents.policies.loading import load_policy, trained_env

STEADY_STEPS = 500  # the last 10 s of 20-ms steps
OVERRIDE = 0.01  # |action − applied command| above this: the drive capped the command


def describe(path: str, seed: int = 0) -> str:
    env = gym.make(trained_env(path)[0])
    _, trace = rollout(env, load_policy(path, env), seed=seed, record=True)
    env.close()
    steady = slice(-STEADY_STEPS, None)
    shaft = np.degrees(trace["shaft_angle"][steady])
    fins = np.degrees(trace["fin_angle"][steady])
    speed = trace["shaft_speed"][steady]
    capped = np.abs(trace["action"][steady] - trace["servo_command"][steady]) > OVERRIDE
    return (f"| {path} | {shaft[:, 0].min():.0f}…{shaft[:, 0].max():.0f} | "
            f"{shaft[:, 1].min():.0f}…{shaft[:, 1].max():.0f} | "
            f"{100 * (speed[:, 0] > 0).mean():.0f} / {100 * (speed[:, 1] > 0).mean():.0f} % | "
            f"{fins.min():.0f}…{fins.max():.0f} | {100 * capped.any(axis=1).mean():.0f} % |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("models", nargs="+", help="policy folders (model.zip + vecnormalize)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print("| gait | left shaft (°) | right shaft (°) | power stroke, share of time L / R | "
          "fin angle (°) | steps the drive capped the command |")
    print("|---|---|---|---|---|---|")
    for path in args.models:
        print(describe(path, args.seed))


if __name__ == "__main__":
    main()
