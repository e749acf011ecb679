"""Native vector env of ``DuckSwim-v0``: N vehicles stepped together by one batched stepper.

``gymnasium.make_vec("duck_env/DuckSwim-v0", num_envs=N,
vectorization_mode="vector_entry_point")`` returns it. A control step of all N vehicles
is one call into the compiled kernel (:mod:`duck_env.kernel`; on the NumPy fallback, one
vectorized hydrodynamics pass per substep), and observations, rewards and info are
computed from contiguous arrays. With the same seeds and actions it reproduces N single
``DuckSwimEnv``s on the same backend bit for bit (same physics code, same order of random
draws); Gymnasium 1.x next-step autoreset; ``info`` in Gymnasium's vector form.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from duck_env.batch import BatchDuckSim
from duck_env.config import DuckConfig
from duck_env.diagnostics import recorded_diagnostics
from duck_env.envs.duck_swim import (
    check_energy_cost_weight,
    check_env_arguments,
    control_frame_skip,
    energy_cost,
    episode_over,
    noisy_start,
    reward_terms,
)
from duck_env.observation import observation, observation_space, observation_structure
from duck_env.servo import electrical_power


class DuckSwimVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`~duck_env.envs.duck_swim.DuckSwimEnv` in one process.

    Arguments are those of ``DuckSwimEnv`` (``render_mode`` is not supported), plus
    ``num_envs``, ``num_threads`` (threads of the compiled kernel; default: the CPUs this
    process may use, at most ``num_envs``) and ``backend`` (``"auto"``, ``"c"`` or
    ``"numpy"``; default ``DUCK_ENV_BACKEND``). Actions are (num_envs, 2); observations
    (num_envs, 18 or 21).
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
        **_: Any,
    ):
        if render_mode is not None:
            raise ValueError("render_mode is not supported by the native vector env; use "
                             "vectorization_mode='sync' or render a single DuckSwimEnv")
        config = DuckConfig.v0() if config is None else config
        check_env_arguments(config, frame_skip, episode_seconds, reset_noise_scale,
                            forward_reward_weight, ctrl_cost_weight)
        if num_threads is None:
            num_threads = min(available_cpus(), int(num_envs)) if num_envs >= 1 else 1
        self.batch = BatchDuckSim(config, num_envs, num_threads=num_threads, backend=backend)
        self.config, self.num_envs = config, int(num_envs)
        self.frame_skip, self.episode_seconds = int(frame_skip), float(episode_seconds)
        self._forward_reward_weight = forward_reward_weight
        self._ctrl_cost_weight = ctrl_cost_weight
        self._reset_noise_scale = reset_noise_scale
        self._include_position = not exclude_current_positions_from_observation
        self.render_mode = None
        self.single_observation_space = observation_space(self._include_position,
                                                          self.episode_seconds)
        self.single_action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_structure = observation_structure(self._include_position)
        self._rngs = [seeding.np_random()[0] for _ in range(self.num_envs)]
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._last_obs = np.zeros((self.num_envs,) + self.single_observation_space.shape)

    @property
    def dt(self) -> float:
        """Control step (s): ``frame_skip`` × ``config.timestep``."""
        return self.config.timestep * self.frame_skip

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
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed list has {len(seeds)} entries, num_envs={self.num_envs}")
        for i, s in enumerate(seeds):
            if s is not None:
                self._rngs[i] = seeding.np_random(s)[0]
            self._reset_one(i)
        self._autoreset[:] = False
        obs = self._observe()
        self._last_obs[:] = obs
        zeros = np.zeros(self.num_envs)
        info = self._info(np.zeros((self.num_envs, 2)), zeros, zeros, zeros)
        if self.version >= 1:
            mask = np.ones(self.num_envs, bool)
            info.update(reward_energy=zeros, _reward_energy=mask,
                        electrical_power=np.zeros((self.num_envs, 2)), _electrical_power=mask)
        return obs, info

    def reset_at(self, ids: np.ndarray) -> np.ndarray:
        """Reset sub-envs ``ids`` now (same-step autoreset, as SB3 expects) and return the
        whole batch's observations; their pending next-step autoreset is cancelled."""
        for i in ids:
            self._reset_one(i)
        self._autoreset[ids] = False
        obs = self._observe()
        self._last_obs[ids] = obs[ids]
        return obs

    def _reset_one(self, i: int) -> None:
        batch = self.batch
        self.batch.reset(i, *noisy_start(self.config, batch.index, batch.rest_qpos(),
                                         batch.model.nv, self._reset_noise_scale, self._rngs[i]))

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        actions = check_actions(actions, self.num_envs)
        batch, ix, out = self.batch, self.batch.index, self.batch.outputs
        resetting = np.flatnonzero(self._autoreset)
        for i in resetting:
            self._reset_one(i)
        running = np.flatnonzero(~self._autoreset)
        x_before = out.xpos[:, ix.hull_body, 0].copy()
        batch.advance(None if len(running) == self.num_envs else running, self.frame_skip,
                      actions)
        power = out.power_sum / np.maximum(out.completed, 1)[:, None]
        obs = self._observe()
        diverged = out.diverged.astype(bool)
        obs[diverged] = self._last_obs[diverged]
        x_velocity = np.zeros(self.num_envs)
        moved = (out.xpos[running, ix.hull_body, 0] - x_before[running]) / self.dt
        x_velocity[running] = np.where(diverged[running], 0.0, moved)
        forward, ctrl_cost = reward_terms(x_velocity, actions, self._forward_reward_weight,
                                          self._ctrl_cost_weight)
        ctrl_cost[resetting] = 0.0
        rewards = forward - ctrl_cost
        if self.version >= 1:
            drawn = electrical_power(
                out.command_torque_sum / np.maximum(out.completed, 1)[:, None], power,
                self.config.mechanism)
            drawn[resetting] = 0.0
            energy = energy_cost(drawn, self._energy_cost_weight)
            rewards = rewards - energy
        terminated = diverged & ~self._autoreset
        truncated = episode_over(out.time, self.episode_seconds, self.config.timestep)
        truncated &= ~terminated
        truncated[resetting] = False
        info = self._info(power, forward, ctrl_cost, x_velocity)
        if self.version >= 1:
            mask = np.ones(self.num_envs, bool)
            info.update(reward_energy=-energy, _reward_energy=mask, electrical_power=drawn,
                        _electrical_power=mask)
        self._last_obs[:] = obs
        self._autoreset = terminated | truncated
        return obs, rewards, terminated, truncated, info

    def _observe(self) -> np.ndarray:
        out = self.batch.outputs
        return observation(self.batch.index, out.qpos, out.qvel, out.xpos, out.xmat,
                           self._include_position)

    def _info(self, power, forward, ctrl_cost, x_velocity) -> dict[str, Any]:
        ix, n, out = self.batch.index, self.num_envs, self.batch.outputs
        info = {
            "time": out.time.copy(),
            "x_position": out.xpos[:, ix.hull_body, 0].copy(),
            "y_position": out.xpos[:, ix.hull_body, 1].copy(),
            "x_velocity": np.asarray(x_velocity, dtype=np.float64),
            "reward_forward": np.asarray(forward, dtype=np.float64),
            "reward_ctrl": -np.asarray(ctrl_cost, dtype=np.float64),
            "diverged": out.diverged.astype(bool),
            "power": power,
            # forces read 0 for a sub-env reset this step or diverged: the stepper's rule
            **recorded_diagnostics(out, ix, version=self.version),
        }
        mask = np.ones(n, dtype=bool)
        return {**info, **{f"_{key}": mask for key in info}}


def check_actions(actions: np.ndarray, num_envs: int) -> np.ndarray:
    """Actions as float64 (num_envs, 2) clipped to [-1, 1]; ``ValueError`` naming the
    first sub-env whose action is NaN or inf, or if misshaped."""
    actions = np.asarray(actions, dtype=np.float64)
    if actions.size != 2 * num_envs:
        raise ValueError(f"actions must have shape ({num_envs}, 2), got {actions.shape}")
    actions = actions.reshape(num_envs, 2)
    finite = np.isfinite(actions).all(axis=1)
    if not finite.all():
        i = int(np.flatnonzero(~finite)[0])
        raise ValueError(f"actions[{i}] must be finite (allowed range [-1, 1]), got "
                         f"{actions[i]}")
    return np.clip(actions, -1.0, 1.0)


def available_cpus() -> int:
    """CPUs this process may use: its affinity mask, capped by the cgroup v2 CPU quotas
    of its cgroup and the cgroups above it (containers often limit CPU time without
    hiding the cores). cgroup v1 quotas are not read."""
    try:
        count = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        count = os.cpu_count() or 1
    for quota in _cgroup_cpu_quotas():
        count = min(count, max(1, math.ceil(quota)))
    return count


def _cgroup_cpu_quotas(root: Path = Path("/sys/fs/cgroup"),
                       membership: Path = Path("/proc/self/cgroup")) -> list[float]:
    """CPU quotas (in CPUs) on the path from this process's cgroup v2 to the root."""
    try:
        lines = membership.read_text().splitlines()
        own = next(line.split("::", 1)[1] for line in lines if line.startswith("0::"))
    except (OSError, StopIteration):
        own = "/"
    folder, quotas = root / own.lstrip("/"), []
    while True:
        try:
            limit, period = (folder / "cpu.max").read_text().split()[:2]
            if limit != "max":
                quotas.append(int(limit) / int(period))
        except (OSError, ValueError):
            pass
        if folder == root or root not in folder.parents:
            return quotas
        folder = folder.parent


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
        **kwargs: Any,
    ):
        config = DuckConfig() if config is None else config
        if frame_skip is None:
            frame_skip = control_frame_skip(config)
        super().__init__(num_envs, config, frame_skip, episode_seconds, forward_reward_weight,
                         ctrl_cost_weight, reset_noise_scale,
                         exclude_current_positions_from_observation, render_mode, num_threads,
                         backend, **kwargs)
        self._energy_cost_weight = check_energy_cost_weight(energy_cost_weight)
