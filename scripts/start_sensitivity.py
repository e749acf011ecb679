"""How much a gait's 30-s distance depends on a tiny change of where it starts.

A gait whose distance moves when the physics step is halved (``scripts/convergence_study.py``,
``ResolutionCheck``) may be rewarded for an integration error, or it may be sensitive to
any small change, the step being one: two strokes patterns it can fall into, say. This
runs each ``--model`` on the env it was trained on from reset seed 0 with reset noise of
0, 1e-9, 1e-7 and 1e-5 (rad on the shaft angles, m/s or rad/s on every speed) and prints
the distances: a gait whose figure moves by percent at 1e-9 is sensitive, and no
physics step resolves its figure.

    python scripts/start_sensitivity.py --model agents/pretrained/ppo_duckswim_v2
"""

from __future__ import annotations

import argparse

from tqdm import tqdm

import duck_env
from agents.evaluation.rollouts import rollout
from agents.policies.loading import load_policy, trained_env

NOISE = (0.0, 1e-9, 1e-7, 1e-5)  # reset_noise_scale of each run


def distances(model: str, noise: tuple[float, ...] = NOISE) -> list[float]:
    """30-s distances (m) of ``model`` from reset seed 0 at each reset noise scale."""
    env_id, observation = trained_env(model)
    out = []
    for scale in noise:
        env = duck_env.make(env_id, reset_noise_scale=scale, **observation)
        summary, _ = rollout(env, load_policy(model, env), seed=0)
        env.close()
        if summary.diverged:
            raise RuntimeError(f"{model} diverged at reset noise {scale:g}")
        out.append(summary.distance)
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", action="append", required=True, help="policy folder")
    args = parser.parse_args(argv)
    header = " | ".join(f"noise {scale:g}" for scale in NOISE)
    rows = [f"| model | {header} | largest change from noise 0 |",
            "|" + "---|" * (len(NOISE) + 2)]
    for model in tqdm(args.model, desc="models", unit="model"):
        values = distances(model)
        change = max(abs(v / values[0] - 1.0) for v in values[1:])
        rows.append(f"| {model} | " + " | ".join(f"{v:.3f}" for v in values)
                    + f" | {100 * change:.2f} % |")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
