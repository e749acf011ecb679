"""Native vector env of ``DuckSwim-v0``: N vehicles, one vectorized hydrodynamics pass per substep.

``gymnasium.make_vec("duck_env/DuckSwim-v0", num_envs=N,
vectorization_mode="vector_entry_point")`` returns it. With the same seeds and actions
it reproduces N single ``DuckSwimEnv``s bit for bit (same physics code, same order of
random draws); Gymnasium 1.x next-step autoreset; ``info`` in Gymnasium's vector form.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from duck_env.batch import BatchDuckSim
from duck_env.config import DuckConfig
from duck_env.diagnostics import fin_thrust, hull_axial_drag, stop_torques
from duck_env.envs.duck_swim import check_action, check_env_arguments, noisy_start
from duck_env.observation import observation, observation_space, observation_structure


class DuckSwimVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`~duck_env.envs.duck_swim.DuckSwimEnv` in one process.

    Arguments are those of ``DuckSwimEnv`` (``render_mode`` is not supported), plus
    ``num_envs``. Actions are (num_envs, 2); observations (num_envs, 18 or 21).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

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
        **_: Any,
    ):
        if render_mode is not None:
            raise ValueError("render_mode is not supported by the native vector env; use "
                             "vectorization_mode='sync' or render a single DuckSwimEnv")
        config = DuckConfig() if config is None else config
        check_env_arguments(config, frame_skip, episode_seconds, reset_noise_scale,
                            forward_reward_weight, ctrl_cost_weight)
        self.batch = BatchDuckSim(config, num_envs)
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
        self.batch.last_ids = np.arange(0)  # no substep since these resets
        obs = self._observe()
        self._last_obs[:] = obs
        zeros = np.zeros(self.num_envs)
        return obs, self._info(np.zeros((self.num_envs, 2)), zeros, zeros, zeros)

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
        actions = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, -1)
        actions = np.stack([check_action(a) for a in actions])
        batch, ix = self.batch, self.batch.index
        resetting = np.flatnonzero(self._autoreset)
        for i in resetting:
            self._reset_one(i)
        running = np.flatnonzero(~self._autoreset)
        for i in running:
            batch.datas[i].ctrl[:] = actions[i]
        x_before = batch.stacked("xpos", running)[:, ix.hull_body, 0]
        energy = np.zeros((self.num_envs, 2))
        completed = np.zeros(self.num_envs)
        for _ in range(self.frame_skip):
            stepped = batch.step(running)
            completed[stepped] += 1
            for i in stepped:
                data = batch.datas[i]
                energy[i] += data.actuator_force[ix.actuators] * data.qvel[ix.shaft_dof]
        power = energy / np.maximum(completed, 1)[:, None]
        obs = self._observe()
        diverged = batch.diverged.copy()
        obs[diverged] = self._last_obs[diverged]
        x_after = batch.stacked("xpos", running)[:, ix.hull_body, 0]
        x_velocity = np.zeros(self.num_envs)
        x_velocity[running] = np.where(diverged[running], 0.0, (x_after - x_before) / self.dt)
        forward = self._forward_reward_weight * x_velocity
        ctrl_cost = self._ctrl_cost_weight * np.sum(np.square(actions), axis=1)
        ctrl_cost[resetting] = 0.0
        rewards = forward - ctrl_cost
        time = batch.stacked("time")
        terminated = diverged & ~self._autoreset
        truncated = (time >= self.episode_seconds - 0.5 * self.config.timestep) & ~terminated
        truncated[resetting] = False
        info = self._info(power, forward, ctrl_cost, x_velocity)
        self._last_obs[:] = obs
        self._autoreset = terminated | truncated
        return obs, rewards, terminated, truncated, info

    def _observe(self) -> np.ndarray:
        batch = self.batch
        return observation(batch.index, batch.stacked("qpos"), batch.stacked("qvel"),
                           batch.stacked("xpos"), batch.stacked("xmat"), self._include_position)

    def _info(self, power, forward, ctrl_cost, x_velocity) -> dict[str, Any]:
        batch, ix, n = self.batch, self.batch.index, self.num_envs
        qpos, xpos = batch.stacked("qpos"), batch.stacked("xpos")
        fin_force, hull_drag = np.zeros((n, 2)), np.zeros(n)
        fresh = [i for i in batch.last_ids if not batch.diverged[i]]
        if batch.last_hydro is not None and fresh:
            rows = np.searchsorted(batch.last_ids, fresh)
            state = _select(batch.last_hydro, rows)
            fin_force[fresh] = fin_thrust(batch.tables, ix, batch.stacked("xmat", fresh),
                                          batch.stacked("qacc", fresh), state)
            hull_drag[fresh] = hull_axial_drag(batch.tables, ix, state)
        bars, buffers = zip(*(stop_torques(batch.model, ix, d) for d in batch.datas), strict=True)
        bar, buffer = np.array(bars), np.array(buffers)
        info = {
            "time": batch.stacked("time"),
            "x_position": xpos[:, ix.hull_body, 0],
            "y_position": xpos[:, ix.hull_body, 1],
            "x_velocity": np.asarray(x_velocity, dtype=np.float64),
            "reward_forward": np.asarray(forward, dtype=np.float64),
            "reward_ctrl": -np.asarray(ctrl_cost, dtype=np.float64),
            "diverged": batch.diverged.copy(),
            "power": power,
            "shaft_angle": qpos[:, ix.shaft_qpos],
            "fin_angle": qpos[:, ix.fin_a_qpos],
            "fin_force": fin_force,
            "hull_drag": hull_drag,
            "stop_force": bar + buffer,
            "stop_force_bar": bar,
            "stop_force_buffer": buffer,
        }
        mask = np.ones(n, dtype=bool)
        return {**info, **{f"_{key}": mask for key in info}}


def _select(state, rows: np.ndarray):
    """Rows of a batched HydroState."""
    return type(state)(**{name: getattr(state, name)[rows] for name in state.__dataclass_fields__})
