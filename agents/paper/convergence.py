"""30-s distances of the paper's drive and of trained gaits at a chosen physics step.

Used by ``scripts/convergence_study.py`` and ``tests/test_convergence.py``: the control
step stays :data:`CONTROL_STEP` whatever ``config.timestep``, so only the integration of
the physics changes between runs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

import duck_env
from agents.evaluation.rollouts import rollout
from agents.paper.experiment import run_prescribed
from agents.policies.loading import load_policy
from agents.policies.sinusoidal import SinusoidalPolicy
from duck_env import DuckConfig
from duck_env.envs.duck_swim import CONTROL_STEP

__all__ = ["CONTROL_STEP", "distance_at"]


def distance_at(kind: str, what: float | str, config: DuckConfig, seconds: float = 30.0,
                seed: int = 0) -> float:
    """Hull x displacement (m) after ``seconds`` on DuckSwim-v1 with vehicle ``config``;
    for a heading gait its horizontal displacement (m) in 30 s on DuckHeading-v1, for a
    waypoint gait its time to the target (s) on DuckWaypoint-v1.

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
    env_id = trained_env(what) if kind == "model" else duck_env.ENV_ID
    kwargs = {} if env_id == duck_env.WAYPOINT_ENV_ID else {"episode_seconds": seconds}
    env = duck_env.make(env_id, config=config, reset_noise_scale=0.0, **kwargs)
    if kind == "torque":
        policy = SinusoidalPolicy(env, period_s=float(what))
    elif kind == "model":
        policy = load_policy(what, env)
    else:
        raise ValueError(f"kind={kind!r} is not one of ('torque', 'prescribed', 'model')")
    if env_id in (duck_env.HEADING_ENV_ID, duck_env.WAYPOINT_ENV_ID):
        from agents.evaluation.tasks import task_rollout

        run, path = task_rollout(env, policy, seed)
        env.close()
        if run.diverged:
            raise RuntimeError(f"{what!r} diverged at timestep {config.timestep}")
        # a heading gait: how far it got along its course; a waypoint gait: its arrival time
        if env_id == duck_env.HEADING_ENV_ID:
            return float(np.hypot(*(path[-1] - path[0])))
        return run.time_to_goal
    summary, _ = rollout(env, policy, seed=seed)
    env.close()
    if summary.diverged:
        raise RuntimeError(f"the {kind} run {what!r} diverged at timestep {config.timestep}")
    return summary.distance


def trained_env(folder: str | Path) -> str:
    """The env a policy folder was trained on (its config.yaml's ``env_id``)."""
    config = Path(folder) / "config.yaml"
    if not config.exists():
        return duck_env.ENV_ID
    return (yaml.safe_load(config.read_text()) or {}).get("env_id", duck_env.ENV_ID)
