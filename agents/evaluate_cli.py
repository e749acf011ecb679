"""``duck-evaluate``: the paper's sinusoidal drive at t0 = 2 s and 1 s, as a table."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import gymnasium as gym
from tqdm import tqdm

import duck_env  # noqa: F401  (registers the env)
from agents.evaluation import RunSummary, rollout
from agents.sinusoidal import SinusoidalPolicy

COLUMNS = (
    ("period (s)", None),
    ("30-s distance (m)", "distance"),
    ("mean speed (m/s)", "mean_speed"),
    ("mean power (W)", "mean_power"),
    ("cost of transport (J/m)", "cost_of_transport"),
    ("peak stop torque (N·m)", "peak_stop_force"),
)


def markdown_table(rows: list[tuple[float, RunSummary]]) -> str:
    """Render (period, summary) rows as a Markdown table."""
    lines = ["| " + " | ".join(name for name, _ in COLUMNS) + " |",
             "|" + "---|" * len(COLUMNS)]
    for period, summary in rows:
        values = [f"{period:g}"] + [f"{getattr(summary, key):.4g}" for _, key in COLUMNS[1:]]
        lines.append("| " + " | ".join(values) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--periods", type=float, nargs="+", default=[2.0, 1.0],
                        help="stroke periods t0 (s); the paper uses 2 and 1")
    parser.add_argument("--amplitude-deg", type=float, default=60.0, help="S0 (degrees)")
    parser.add_argument("--seconds", type=float, default=30.0, help="episode length (s)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None, help="also write the rows here")
    args = parser.parse_args(argv)

    env = gym.make("duck_env/DuckSwim-v0", episode_seconds=args.seconds, reset_noise_scale=0.0)
    rows = []
    for period in tqdm(args.periods, desc="baseline runs", unit="run"):
        policy = SinusoidalPolicy(env, amplitude_deg=args.amplitude_deg, period_s=period)
        summary, _ = rollout(env, policy, seed=args.seed)
        rows.append((period, summary))
    env.close()
    print(f"\nSinusoidal baseline, S0 = {args.amplitude_deg:g}°, {args.seconds:g} s simulated\n")
    print(markdown_table(rows))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(
            [{"period_s": p, **s.as_dict()} for p, s in rows], indent=2))


if __name__ == "__main__":
    main()
