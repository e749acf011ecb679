"""Settings given as text: ``KEY=VALUE`` assignments and env keyword arguments.

Shared by ``duck-train`` (``--env``, ``--hp``, ``--set``) and ``duck-evaluate``
(``--env``); a ``config`` given as a nested dict becomes a :class:`duck_env.DuckConfig`.
"""

from __future__ import annotations

from typing import Any

import yaml

from duck_env import DuckConfig


def parse_assignment(text: str) -> tuple[list[str], Any]:
    """``"a.b.c=value"`` -> (``["a", "b", "c"]``, YAML-parsed value)."""
    if "=" not in text:
        raise ValueError(f"expected KEY=VALUE, got {text!r}")
    key, value = text.split("=", 1)
    path = [part for part in key.strip().split(".") if part]
    if not path:
        raise ValueError(f"empty key in {text!r}")
    return path, yaml.safe_load(value) if value.strip() else None


def set_path(config: dict, path: list[str], value: Any) -> None:
    node = config
    for part in path[:-1]:
        if not isinstance(node.get(part), dict):
            node[part] = {}
        node = node[part]
    node[path[-1]] = value


def build_env_kwargs(env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """``gymnasium.make`` kwargs from the config's (a ``config`` dict becomes a DuckConfig)."""
    kwargs = dict(env_kwargs or {})
    if isinstance(kwargs.get("config"), dict):
        kwargs["config"] = DuckConfig.from_dict(kwargs["config"])
    return kwargs
