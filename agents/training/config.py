"""The config of a duck-train run: defaults, files, overrides, validation.

The run is described by one nested config (a dict, written to ``<run>/config.yaml``):

* ``algo``, ``total_timesteps``, ``seed``, ``n_envs``, ``vec_env`` (``native``,
  ``dummy`` or ``subproc``), ``torch_threads`` (per process), ``clock_period``
  (``null``, or a period in s for
  :class:`agents.policies.wrappers.ClockObservation`);
* ``normalize``: :class:`~stable_baselines3.common.vec_env.VecNormalize` arguments
  (its ``gamma`` is the algorithm's);
* ``hyperparams``: keyword arguments of ``PPO`` / ``SAC`` (``policy_kwargs`` may name
  ``activation_fn`` as ``tanh``/``relu``/...; ``learning_rate`` may be ``lin_6e-4``,
  a linear decay as in rl-baselines3-zoo);
* ``env_kwargs``: ``gymnasium.make`` keyword arguments of the env; ``config`` may be a
  nested dict of :class:`duck_env.DuckConfig` fields (``{mechanism: {torque_limit: 2.0}}``);
* ``eval``: ``freq`` (env steps), ``episodes`` (run side by side in one native vector env),
  ``final_episodes``, ``background`` (evaluate in a worker process, overlapped with
  training: :mod:`agents.training.background_eval`); ``checkpoint_freq`` (env steps);
* ``preset`` (PPO: ``fast`` or ``zoo``, :mod:`agents.training.presets`),
  ``stagger_episodes`` (the first episodes cut at staggered lengths, native VecEnv) and
  ``adaptive_lr`` (null, or ``{target_kl, min_lr, max_lr}``: the KL-adaptive learning
  rate).

PPO's defaults are the ``fast`` preset (64 envs × 64 steps, KL-adaptive learning rate,
400k steps; 1 M on DuckSwim-v2); ``preset: zoo`` gives rl-baselines3-zoo's PPO Swimmer
settings, the defaults before (4 envs × 1024 steps, gamma 0.9999, 1 M steps).

Its resolution (:func:`resolve_config`): the algorithm's defaults < the env's
(:func:`task_defaults`) < a YAML file < overrides < ``a.b=v`` assignments.
"""

from __future__ import annotations

import copy
import math
import os
import re
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

import duck_env
from agents.training.presets import DEFAULT_PRESET, VERSION_BUDGETS
from agents.training.presets import preset as preset_fragment
from agents.training.run_files import MODEL_FILE
from agents.training.settings import (
    as_number,
    build_env_kwargs,
    numbers_in,
    parse_assignment,
    set_path,
)

COMMON_DEFAULTS: dict[str, Any] = {
    "env_id": duck_env.ENV_ID,
    "total_timesteps": 1_000_000,
    "seed": 0,
    "n_envs": 4,
    "vec_env": "native",
    "torch_threads": 1,
    "device": "cpu",
    "clock_period": None,
    "normalize": {"norm_obs": True, "norm_reward": True, "clip_obs": 10.0, "clip_reward": 10.0},
    "env_kwargs": {},
    # background: evaluate in a worker process while training goes on
    # (agents.training.background_eval; the same evaluations, sooner)
    "eval": {"freq": 20_000, "episodes": 3, "final_episodes": 10, "background": False},
    "checkpoint_freq": 50_000,
    # warm start: a policy folder (model.zip + vecnormalize.pkl) whose weights and
    # observation statistics the run starts from (rl-zoo's --trained-agent); null: fresh
    "init_from": None,
    # cut the envs' first episodes at staggered lengths (native VecEnv only)
    "stagger_episodes": False,
    # null, or {target_kl, min_lr, max_lr}: rsl_rl's KL-adaptive learning rate (PPO)
    "adaptive_lr": None,
    "preset": None,  # PPO: the preset the defaults came from
    # null, or {distance: m, wall_s: s}: stop at the first evaluation past either
    "stop": None,
    # null, or {<task weight>: {start: w0, steps: [a, b]}}: on the training env only, the
    # weight goes linearly from w0 at env step a to the env's own value at step b
    "curriculum": None,
}

ALGO_DEFAULTS: dict[str, dict[str, Any]] = {
    # PPO's defaults are a preset's (agents.training.presets: fast by default, or zoo)
    "ppo": {},
    # SB3/zoo SAC MuJoCo settings (zoo's Swimmer SAC also uses gamma 0.9999). One gradient
    # step per env step makes SAC ~10x slower per step than PPO on CPU.
    "sac": {
        "hyperparams": {
            "policy": "MlpPolicy",
            "learning_rate": 3e-4,
            "buffer_size": 300_000,
            "learning_starts": 10_000,
            "batch_size": 256,
            "gamma": 0.9999,
            "tau": 0.005,
            "train_freq": 1,
            "gradient_steps": 1,
        },
        "checkpoint_freq": 25_000,
    },
    # rl-baselines3-zoo's TD3 MuJoCo settings (Gaussian exploration noise of std 0.1 on
    # the [-1, 1] actions, 400-300 networks), with SAC's gamma and buffer here
    "td3": {
        "hyperparams": {
            "policy": "MlpPolicy",
            "learning_rate": 1e-3,
            "buffer_size": 300_000,
            "learning_starts": 10_000,
            "batch_size": 256,
            "gamma": 0.9999,
            "train_freq": 1,
            "gradient_steps": 1,
            "action_noise_std": 0.1,
            "policy_kwargs": {"net_arch": [400, 300]},
        },
        "checkpoint_freq": 25_000,
    },
}


def _merge(base: dict, override: dict) -> dict:
    """Recursive dict merge (override wins); returns a new dict."""
    out = copy.deepcopy(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def default_config(algo: str = "ppo", preset: str | None = None) -> dict[str, Any]:
    """The full default config of ``algo`` (``ppo``, ``sac`` or ``td3``); PPO's from ``preset``
    (:data:`agents.training.presets.PRESETS`, default ``fast``)."""
    algo = algo.lower()
    if algo not in ALGO_DEFAULTS:
        raise ValueError(f"algo={algo!r} is not one of {sorted(ALGO_DEFAULTS)}")
    config = _merge({"algo": algo, **COMMON_DEFAULTS}, ALGO_DEFAULTS[algo])
    if algo == "ppo":
        name = preset or DEFAULT_PRESET
        config = _merge(config, {**preset_fragment(name), "preset": name})
    elif preset is not None:
        raise ValueError(f"preset={preset!r}: presets are PPO settings, not {algo}'s")
    return config


def task_defaults(env_id: str, algo_defaults: dict[str, Any]) -> dict[str, Any]:
    """The env's own defaults, as the zoo keeps hyperparameters per env: its task's
    training hints (:meth:`duck_env.tasks.Task.training_hyperparams`; on the heading and
    waypoint tasks, whose rewards are dense and episodes long, a 2-s horizon, gamma 0.99,
    learns in 1 M steps where the forward task's 0.9999 did not: docs/tasks.md), those
    the algorithm takes; and the PPO preset's budget on the env's vehicle where it has one
    of its own (:data:`agents.training.presets.VERSION_BUDGETS`). None for an env that is
    not duck_env's."""
    try:
        task = duck_env.task_of(env_id)
    except (gym.error.Error, AttributeError):
        return {}
    hints = {key: value for key, value in task.training_hyperparams().items()
             if key in algo_defaults.get("hyperparams", {})}
    defaults: dict[str, Any] = {"hyperparams": hints} if hints else {}
    budget = VERSION_BUDGETS.get(algo_defaults.get("preset"), {}).get(
        duck_env.version_of(env_id).number)
    if budget is not None:
        defaults["total_timesteps"] = budget
    return defaults


def resolve_config(
    algo: str | None = None,
    yaml_path: str | os.PathLike | None = None,
    overrides: dict[str, Any] | None = None,
    assignments: list[str] | None = None,
    preset: str | None = None,
) -> dict[str, Any]:
    """Defaults of the algorithm (PPO: of ``preset``, else the file's or the overrides'
    ``preset``, else ``fast``) < the env's (:func:`task_defaults`) < YAML file <
    ``overrides`` (nested dict) < ``a.b=v``."""
    file_cfg: dict[str, Any] = {}
    if yaml_path is not None:
        file_cfg = yaml.safe_load(Path(yaml_path).read_text()) or {}
        if not isinstance(file_cfg, dict):
            raise ValueError(f"{yaml_path}: expected a mapping at the top level")
        file_cfg = numbers_in(file_cfg)  # 1e-3 is a string to YAML 1.1
    chosen = algo or file_cfg.get("algo") or "ppo"
    if "command" in file_cfg and "preset" not in file_cfg and chosen.lower() == "ppo":
        # a run's config.yaml written before presets existed: it trained on the zoo's
        file_cfg["preset"] = "zoo"
    preset = preset or (overrides or {}).get("preset") or file_cfg.get("preset")
    config = default_config(chosen, preset)
    # the env's own defaults (as the zoo keeps hyperparameters per env), below the file's
    env_id = (overrides or {}).get("env_id") or file_cfg.get("env_id") or config["env_id"]
    config = _merge(config, task_defaults(env_id, config))
    config = _merge(config, file_cfg)
    config["algo"] = chosen.lower()
    config = _merge(config, overrides or {})
    for text in assignments or []:
        path, value = parse_assignment(text)
        set_path(config, path, value)
    validate_config(config)
    return config


def validate_config(config: dict[str, Any], *, starting: bool = True) -> None:
    """``ValueError`` naming the first invalid setting; ``starting``: the run starts now
    (its ``init_from`` folder must then exist; a resumed run no longer needs it)."""
    if config["algo"] not in ALGO_DEFAULTS:
        raise ValueError(f"algo={config['algo']!r} is not one of {sorted(ALGO_DEFAULTS)}")
    for key in ("total_timesteps", "n_envs", "checkpoint_freq"):
        if not (isinstance(config[key], int) and config[key] >= 1):
            raise ValueError(f"{key} must be an integer >= 1, got {config[key]!r}")
    if config["vec_env"] not in ("subproc", "dummy", "native"):
        raise ValueError(
            f"vec_env must be 'subproc', 'dummy' or 'native', got {config['vec_env']!r}"
        )
    validate_eval(config["eval"])
    stagger = config.get("stagger_episodes", False)  # a run from before it has none
    if not isinstance(stagger, bool):
        raise ValueError(f"stagger_episodes must be true or false, got {stagger!r}")
    if stagger and (config["vec_env"] != "native" or config.get("clock_period") is not None):
        raise ValueError(f"stagger_episodes needs the native VecEnv (vec_env 'native', no "
                         f"clock_period), got vec_env {config['vec_env']!r}, clock_period "
                         f"{config.get('clock_period')!r}: set stagger_episodes=false")
    adaptive = config.get("adaptive_lr")
    if adaptive is not None:
        if config["algo"] != "ppo" or not isinstance(adaptive, dict):
            raise ValueError(f"adaptive_lr must be null or, for PPO, a mapping of target_kl, "
                             f"min_lr, max_lr; got {adaptive!r}")
        check_known_keys("adaptive_lr", adaptive, ("target_kl", "min_lr", "max_lr", "factor"))
    stop = config.get("stop")
    if stop is not None and not (isinstance(stop, dict) and set(stop) <= {"distance", "wall_s"}):
        raise ValueError(f"stop must be null or a mapping of distance (m) and wall_s (s), "
                         f"got {stop!r}")
    validate_curriculum(config.get("curriculum"))
    period = config.get("clock_period")
    if period is not None and not (isinstance(period, (int, float)) and period > 0):
        raise ValueError(f"clock_period must be null or > 0, got {period!r}")
    if not duck_env.is_duck_env(config["env_id"]):
        raise ValueError(f"env_id must be a registered duck_env env (one of "
                         f"{list(duck_env.ENV_IDS)}, or one of duck_env.register_task), got "
                         f"{config['env_id']!r}")
    build_env_kwargs(config["env_kwargs"])  # raises on unknown DuckConfig fields
    init_from = config.get("init_from")
    if starting and init_from is not None and not (Path(init_from) / MODEL_FILE).exists():
        raise ValueError(f"init_from must be a policy folder holding {MODEL_FILE}, got "
                         f"{init_from!r}")


def check_known_keys(name: str, section: dict[str, Any], allowed: tuple[str, ...]) -> None:
    """``ValueError`` naming the keys of config section ``name`` that are not ``allowed``."""
    unknown = set(section) - set(allowed)
    if unknown:
        raise ValueError(f"{name}: unknown keys {sorted(unknown)} (allowed: "
                         f"{', '.join(allowed)})")


def validate_eval(section: Any) -> None:
    """``ValueError`` naming the first invalid entry of the ``eval`` section."""
    if not isinstance(section, dict):
        raise ValueError(f"eval must be a mapping of freq, episodes, final_episodes, "
                         f"background; got {section!r}")
    check_known_keys("eval", section, ("freq", "episodes", "final_episodes", "background"))
    for key in ("freq", "episodes", "final_episodes"):
        value = section.get(key)
        if value is not None and not (isinstance(value, int) and not isinstance(value, bool)
                                      and value >= 1):
            raise ValueError(f"eval.{key} must be an integer >= 1, got {value!r}")
    # a run from before it has none
    if not isinstance(section.get("background", False), bool):
        raise ValueError(f"eval.background must be true or false, got "
                         f"{section['background']!r}")


def validate_curriculum(curriculum: Any) -> None:
    """``ValueError`` naming the first bad entry of a ``curriculum`` setting."""
    if curriculum is None:
        return
    if not isinstance(curriculum, dict) or not curriculum:
        raise ValueError(f"curriculum must be null or a mapping of task weights to "
                         f"{{start, steps}}, got {curriculum!r}")
    for name, item in curriculum.items():
        where = f"curriculum.{name}"
        if not str(name).endswith("_weight"):
            raise ValueError(f"{where}: not a task reward weight (a *_weight setting)")
        if not isinstance(item, dict) or set(item) != {"start", "steps"}:
            raise ValueError(f"{where} must be a mapping of start and steps, got {item!r}")
        start, steps = as_number(item["start"]), item["steps"]
        if not (isinstance(start, (int, float)) and math.isfinite(start)):
            raise ValueError(f"{where}.start must be a finite number, got {item['start']!r}")
        if not (isinstance(steps, (list, tuple)) and len(steps) == 2
                and all(isinstance(s, int) and s >= 0 for s in steps) and steps[0] <= steps[1]):
            raise ValueError(f"{where}.steps must be two env-step counts 0 <= a <= b, got "
                             f"{steps!r}")


def learning_rate_schedule(value: Any) -> Any:
    """A learning rate (number) or ``lin_<initial>`` (linear decay to 0) as SB3 takes it."""
    value = as_number(value)  # a YAML file's 3e-4 arrives as a string
    if isinstance(value, str):
        match = re.fullmatch(r"lin_([0-9.eE+-]+)", value)
        if not match:
            raise ValueError(f"learning-rate schedule {value!r}: use a number or lin_<initial>")
        initial = float(match.group(1))
        return lambda progress_remaining: progress_remaining * initial
    return value


def algo_kwargs(config: dict[str, Any], action_dim: int | None = None) -> dict[str, Any]:
    """``PPO``/``SAC``/``TD3`` keyword arguments from ``config["hyperparams"]``;
    ``action_noise_std`` (TD3, SAC) becomes SB3's ``NormalActionNoise`` over ``action_dim``
    actions."""
    import torch

    kwargs = copy.deepcopy(config["hyperparams"])
    if "action_noise_std" in kwargs:
        std = float(as_number(kwargs.pop("action_noise_std")))
        if not (std >= 0 and isinstance(action_dim, int) and action_dim >= 1):
            raise ValueError(f"action_noise_std must be >= 0 (got {std!r}) and needs the "
                             f"action size (got {action_dim!r})")
        if std > 0:
            from stable_baselines3.common.noise import NormalActionNoise

            kwargs["action_noise"] = NormalActionNoise(np.zeros(action_dim),
                                                       np.full(action_dim, std))
    for key in ("learning_rate", "clip_range"):
        if key in kwargs:
            kwargs[key] = learning_rate_schedule(kwargs[key])
    policy_kwargs = kwargs.get("policy_kwargs")
    if isinstance(policy_kwargs, str):
        policy_kwargs = yaml.safe_load(policy_kwargs)
    if isinstance(policy_kwargs, dict) and isinstance(policy_kwargs.get("activation_fn"), str):
        name = policy_kwargs["activation_fn"]
        activations = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU, "elu": torch.nn.ELU,
                       "leaky_relu": torch.nn.LeakyReLU, "silu": torch.nn.SiLU}
        if name.lower() not in activations:
            raise ValueError(f"activation_fn={name!r} is not one of {sorted(activations)}")
        policy_kwargs = {**policy_kwargs, "activation_fn": activations[name.lower()]}
    if policy_kwargs is not None:
        kwargs["policy_kwargs"] = policy_kwargs
    return kwargs


def default_run_dir(config: dict[str, Any], root: str | os.PathLike = "runs") -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    name = config["env_id"].split("/")[-1].lower().replace("-", "_")  # duckswim_v1, ...
    return Path(root) / f"{config['algo']}_{name}_seed{config['seed']}_{stamp}"
