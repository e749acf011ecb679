"""Native vector env of ``DuckSwim-v0``: N vehicles stepped together by one batched stepper.

``gymnasium.make_vec("duck_env/DuckSwim-v0", num_envs=N,
vectorization_mode="vector_entry_point")`` returns it. A control step of all N vehicles
is one call into the compiled kernel (:mod:`duck_env.physics.kernel`; on the NumPy fallback, one
vectorized hydrodynamics pass per substep), and observations, rewards and info are
computed from contiguous arrays. With the same seeds and actions it reproduces N single
``DuckSwimEnv``s on the same backend bit for bit (same physics code, same order of random
draws); Gymnasium 1.x autoreset (next-step by default, same-step or disabled on
request); ``info`` in Gymnasium's vector form.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from duck_env.envs.episode import EpisodeCore, EpisodeViews
from duck_env.envs.guard import CallGuard
from duck_env.envs.options import V0, V1, V2, EnvOptions, EnvVersion
from duck_env.simulation.batch import BatchDuckSim
from duck_env.simulation.cpus import available_cpus
from duck_env.vehicle.config import DuckConfig


class DuckSwimVectorEnv(EpisodeViews, VectorEnv):
    """``num_envs`` copies of :class:`~duck_env.envs.duck_swim.DuckSwimEnv` in one process.

    Options are those of ``DuckSwimEnv`` (:class:`~duck_env.envs.options.EnvOptions`;
    ``render_mode`` must be ``None``; ``width``, ``height`` and ``camera_name`` are
    accepted for the same call to work on both, and unused), plus ``num_envs``,
    ``num_threads`` (threads of the compiled kernel; default: the CPUs this process may
    use, at most ``num_envs``), ``configs`` (a vehicle per sub-env: ``num_envs``
    :class:`~duck_env.vehicle.config.DuckConfig` or dicts of their fields, in place of
    ``config``; they may differ in any coefficient, stop softness, servo constant or mass,
    not in structure, step, water or fin mode:
    :func:`duck_env.simulation.batch.check_same_structure`; sub-env i then equals a single
    env of ``config=configs[i]``), ``max_episode_steps`` (what
    ``gymnasium.make_vec`` passes from the registry: the episode then also ends after that
    many steps, as ``TimeLimit`` does on the single env) and ``autoreset_mode``:
    ``NEXT_STEP`` (default: a finished sub-env resets on the next ``step``),
    ``SAME_STEP`` (it resets in the step that finished it, which returns the reset's
    observation and ``info`` rows, the finished ones under ``info["final_obs"]`` and
    ``info["final_info"]``, as Gymnasium's ``SyncVectorEnv`` does) or ``DISABLED`` (it never
    resets by itself: the caller resets it with ``reset(options={"reset_mask": mask})``,
    as TorchRL does). Any other argument raises ``TypeError``.
    Actions are (num_envs, 2); observations (num_envs, 18 or 21).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}
    version: EnvVersion = V0  # defaults, accepted options and info names of DuckSwim-v0

    def __init__(
        self,
        num_envs: int = 1,
        *,
        num_threads: int | None = None,
        configs: Sequence[DuckConfig | Mapping] | None = None,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **options: Any,
    ):
        if options.get("render_mode") is not None:
            raise ValueError("render_mode is not supported by the native vector env; use "
                             "vectorization_mode='sync' or render a single DuckSwimEnv")
        modes = tuple(AutoresetMode)
        if autoreset_mode not in modes + tuple(mode.value for mode in modes):
            raise ValueError(f"autoreset_mode must be one of {[m.value for m in modes]} "
                             f"(gymnasium.vector.AutoresetMode), got {autoreset_mode!r}")
        # per instance: Gymnasium (and TorchRL) read the mode from metadata
        self.metadata = {**self.metadata, "autoreset_mode": AutoresetMode(autoreset_mode)}
        vehicles = None
        if configs is not None:
            if options.get("config") is not None:
                raise ValueError("configs gives every sub-env's vehicle: pass no config beside it")
            if isinstance(configs, (str, Mapping)) or len(configs) != num_envs:
                raise ValueError(f"configs must be a sequence of num_envs={num_envs} vehicles "
                                 f"(DuckConfig or dicts of its fields), got {configs!r:.80}")
            vehicles = [EnvOptions.of(self.version, config=c).config for c in configs]
            options = {**options, "config": vehicles[0]}
        self.options = EnvOptions.of(self.version, **options)
        config = self.options.config
        if max_episode_steps is not None:
            if isinstance(max_episode_steps, bool) or not (
                    isinstance(max_episode_steps, (int, np.integer)) and max_episode_steps >= 1):
                raise ValueError(f"max_episode_steps must be an integer >= 1 or None, got "
                                 f"{max_episode_steps!r}")
            # Gymnasium's TimeLimit on the single env: whichever ends the episode first
            self.options = dataclasses.replace(self.options, episode_seconds=min(
                self.options.episode_seconds,
                max_episode_steps * self.options.frame_skip * config.timestep))
        if num_threads is None:
            num_threads = min(available_cpus(), int(num_envs)) if num_envs >= 1 else 1
        self.batch = BatchDuckSim(config if vehicles is None else None, num_envs,
                                  num_threads=num_threads, backend=self.options.backend,
                                  configs=vehicles)
        self.num_envs, self._frame_skip = int(num_envs), int(self.options.frame_skip)
        self._core = EpisodeCore(self.options, self.version, self.batch.stepper,
                                 self.batch.index, self.batch.rest_qpos(), self.batch.model.nv,
                                 self._advance, num_envs=self.num_envs,
                                 mechanisms=None if vehicles is None
                                 else [v.mechanism for v in vehicles])
        self.render_mode = None
        self.single_action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.single_observation_space = self._core.observation_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.observation_structure = self._core.observation_structure
        self._rngs = [seeding.np_random()[0] for _ in range(self.num_envs)]
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._guard = CallGuard(type(self).__name__)

    def _advance(self, ids: np.ndarray | None, actions: np.ndarray,
                 ) -> tuple[np.ndarray, np.ndarray, bool]:
        out = self.batch.outputs
        self.batch.advance(ids, self._frame_skip, actions)
        completed = np.maximum(out.completed, 1)[:, None]
        return completed, out.power_sum / completed, bool(np.count_nonzero(out.status))

    def close_extras(self, **kwargs: Any) -> None:
        """``close()``: later calls raise instead of stepping freed state."""
        if hasattr(self, "_guard"):  # (not if __init__ refused its arguments)
            self._guard.closed = True

    @property
    def autoreset_mode(self) -> AutoresetMode:
        """``NEXT_STEP``, ``SAME_STEP`` or ``DISABLED`` (also in ``metadata``, where
        Gymnasium reads it)."""
        return self.metadata["autoreset_mode"]

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """``name`` of a sub-env, once per sub-env (as SyncVectorEnv's ``get_attr``); the
        spaces are the single env's."""
        name = {"observation_space": "single_observation_space",
                "action_space": "single_action_space"}.get(name, name)
        if name == "config":  # each sub-env's own vehicle (they may differ: configs=)
            return tuple(vehicle.config for vehicle in self.batch.vehicles)
        return (getattr(self, name),) * self.num_envs

    # Gymnasium vector API ------------------------------------------------------------
    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        with self._guard("reset"):
            return self._reset(seed, reset_mask(options, self.num_envs))

    def _reset(self, seed: int | list[int | None] | None, mask: np.ndarray | None = None):
        """Reset every sub-env, or those of ``mask`` (num_envs,) bool (the others keep
        their state, and their seeds are ignored)."""
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed list has {len(seeds)} entries, num_envs={self.num_envs}")
        core, draws = self._core, {}
        for i, s in enumerate(seeds):
            if mask is not None and not mask[i]:
                continue
            if s is not None:
                self._rngs[i] = seeding.np_random(s)[0]
            draws[i] = core.reset_one(i, self._rngs[i])
        self._autoreset[slice(None) if mask is None else mask] = False
        obs = core.observe()
        if mask is not None:  # the sub-envs not reset keep their last observation
            obs = np.where(mask[:, None], obs, core.last_observation)
        core.keep(obs)
        info = self._with_masks(core.reset_info())
        if mask is not None:  # Gymnasium's form: the entries belong to the sub-envs reset
            info = {key: mask.copy() if key.startswith("_") else value
                    for key, value in info.items()}
        self._add_task_draws(info, draws)
        return obs, info

    def _add_task_draws(self, info: dict[str, Any], draws: dict[int, dict[str, float]]) -> None:
        """Put the task's reset draws of sub-envs ``draws`` (id -> its reset info) into
        ``info``, in Gymnasium's vector form (masked to those sub-envs)."""
        rows = list(draws)
        for key, first in next(iter(draws.values()), {}).items():
            info[key] = np.zeros((self.num_envs,) + np.shape(first))
            info[key][rows] = [draws[i][key] for i in rows]
            info[f"_{key}"] = np.isin(np.arange(self.num_envs), rows)

    def reset_at(self, ids: np.ndarray) -> np.ndarray:
        """Reset sub-envs ``ids`` now (same-step autoreset, as SB3 expects) and return the
        whole batch's observations; their pending next-step autoreset is cancelled."""
        with self._guard("reset_at"):
            return self._reset_at(ids)

    def _reset_at(self, ids: np.ndarray) -> np.ndarray:
        ids = np.asarray(ids)
        if ids.size and (not np.issubdtype(ids.dtype, np.integer) or ids.min() < 0
                         or ids.max() >= self.num_envs):
            raise IndexError(f"reset_at ids must be integers in [0, {self.num_envs - 1}], "
                             f"got {ids.tolist()}")
        core = self._core
        for i in ids:
            core.reset_one(i, self._rngs[i])
        self._autoreset[ids] = False
        obs = core.observe()
        last = core.last_observation.copy()
        last[ids] = obs[ids]
        core.keep(last)
        return obs

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        with self._guard("step"):
            return self._step(actions)

    def _step(self, actions: np.ndarray):
        actions = check_actions(actions, self.num_envs)
        resetting = np.flatnonzero(self._autoreset)
        draws = {i: self._core.reset_one(i, self._rngs[i]) for i in resetting}
        step = self._core.step(actions, self._autoreset.copy() if len(resetting) else None)
        info = self._with_masks(step.info)
        self._add_task_draws(info, draws)
        obs, finished = step.observation, step.terminated | step.truncated
        if self.autoreset_mode is AutoresetMode.SAME_STEP and finished.any():
            obs, info = self._reset_finished(np.flatnonzero(finished), obs, info)
            self._core.keep(obs)
        if self.autoreset_mode is AutoresetMode.NEXT_STEP:
            self._autoreset = finished
        return obs, step.rewards, step.terminated, step.truncated, info

    def _reset_finished(self, ids: np.ndarray, obs: np.ndarray, info: dict[str, Any],
                        ) -> tuple[np.ndarray, dict[str, Any]]:
        """Same-step autoreset of the sub-envs ``ids`` that this step finished: their
        rows of ``obs`` and ``info`` become their reset's, and their last ones go under
        ``final_obs`` and ``final_info``, in the layout Gymnasium's ``_add_info`` gives
        (what a ``SyncVectorEnv`` of single envs returns)."""
        finals: dict[str, Any] = {}
        for i in ids:
            last = {key: value[i].item() if value.ndim == 1 else value[i].copy()
                    for key, value in info.items() if not key.startswith("_")}
            finals = self._add_info(finals, {"final_obs": obs[i].copy(), "final_info": last}, i)
        draws = {i: self._core.reset_one(i, self._rngs[i]) for i in ids}
        start = self._core.observe()
        reset = self._core.reset_info()
        n = self.num_envs
        rows = np.zeros(n, dtype=bool)
        rows[ids] = True
        for key in [key for key in info if not key.startswith("_")]:
            value, where = info[key], rows.reshape((n,) + (1,) * (info[key].ndim - 1))
            if key in reset:
                info[key] = np.where(where, reset[key], value)
            else:  # a step entry the reset does not report: absent for those sub-envs
                info[key] = np.where(where, np.zeros_like(value), value)
                info[f"_{key}"] = info[f"_{key}"] & ~rows
        self._add_task_draws(info, draws)
        return np.where(rows[:, None], start, obs), {**info, **finals}

    def _with_masks(self, info: dict[str, Any]) -> dict[str, Any]:
        """``info`` in Gymnasium's vector form: every entry for every sub-env."""
        mask = np.ones(self.num_envs, dtype=bool)
        return {**info, **{f"_{key}": mask for key in info}}


def reset_mask(options: dict | None, num_envs: int) -> np.ndarray | None:
    """The ``reset_mask`` (num_envs,) bool of ``reset``'s ``options``, or ``None``;
    ``ValueError`` for a misshaped one or one that resets nothing."""
    if not options or options.get("reset_mask") is None:
        return None
    mask = np.asarray(options["reset_mask"])
    if mask.dtype != np.bool_ or mask.shape != (num_envs,):
        raise ValueError(f"options['reset_mask'] must be a bool array of shape ({num_envs},), "
                         f"got {mask.dtype} {mask.shape}")
    if not mask.any():
        raise ValueError("options['reset_mask'] must select at least one sub-env")
    return mask


def check_actions(actions: np.ndarray, num_envs: int) -> np.ndarray:
    """Actions as float64 (num_envs, 2) clipped to [-1, 1]; ``ValueError`` naming the
    first sub-env whose action is NaN or inf, or if misshaped."""
    try:
        actions = np.asarray(actions, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"actions must be real numbers of shape ({num_envs}, 2) (allowed "
                         f"range [-1, 1]), got {actions!r}") from None
    if actions.shape != (num_envs, 2):  # a transposed (2, N) batch would scramble sub-envs
        raise ValueError(f"actions must have shape ({num_envs}, 2), got {actions.shape}")
    finite = np.isfinite(actions).all(axis=1)
    if not finite.all():
        i = int(np.flatnonzero(~finite)[0])
        raise ValueError(f"actions[{i}] must be finite (allowed range [-1, 1]), got "
                         f"{actions[i]}")
    return np.clip(actions, -1.0, 1.0)


class DuckSwimV1VectorEnv(DuckSwimVectorEnv):
    """``num_envs`` copies of :class:`~duck_env.envs.duck_swim.DuckSwimV1Env` in one process
    (v1's defaults and ``info`` names; otherwise as :class:`DuckSwimVectorEnv`)."""

    version = V1


class DuckSwimV2VectorEnv(DuckSwimVectorEnv):
    """``num_envs`` copies of :class:`~duck_env.envs.duck_swim.DuckSwimV2Env` in one process
    (v2's defaults; otherwise as :class:`DuckSwimV1VectorEnv`)."""

    version = V2
