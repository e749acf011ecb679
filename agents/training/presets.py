"""Named PPO settings of ``duck-train`` (``--preset``): ``fast``, the default,
``energy`` and ``zoo``.

* ``fast``: many envs, short unrolls, few large gradient steps (the structure of
  legged_gym / rsl_rl and MuJoCo Playground, at this env's sample budget): 64 native envs ×
  64 steps per update (4,096 samples), minibatch 1,024, 5 epochs, learning rate 1e-3
  adapted to a KL divergence of 0.01 per update (rsl_rl's rule,
  :class:`agents.training.callbacks.KLAdaptiveLearningRate`), gamma 0.99, gae_lambda 0.95,
  max grad norm 1.0; the envs' first episodes are cut at staggered lengths so their resets
  never fall in one update (legged_gym's random initial episode length); one evaluation
  episode every 20k steps, in a worker process beside training; 400k steps, 1 M on
  DuckSwim-v2's vehicle (:data:`VERSION_BUDGETS`).
  Chosen by measurement (docs/training.md, the settings tried and rejected).
* ``energy``: the energy task, ≥ 9 m at ≤ 6.5 J/m on 4 of 5 seeds (docs/training.md):
  ``fast`` with gamma 0.995 for 2.4 M steps, the env paying 0.05 per W of the servos'
  electrical power (``energy_cost_weight``), and a curriculum on that weight on the
  training env: 0 for the first 200k steps (the forward gait first), rising linearly to the
  env's own value by 1.2 M steps; the evaluations judge the final weight throughout.
* ``zoo``: rl-baselines3-zoo's PPO Swimmer settings, duck-train's defaults before: 4 envs ×
  1024 steps, minibatch 256, 10 epochs, learning rate 6e-4, gamma 0.9999, gae_lambda 0.98,
  1 M steps (``agents/training/zoo/ppo.yml`` for the zoo's own commands).

A preset is a nested config fragment over :data:`agents.training.config.COMMON_DEFAULTS`;
anything set after it (the env's defaults, a YAML file, flags) wins.
"""

from __future__ import annotations

from typing import Any

DEFAULT_PRESET = "fast"

_FAST: dict[str, Any] = {
    "total_timesteps": 400_000,
    "n_envs": 64,
    "stagger_episodes": True,
    "adaptive_lr": {"target_kl": 0.01, "min_lr": 1e-5, "max_lr": 1e-2},
    "checkpoint_freq": 100_000,
    # one episode per evaluation (a deterministic policy's episodes differ only by the
    # ±1e-3 reset noise), the cheap in-training signal, run in a worker process while
    # training goes on; the final comparison and the benchmark score 10 seeded episodes
    "eval": {"freq": 20_000, "episodes": 1, "background": True},
    "hyperparams": {
        "policy": "MlpPolicy",
        "n_steps": 64,
        "batch_size": 1024,
        "n_epochs": 5,
        "learning_rate": 1e-3,
        "gamma": 0.99,
        "gae_lambda": 0.95,
        "max_grad_norm": 1.0,
        "ent_coef": 0.0,
        "clip_range": 0.2,
    },
}

# A preset's budget (env steps) on an env version's vehicle, where it is not the preset's
# own: on v1's fin law the fast preset's 400k steps took 5 of 5 seeds past 1.5 x the
# paper's drive (docs/benchmark); on v2's, whose fins push less off the power stroke, 400k
# took 2 of 5 there and 1 M 4 of 5 (docs/fitted_law.md, docs/benchmark_v2). Applied as the
# env's default, so a file or a flag still wins.
VERSION_BUDGETS: dict[str, dict[int, int]] = {"fast": {2: 1_000_000}}

PRESETS: dict[str, dict[str, Any]] = {
    "fast": _FAST,
    "energy": {
        **_FAST,
        "total_timesteps": 2_400_000,
        "env_kwargs": {"energy_cost_weight": 0.05},
        "curriculum": {"energy_cost_weight": {"start": 0.0, "steps": [200_000, 1_200_000]}},
        # the efficient gaits stroke slowly (1.2-1.5 s a cycle): a horizon of 4 s, not 2
        "hyperparams": {**_FAST["hyperparams"], "gamma": 0.995},
    },
    # rl-baselines3-zoo hyperparams/ppo.yml, Swimmer (1 M steps).
    "zoo": {
        "total_timesteps": 1_000_000,
        "n_envs": 4,
        "stagger_episodes": False,
        "adaptive_lr": None,
        "checkpoint_freq": 50_000,
        "hyperparams": {
            "policy": "MlpPolicy",
            "n_steps": 1024,
            "batch_size": 256,
            "gamma": 0.9999,
            "gae_lambda": 0.98,
            "learning_rate": 6e-4,
            "n_epochs": 10,
            "ent_coef": 0.0,
            "clip_range": 0.2,
        },
    },
}


def preset(name: str) -> dict[str, Any]:
    """The config fragment of preset ``name``; ``ValueError`` naming the known ones."""
    if name not in PRESETS:
        raise ValueError(f"preset={name!r} is not one of {sorted(PRESETS)}")
    return PRESETS[name]
