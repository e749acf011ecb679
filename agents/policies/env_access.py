"""Read an attribute of the underlying DuckSwim env through wrappers and vector envs."""

from __future__ import annotations

from typing import Any

import numpy as np


def env_attribute(env: Any, name: str) -> Any:
    """``name`` of the (first) unwrapped env: works on a Gymnasium env, a Gymnasium
    vector env and a stable-baselines3 ``VecEnv`` (including ``VecNormalize``)."""
    if hasattr(env, "get_attr"):  # SB3 VecEnv or Gymnasium VectorEnv
        value = env.get_attr(name)
        return value[0] if isinstance(value, (list, tuple)) else value
    return getattr(env.unwrapped, name)


def env_attributes(env: Any, name: str) -> tuple[Any, ...]:
    """``name`` of every sub-env (a vector env's or SB3 ``VecEnv``'s ``get_attr``), or of
    the one env: a tuple either way."""
    if hasattr(env, "get_attr"):
        return tuple(env.get_attr(name))
    return (getattr(env.unwrapped, name),)


def batch_and_clock(
    observation: Any, state: Any, episode_start: Any
) -> tuple[np.ndarray, bool, np.ndarray]:
    """SB3-style ``predict`` inputs -> (observations (n, obs_dim), whether they came batched,
    each episode's clock in s: ``state``, or 0 where ``episode_start`` or no state)."""
    obs = np.asarray(observation, dtype=np.float64)
    batched = obs.ndim == 2
    obs = np.atleast_2d(obs)
    clock = np.zeros(len(obs)) if state is None else np.array(state, dtype=float).reshape(-1)
    if episode_start is not None:
        clock = np.where(np.asarray(episode_start, dtype=bool).reshape(-1), 0.0, clock)
    return obs, batched, clock
