"""30-s distances of the paper's drive and of trained gaits at a chosen physics step.

Used by ``scripts/convergence_study.py`` and ``tests/test_convergence.py``: the control
step stays :data:`CONTROL_STEP` whatever ``config.timestep``, so only the integration of
the physics changes between runs.
"""

from __future__ import annotations

import duck_env
from agents.evaluation import rollout
from agents.loading import load_policy
from agents.paper import run_prescribed
from agents.sinusoidal import SinusoidalPolicy
from duck_env import DuckConfig
from duck_env.envs.duck_swim import CONTROL_STEP

__all__ = ["CONTROL_STEP", "distance_at"]


def distance_at(kind: str, what: float | str, config: DuckConfig, seconds: float = 30.0,
                seed: int = 0) -> float:
    """Hull x displacement (m) after ``seconds`` on DuckSwim-v1 with vehicle ``config``.

    Args:
        kind: ``"torque"`` (the env and the SinusoidalPolicy at period ``what`` s),
            ``"prescribed"`` (the rig, period ``what`` s) or ``"model"`` (the trained
            policy folder ``what``, deterministic).
        what: the period (s) or the policy folder.
        config: the vehicle, with the physics step to test.
        seconds: simulated time (s).
        seed: reset seed of the env runs (their reset noise is 0).
    """
    if kind == "prescribed":
        trace = run_prescribed(float(what), config=config, seconds=seconds)
        return float(trace.x[-1] - trace.x[0])
    env = duck_env.make(duck_env.ENV_ID, config=config, episode_seconds=seconds,
                   reset_noise_scale=0.0)
    if kind == "torque":
        policy = SinusoidalPolicy(env, period_s=float(what))
    elif kind == "model":
        policy = load_policy(what, env)
    else:
        raise ValueError(f"kind={kind!r} is not one of ('torque', 'prescribed', 'model')")
    summary, _ = rollout(env, policy, seed=seed)
    env.close()
    if summary.diverged:
        raise RuntimeError(f"the {kind} run {what!r} diverged at timestep {config.timestep}")
    return summary.distance
