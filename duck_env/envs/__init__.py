"""Gymnasium environments of duck_env."""

from duck_env.envs.duck_swim import DuckSwimEnv

__all__ = ["DuckSwimEnv"]
