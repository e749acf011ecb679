"""Read an attribute of the underlying DuckSwim env through wrappers and vector envs."""

from __future__ import annotations

from typing import Any


def env_attribute(env: Any, name: str) -> Any:
    """``name`` of the (first) unwrapped env: works on a Gymnasium env, a Gymnasium
    vector env and a stable-baselines3 ``VecEnv`` (including ``VecNormalize``)."""
    if hasattr(env, "get_attr"):  # SB3 VecEnv or Gymnasium VectorEnv
        value = env.get_attr(name)
        return value[0] if isinstance(value, (list, tuple)) else value
    return getattr(env.unwrapped, name)
