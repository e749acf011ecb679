"""Settings given as text: ``KEY=VALUE`` assignments and env keyword arguments.

Shared by ``duck-train`` (``--env``, ``--hp``, ``--set``) and ``duck-evaluate``
(``--env``); a ``config`` given as a nested dict becomes a :class:`duck_env.DuckConfig`.
"""

from __future__ import annotations

import re
from typing import Any

import yaml

from duck_env import DuckConfig
from duck_env.envs.options import VECTOR_ONLY_OPTIONS


def parse_assignment(text: str) -> tuple[list[str], Any]:
    """``"a.b.c=value"`` -> (``["a", "b", "c"]``, YAML-parsed value). A number in
    exponent form without a dot (``3e-4``, a string to YAML 1.1) is a float."""
    if "=" not in text:
        raise ValueError(f"expected KEY=VALUE, got {text!r}")
    key, value = text.split("=", 1)
    path = [part for part in key.strip().split(".") if part]
    if not path:
        raise ValueError(f"empty key in {text!r}")
    return path, numbers_in(yaml.safe_load(value)) if value.strip() else None


def numbers_in(value: Any) -> Any:
    """``value`` (a YAML document: dicts, lists, scalars) with every string that spells a
    number (``"3e-4"``, which PyYAML's YAML 1.1 reads as a string) made a float."""
    if isinstance(value, dict):
        return {key: numbers_in(item) for key, item in value.items()}
    if isinstance(value, list):
        return [numbers_in(item) for item in value]
    return as_number(value)


def as_number(value: Any) -> Any:
    """``value``, or the float a string such as ``"3e-4"`` spells (PyYAML reads YAML 1.1,
    where an exponent needs a dot: ``3.0e-4``)."""
    if isinstance(value, str) and _EXPONENT_FORM.fullmatch(value.strip()):
        return float(value)
    return value


# what YAML 1.2 reads as a float but YAML 1.1 (PyYAML) as a string: 1e-3, 3E+5, -2.5e-4
_EXPONENT_FORM = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)[eE][+-]?\d+")


def set_path(config: dict, path: list[str], value: Any) -> None:
    node = config
    for part in path[:-1]:
        if not isinstance(node.get(part), dict):
            node[part] = {}
        node = node[part]
    node[path[-1]] = value


# kwargs of the native vector env alone: how a batch is computed, not the MDP
VECTOR_ONLY_KWARGS = VECTOR_ONLY_OPTIONS


def build_env_kwargs(env_kwargs: dict[str, Any], *, single: bool = False) -> dict[str, Any]:
    """``gymnasium.make`` kwargs from the config's; ``single``: for a single env, without
    the vector env's own (``num_threads``). A ``config`` dict stays a dict: the env applies
    it to its own version's vehicle (v2's fin law stays v2's); its field names are checked
    here (``ValueError`` naming an unknown one)."""
    kwargs = {key: value for key, value in (env_kwargs or {}).items()
              if not (single and key in VECTOR_ONLY_KWARGS)}
    if isinstance(kwargs.get("config"), dict):
        DuckConfig.from_dict(kwargs["config"])  # names an unknown field now, not at make
    return kwargs


VEHICLES = {"v0": DuckConfig.v0, "v1": DuckConfig, "v2": DuckConfig.v2}


def vehicle_from_assignments(items: list[str], base: DuckConfig | None = None) -> DuckConfig:
    """The vehicle that ``config.*=VALUE`` assignments (``duck-train --env``'s syntax, e.g.
    ``config.mechanism.fin_stall_law=viterna``) make of ``base`` (default: v1's,
    ``DuckConfig()``); ``ValueError`` for an assignment outside ``config`` (and
    DuckConfig's own for a bad field)."""
    tree: dict = {}
    for text in items:
        path, value = parse_assignment(text)
        if path[0] != "config" or len(path) < 2:
            raise ValueError(f"expected config.<section>.<field>=VALUE, got {text!r}")
        set_path(tree, path, value)
    base = DuckConfig() if base is None else base
    return DuckConfig.from_dict(tree["config"], base=base) if "config" in tree else base


def models_vehicle(models: list[str], name: str | None = None) -> DuckConfig:
    """The vehicle a check of policy folders ``models`` runs on: version ``name``'s
    (``"v0"``, ``"v1"``, ``"v2"``), else the default vehicle of the env the models were
    trained on (their ``config.yaml``'s ``env_id``), else v1's; ``ValueError`` if the
    models come from envs of different vehicles and no ``name`` says which."""
    import duck_env
    from agents.policies.loading import trained_env

    if name is not None:
        if name not in VEHICLES:
            raise ValueError(f"vehicle must be one of {sorted(VEHICLES)}, got {name!r}")
        return VEHICLES[name]()
    vehicles = {duck_env.version_of(trained_env(m)[0]).default_config() for m in models}
    if len(vehicles) > 1:
        raise ValueError("the models were trained on envs of different vehicles: check them "
                         "one vehicle at a time, or name one with --vehicle")
    return vehicles.pop() if vehicles else DuckConfig()

