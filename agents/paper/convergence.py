"""30-s distances of the paper's drive and of trained gaits at a chosen physics step.

Used by ``scripts/convergence_study.py`` and ``tests/test_convergence.py``: the control
step stays :data:`CONTROL_STEP` whatever ``config.timestep``, so only the integration of
the physics changes between runs.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import duck_env
from agents.evaluation.limits import HarshDrive
from agents.evaluation.rollouts import rollout
from agents.evaluation.tasks import judged_by_task, task_rollout
from agents.paper.experiment import run_prescribed
from agents.policies.loading import load_policy, trained_env
from agents.policies.sinusoidal import SinusoidalPolicy
from duck_env import DuckConfig
from duck_env.envs.options import CONTROL_STEP

__all__ = ["CONTROL_STEP", "STRESS_STROKES", "distance_at", "stroke_distance"]


class _FullCommandSine:
    """Both servos at u = sin(2π f t), full command, with SB3's ``predict``; ``state``
    counts the episode's steps (as :class:`~agents.evaluation.limits.HarshDrive`)."""

    def __init__(self, frequency: float, dt: float):
        self.frequency, self.dt = float(frequency), float(dt)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        steps = 0 if state is None or (episode_start is not None and episode_start.any()) \
            else state
        return np.full(2, np.sin(2 * np.pi * self.frequency * steps * self.dt)), steps + 1


# Open-loop strokes a new user tries, the servo's harshest (issue 22 item 4): each makes
# its policy for the env's control step dt (s)
STRESS_STROKES = {
    "bang-bang every 0.1 s": lambda dt: HarshDrive("bang_bang", dt),
    "5 Hz sine at full command": lambda dt: _FullCommandSine(5.0, dt),
    "antiphase bang-bang every 0.06 s": lambda dt: HarshDrive("bang_bang_antiphase", dt,
                                                              switch_period=0.06),
}


def stroke_distance(name: str, config: DuckConfig, seconds: float = 30.0) -> float:
    """Hull x displacement (m) after ``seconds`` on DuckSwim-v1 with vehicle ``config``
    under the open-loop stress stroke ``name`` (:data:`STRESS_STROKES`), no reset noise;
    ``RuntimeError`` if the simulation diverged."""
    env = duck_env.make(duck_env.ENV_ID_V1, config=config, reset_noise_scale=0.0,
                        episode_seconds=seconds)
    summary, _ = rollout(env, STRESS_STROKES[name](env.unwrapped.dt), seed=0)
    env.close()
    if summary.diverged:
        raise RuntimeError(f"the stroke {name!r} diverged at timestep {config.timestep}")
    return summary.distance


def distance_at(kind: str, what: float | str, config: DuckConfig, seconds: float = 30.0,
                seed: int = 0) -> float:
    """Hull x displacement (m) after ``seconds`` on DuckSwim-v1 with vehicle ``config``;
    for a gait trained on a task with figures of its own, the task's
    ``headline_metric`` (a heading gait's horizontal displacement (m) in ``seconds`` on
    DuckHeading-v1, a waypoint gait's time to the target (s) on DuckWaypoint-v1).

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
    env_id, observation = trained_env(what) if kind == "model" else (duck_env.ENV_ID_V1, {})
    task = duck_env.task_of(env_id)
    # a task registered with its own episode (the waypoint's 60 s) keeps it
    registered = "episode_seconds" in gym.spec(env_id).kwargs
    kwargs = {} if registered else {"episode_seconds": seconds}
    env = duck_env.make(env_id, config=config, reset_noise_scale=0.0, **kwargs,
                        **observation)
    if kind == "torque":
        policy = SinusoidalPolicy(env, period_s=float(what))
    elif kind == "model":
        policy = load_policy(what, env)
    else:
        raise ValueError(f"kind={kind!r} is not one of ('torque', 'prescribed', 'model')")
    if judged_by_task(task):
        run, _ = task_rollout(env, policy, seed)
        env.close()
        if run.diverged:
            raise RuntimeError(f"{what!r} diverged at timestep {config.timestep}")
        # the task's headline figure: a heading gait's displacement along its course, a
        # waypoint gait's arrival time
        return float(getattr(run, task.headline_metric))
    summary, _ = rollout(env, policy, seed=seed)
    env.close()
    if summary.diverged:
        raise RuntimeError(f"the {kind} run {what!r} diverged at timestep {config.timestep}")
    return summary.distance
