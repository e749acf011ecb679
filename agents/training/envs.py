"""The VecEnvs of a duck-train run (``config["vec_env"]``).

The 4 envs run in the batched native vector env (``vec_env: native``) by default: the
same MDP as a ``DummyVecEnv`` of single envs bit for bit (a full 1 M-step run gave
identical policy weights either way, on the NumPy backend). ``vec_env: dummy`` steps
single envs in this process.
``vec_env: subproc`` (``--vec-env subproc``) uses worker processes, with
``torch_threads`` (1) torch threads and one BLAS thread in each, for machines with more
cores or slower env steps.
"""

from __future__ import annotations

import os
from functools import partial
from typing import Any

import duck_env
from agents.training.settings import build_env_kwargs


def _make_env(env_id: str, env_kwargs: dict[str, Any], clock_period: float | None,
              torch_threads: int):
    """One monitored env (called in the worker process of a SubprocVecEnv)."""
    import torch
    from stable_baselines3.common.monitor import Monitor

    from agents.policies.wrappers import ClockObservation

    torch.set_num_threads(torch_threads)
    env = duck_env.make(env_id, **build_env_kwargs(env_kwargs, single=True))
    if clock_period is not None:
        env = ClockObservation(env, clock_period)
    return Monitor(env)


def vec_env_kind(config: dict[str, Any]) -> str:
    """The VecEnv kind a run uses: ``config["vec_env"]``, except that the clock wrapper
    (a per-env Gymnasium wrapper) needs single envs, so ``native`` becomes ``dummy``."""
    if config["vec_env"] == "native" and config.get("clock_period") is not None:
        return "dummy"
    return config["vec_env"]


def make_vec_env(config: dict[str, Any], n_envs: int | None = None, kind: str | None = None,
                 *, stagger: bool = False):
    """The (un-normalized) VecEnv of ``config``: ``n_envs`` workers of ``kind``;
    ``stagger``: the native envs' first episodes cut at staggered lengths (training)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    n_envs = config["n_envs"] if n_envs is None else n_envs
    kind = vec_env_kind(config) if kind is None else kind
    thunk = partial(_make_env, config["env_id"], config["env_kwargs"],
                    config.get("clock_period"), config["torch_threads"])
    if kind == "native":
        # All vehicles in one DuckSwimVectorEnv: one vectorized hydrodynamics pass.
        from stable_baselines3.common.vec_env import VecMonitor

        from agents.training.native_vec_env import DuckSwimSB3VecEnv

        return VecMonitor(DuckSwimSB3VecEnv(n_envs, env_id=config["env_id"],
                                            stagger_episodes=stagger,
                                            **build_env_kwargs(config["env_kwargs"])))
    if kind == "subproc" and n_envs > 1:
        # One BLAS/OpenMP thread per worker: NumPy's small matrix ops oversubscribe 2 cores.
        for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(var, "1")
        return SubprocVecEnv([thunk] * n_envs)
    return DummyVecEnv([thunk] * n_envs)


def normalize_kwargs(config: dict[str, Any]) -> dict[str, Any] | None:
    """``VecNormalize`` arguments of the run (``config["normalize"]``, its ``gamma`` the
    algorithm's), or None when it normalizes neither observations nor rewards."""
    norm = dict(config["normalize"] or {})
    if not (norm.get("norm_obs") or norm.get("norm_reward")):
        return None
    gamma = config["hyperparams"].get("gamma")
    if gamma is not None:
        norm["gamma"] = gamma
    return norm


def eval_config(config: dict[str, Any]) -> dict[str, Any]:
    """``config`` for the evaluation env: on the native VecEnv its few vehicles run on one
    kernel thread (measured: 1,500 steps of 3 vehicles took 0.99 s on one, 1.15 s on two)."""
    if vec_env_kind(config) != "native" or "num_threads" in config["env_kwargs"]:
        return config
    return {**config, "env_kwargs": {**config["env_kwargs"], "num_threads": 1}}


def make_eval_env(config: dict[str, Any]):
    """The evaluation VecEnv of a run, seeded ``seed + 10_000`` once (later evaluations
    go on from its RNG). SB3 syncs VecNormalize statistics along identical wrapper chains,
    so it is of the training env's kind when that adds a VecMonitor (native): its
    ``eval.episodes`` vehicles then run side by side, one kernel call and one policy call
    per step for all of them. Normalized runs get a ``VecNormalize`` that never updates
    its statistics (they are the training env's, copied in before each evaluation)."""
    from stable_baselines3.common.vec_env import VecNormalize

    kind = "native" if vec_env_kind(config) == "native" else "dummy"
    env = make_vec_env(eval_config(config), kind=kind,
                       n_envs=config["eval"]["episodes"] if kind == "native" else 1)
    env.seed(config["seed"] + 10_000)
    norm = normalize_kwargs(config)
    if norm is not None:
        env = VecNormalize(env, training=False, **{**norm, "norm_reward": False})
    return env
