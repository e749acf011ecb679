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

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from duck_env.envs.duck_swim import (
    as_config,
    check_env_arguments,
    control_frame_skip,
    episode_over,
    noisy_start,
    v1_task,
)
from duck_env.envs.guard import CallGuard
from duck_env.envs.observation import observation_space, observation_structure
from duck_env.envs.readout import (
    Readout,
    mean_electrical_power,
    mean_power,
)
from duck_env.simulation.batch import BatchDuckSim
from duck_env.simulation.cpus import available_cpus
from duck_env.tasks import StepResult, SwimForward, Task, with_task_entries
from duck_env.vehicle.config import DuckConfig
from duck_env.vehicle.randomization import Randomization, episode_water, water_info


class DuckSwimVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`~duck_env.envs.duck_swim.DuckSwimEnv` in one process.

    Arguments are those of ``DuckSwimEnv`` (``render_mode`` must be ``None``; ``width``,
    ``height`` and ``camera_name`` are accepted for the same call to work on both, and
    unused), plus ``num_envs``, ``num_threads`` (threads of the compiled kernel; default:
    the CPUs this process may use, at most ``num_envs``), ``backend`` (``"auto"``, ``"c"``
    or ``"numpy"``; default ``DUCK_ENV_BACKEND``), ``max_episode_steps`` (what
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
    version = 0  # info keys and defaults of DuckSwim-v0

    def __init__(
        self,
        num_envs: int = 1,
        config: DuckConfig | None = None,
        frame_skip: int = 4,
        episode_seconds: float = 30.0,
        forward_reward_weight: float = 1.0,
        ctrl_cost_weight: float = 1e-3,
        reset_noise_scale: float = 0.01,
        exclude_current_positions_from_observation: bool = True,
        render_mode: str | None = None,
        num_threads: int | None = None,
        backend: str | None = None,
        width: int = 480,
        height: int = 480,
        camera_name: str | None = None,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
    ):
        if render_mode is not None:
            raise ValueError("render_mode is not supported by the native vector env; use "
                             "vectorization_mode='sync' or render a single DuckSwimEnv")
        modes = tuple(AutoresetMode)
        if autoreset_mode not in modes + tuple(mode.value for mode in modes):
            raise ValueError(f"autoreset_mode must be one of {[m.value for m in modes]} "
                             f"(gymnasium.vector.AutoresetMode), got {autoreset_mode!r}")
        # per instance: Gymnasium (and TorchRL) read the mode from metadata
        self.metadata = {**self.metadata, "autoreset_mode": AutoresetMode(autoreset_mode)}
        config = as_config(config, DuckConfig.v0)
        check_env_arguments(config, frame_skip, episode_seconds, reset_noise_scale)
        task = SwimForward(forward_reward_weight, ctrl_cost_weight)  # checks the weights
        if max_episode_steps is not None:
            if isinstance(max_episode_steps, bool) or not (
                    isinstance(max_episode_steps, (int, np.integer)) and max_episode_steps >= 1):
                raise ValueError(f"max_episode_steps must be an integer >= 1 or None, got "
                                 f"{max_episode_steps!r}")
            # Gymnasium's TimeLimit on the single env: whichever ends the episode first
            episode_seconds = min(episode_seconds,
                                  max_episode_steps * frame_skip * config.timestep)
        if num_threads is None:
            num_threads = min(available_cpus(), int(num_envs)) if num_envs >= 1 else 1
        self.batch = BatchDuckSim(config, num_envs, num_threads=num_threads, backend=backend)
        self.config, self.num_envs = config, int(num_envs)
        self.frame_skip, self.episode_seconds = int(frame_skip), float(episode_seconds)
        self._use_task(task)
        self.randomization: Randomization | None = None  # v1 takes randomize=...
        self.reset_noise_scale = reset_noise_scale
        self._include_position = not exclude_current_positions_from_observation
        self._readout = Readout(self.batch.outputs, self.batch.index, self.version,
                                self._include_position)
        self.render_mode = None
        self.single_action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._set_observation_space()
        self.observation_structure = observation_structure(self._include_position)
        self._rngs = [seeding.np_random()[0] for _ in range(self.num_envs)]
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._guard = CallGuard(type(self).__name__)

    @property
    def dt(self) -> float:
        """Control step (s): ``frame_skip`` × ``config.timestep``."""
        return self.config.timestep * self.frame_skip

    def _use_task(self, task: Task) -> None:
        self.task = task
        task.bind(self.num_envs)

    def _set_observation_space(self) -> None:
        self.single_observation_space = with_task_entries(
            observation_space(self._include_position, self.episode_seconds), self.task)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._last_obs = np.zeros((self.num_envs,) + self.single_observation_space.shape)

    def set_task_weights(self, **weights: float) -> None:
        """Change the task's reward weights (its ``*_weight`` fields, e.g.
        ``energy_cost_weight``) from the next step on, keeping its state: a reward
        curriculum. ``ValueError`` naming a weight the task does not have or refuses."""
        self.task = self.task.with_weights(**weights)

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
        task_infos = {}
        for i, s in enumerate(seeds):
            if mask is not None and not mask[i]:
                continue
            if s is not None:
                self._rngs[i] = seeding.np_random(s)[0]
            task_infos[i] = self._reset_one(i)
        rows = slice(None) if mask is None else mask
        self._autoreset[rows] = False
        obs = self._observe()
        if mask is not None:  # the sub-envs not reset keep their last observation
            obs = np.where(mask[:, None], obs, self._last_obs)
        self._last_obs[rows] = obs[rows]
        info = self._reset_info()
        if mask is not None:  # Gymnasium's form: the entries belong to the sub-envs reset
            info = {key: mask.copy() if key.startswith("_") else value
                    for key, value in info.items()}
        self._add_task_draws(info, task_infos)
        return obs, info

    def _reset_info(self) -> dict[str, Any]:
        """The ``info`` of a step that moved nothing and drew no power, read off the
        records as they are (what a reset reports; the last :meth:`_observe`'s reading)."""
        n = self.num_envs
        electrical = np.zeros((n, 2)) if self.version >= 1 else None
        step = self._step_result(np.zeros(n), np.zeros((n, 2)), electrical)
        _, terms = self.task.rewards(step)
        return self._info(np.zeros(n), np.zeros((n, 2)), {**terms, **self.task.info(step)},
                          electrical)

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
        for i in ids:
            self._reset_one(i)
        self._autoreset[ids] = False
        obs = self._observe()
        self._last_obs[ids] = obs[ids]
        return obs

    def _reset_one(self, i: int) -> dict[str, float]:
        """Reset sub-env ``i`` (the vehicle's draws, then the task's); the task's info."""
        batch, rng = self.batch, self._rngs[i]
        self.batch.reset(i, *noisy_start(self.config, batch.index, batch.rest_qpos(),
                                         batch.model.nv, self.reset_noise_scale, rng))
        water = episode_water(self.config, self.randomization, self.task, i, rng)
        batch.stepper.parameters[i] = water.row()
        task_info = self.task.reset(i, rng)
        if self.version >= 1:
            return {**water_info(water, self.config.rho), **task_info}
        return task_info

    def _step_result(self, x_velocity: np.ndarray, actions: np.ndarray,
                     electrical: np.ndarray | None,
                     y_velocity: np.ndarray | None = None) -> StepResult:
        return StepResult(x_velocity, actions, electrical, self.batch.outputs, self.batch.index,
                          np.zeros_like(x_velocity) if y_velocity is None else y_velocity,
                          self.dt)

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        with self._guard("step"):
            return self._step(actions)

    def _step(self, actions: np.ndarray):
        actions = check_actions(actions, self.num_envs)
        batch, ix, out = self.batch, self.batch.index, self.batch.outputs
        resetting = np.flatnonzero(self._autoreset)
        task_infos = {i: self._reset_one(i) for i in resetting}
        running = np.flatnonzero(~self._autoreset)
        xy_before = out.xpos[:, ix.hull_body, :2].copy()
        batch.advance(None if len(running) == self.num_envs else running, self.frame_skip,
                      actions)
        power = mean_power(out)
        obs = self._observe()
        diverged = out.status.astype(bool)
        # diverged vehicles are frozen in the state their failing substep started from;
        # one already outside the observation bounds (set by hand) keeps its last one
        broken = diverged & ~(np.abs(obs) <= self.single_observation_space.high).all(axis=1)
        obs[broken] = self._last_obs[broken]
        velocity = np.zeros((self.num_envs, 2))
        moved = (out.xpos[running, ix.hull_body, :2] - xy_before[running]) / self.dt
        velocity[running] = np.where(diverged[running, None], 0.0, moved)
        x_velocity = velocity[:, 0]
        electrical = mean_electrical_power(out, self.config.mechanism, power) \
            if self.version >= 1 else None
        if electrical is not None:
            electrical[resetting] = 0.0  # a sub-env reset in this call drew nothing
        step = self._step_result(x_velocity, actions, electrical, velocity[:, 1])
        rewards, terms = self.task.rewards(step)
        if len(resetting):  # Gymnasium's next-step autoreset: the reset step pays nothing
            rewards = rewards.copy()
            rewards[resetting] = 0.0
            terms = {name: np.where(self._autoreset, 0.0, value) for name, value in terms.items()}
        terms = {**terms, **self.task.info(step)}
        terminated = (diverged | self.task.terminated(step)) & ~self._autoreset
        truncated = episode_over(out.time, self.episode_seconds, self.config.timestep)
        truncated &= ~terminated
        truncated[resetting] = False
        info = self._info(x_velocity, power, terms, electrical, velocity[:, 1])
        self._add_task_draws(info, task_infos)
        finished = terminated | truncated
        if self.autoreset_mode is AutoresetMode.SAME_STEP and finished.any():
            obs, info = self._reset_finished(np.flatnonzero(finished), obs, info)
        self._last_obs[:] = obs
        if self.autoreset_mode is AutoresetMode.NEXT_STEP:
            self._autoreset = finished
        return obs, rewards, terminated, truncated, info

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
        draws = {i: self._reset_one(i) for i in ids}
        start = self._observe()
        reset = self._reset_info()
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

    def _observe(self) -> np.ndarray:
        out, ix = self.batch.outputs, self.batch.index
        # (kept for _info: the same gather holds the step's info entries)
        self._reading = self._readout.read()
        obs = self._reading.observation
        if self.task.observation_size:
            obs = np.concatenate([obs, self.task.observation(out, ix)], axis=-1)
        return obs

    def _info(self, x_velocity, power, terms, electrical, y_velocity=None) -> dict[str, Any]:
        info = self._readout.info(self._reading, x_velocity=x_velocity, power=power,
                                  terms=terms, electrical=electrical, y_velocity=y_velocity)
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

    version = 1

    def __init__(
        self,
        num_envs: int = 1,
        config: DuckConfig | None = None,
        frame_skip: int | None = None,
        episode_seconds: float = 30.0,
        forward_reward_weight: float = 1.0,
        ctrl_cost_weight: float = 1e-3,
        reset_noise_scale: float = 1e-3,
        exclude_current_positions_from_observation: bool = True,
        render_mode: str | None = None,
        num_threads: int | None = None,
        backend: str | None = None,
        energy_cost_weight: float = 0.0,
        task: Task | None = None,
        randomize: bool | dict | Randomization | None = None,
        **kwargs: Any,
    ):
        config = as_config(config, DuckConfig)
        if frame_skip is None:
            frame_skip = control_frame_skip(config)
        super().__init__(num_envs, config, frame_skip, episode_seconds, forward_reward_weight,
                         ctrl_cost_weight, reset_noise_scale,
                         exclude_current_positions_from_observation, render_mode, num_threads,
                         backend, **kwargs)
        self._use_task(v1_task(task, forward_reward_weight, ctrl_cost_weight,
                               energy_cost_weight))
        self.randomization = Randomization.of(randomize)
        self._set_observation_space()
