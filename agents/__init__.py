"""Policies for DuckSwim: the paper's sinusoidal baseline and trained SB3 models.

Subpackages, each importing only those below it (``[tool.importlinter]`` in
pyproject.toml; tests/test_import_contracts.py): ``cli`` (the duck-train,
duck-evaluate and duck-view commands) -> ``paper``, ``training`` -> ``evaluation``,
``rendering`` -> ``policies`` -> :mod:`duck_env`.

``load_policy`` (stable-baselines3 + torch) is imported on first use, so ``from agents
import SinusoidalPolicy`` stays light.
"""

from agents.policies.sinusoidal import SinusoidalPolicy

__all__ = ["SinusoidalPolicy", "load_policy", "TrainedPolicy"]


def __getattr__(name: str):
    if name in ("load_policy", "TrainedPolicy"):
        from agents.policies import loading

        return getattr(loading, name)
    raise AttributeError(f"module 'agents' has no attribute {name!r}")
