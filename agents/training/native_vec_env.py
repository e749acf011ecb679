"""stable-baselines3 ``VecEnv`` over the native batched ``DuckSwimVectorEnv``."""

from __future__ import annotations

import copy
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import load_env_creator
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

import duck_env


class DuckSwimSB3VecEnv(VecEnv):
    """SB3 view of ``num_envs`` vehicles stepped in one process with batched hydrodynamics.

    SB3 resets a finished sub-env in the same step: the returned observation is the new
    episode's first, and the final one is in ``infos[i]["terminal_observation"]``.
    ``env_id`` names the registered duck_env task (its ``vector_entry_point`` is built);
    keyword arguments go to that vector env.

    ``stagger_episodes``: after each :meth:`reset`, sub-env ``i``'s first episode is cut
    (truncated, so PPO bootstraps it) after ``T - i T / n`` steps of a ``T``-step episode,
    so that the sub-envs' episodes start at evenly spread moments (legged_gym's random
    initial episode length). Without it all sub-envs start, and restart, at once: one
    update in every ``T / n_steps`` then holds nothing but starts from rest.
    """

    def __init__(self, num_envs: int, env_id: str = duck_env.ENV_ID, *,
                 stagger_episodes: bool = False, **env_kwargs: Any):
        if env_kwargs.get("autoreset_mode", "NextStep") not in ("NextStep",
                                                               AutoresetMode.NEXT_STEP):
            # the adapter resets finished sub-envs itself (reset_at), SB3's way
            raise ValueError(f"autoreset_mode must be NextStep for the SB3 adapter (it "
                             f"resets finished sub-envs itself), got "
                             f"{env_kwargs['autoreset_mode']!r}")
        spec = gym.spec(env_id)
        vector_env = load_env_creator(spec.vector_entry_point)
        # the registered kwargs first (a task's), as gymnasium.make_vec merges them
        self.venv = vector_env(num_envs=num_envs, **{**copy.deepcopy(spec.kwargs), **env_kwargs})
        self._actions: np.ndarray | None = None
        self.stagger_episodes = bool(stagger_episodes)
        # steps left in each sub-env's shortened first episode (< 0 once it is over; None
        # when no sub-env's first episode is left to cut)
        self._cut_in: np.ndarray | None = None
        super().__init__(num_envs, self.venv.single_observation_space,
                         self.venv.single_action_space)

    def episode_steps(self) -> int:
        """Control steps of a full episode (its time limit)."""
        return int(round(self.venv.episode_seconds / self.venv.dt))

    def reset(self) -> np.ndarray:
        seeds = [s for s in self._seeds]
        obs, info = self.venv.reset(seed=None if all(s is None for s in seeds) else seeds)
        self.reset_infos = self._split(info)
        self._reset_seeds()
        self._reset_options()
        if self.stagger_episodes:
            steps = self.episode_steps()
            self._cut_in = np.array([steps - (i * steps) // self.num_envs
                                     for i in range(self.num_envs)])
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        if self._cut_in is not None:
            self._cut_in -= 1
            truncated = truncated | (self._cut_in == 0)
        infos = self._split(info)
        done = terminated | truncated
        ids = np.flatnonzero(done)
        if len(ids):
            for i in ids:
                infos[i]["terminal_observation"] = obs[i].copy()
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            obs = self.venv.reset_at(ids)
            if self._cut_in is not None:
                self._cut_in[ids] = -1  # later episodes run in full
                if (self._cut_in < 0).all():
                    self._cut_in = None
        return obs, rewards.astype(np.float32), done, infos

    def _split(self, info: dict[str, Any]) -> list[dict[str, Any]]:
        keys = [k for k in info if not k.startswith("_")]
        # one pass per entry (list() yields what info[k][i] would), then one dict per env
        if not keys:
            return [{} for _ in range(self.num_envs)]
        columns = [list(info[k]) for k in keys]
        return [dict(zip(keys, row, strict=True)) for row in zip(*columns, strict=True)]

    # attribute access: every sub-env is one of a DuckSwimVectorEnv (its get_attr is per
    # sub-env: a vehicle of its own reads its own config)
    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        values = self.venv.get_attr(attr_name)
        return [values[i] for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        """Set an attribute of the shared vector env. Its options (``episode_seconds``,
        ``task``, ...) are read-only views of ``options``; change a task's reward weights
        with ``env_method("set_task_weights", ...)``."""
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        return [getattr(self.venv, method_name)(*args, **kwargs)
                for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False] * len(self._get_indices(indices))

    def close(self) -> None:
        self.venv.close()

    def get_images(self):
        raise NotImplementedError("the native vector env does not render")
