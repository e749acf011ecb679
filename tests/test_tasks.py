"""The task seam (duck_env.tasks): a task plugs into the single and the vector env alike."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from conftest import ENV_ID

from duck_env.envs.duck_swim_vector import DuckSwimV1VectorEnv
from duck_env.tasks import StepResult, SwimForward, Task


class SwimEitherWay(Task):
    """A toy task: swim forward or backward (drawn per episode), observe the sign and the
    hull's sideways position, end after ``seconds``."""

    observation_size = 2

    def __init__(self, seconds: float = 0.2):
        self.seconds = seconds

    def bind(self, num_envs: int) -> None:
        super().bind(num_envs)
        self.sign = np.ones(num_envs)

    def reset(self, i: int, rng: np.random.Generator) -> dict[str, float]:
        self.sign[i] = rng.choice([-1.0, 1.0])
        return {"direction": float(self.sign[i])}

    def observation(self, outputs, index) -> np.ndarray:
        return np.stack([self.sign, outputs.xpos[:, index.hull_body, 1]], axis=-1)

    def observation_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array([-1.0, -10.0]), np.array([1.0, 10.0])

    def rewards(self, step: StepResult) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        progress = self.sign * step.x_velocity
        return progress, {"reward_forward": progress, "reward_ctrl": np.zeros_like(progress)}

    def terminated(self, step: StepResult) -> np.ndarray:
        return step.outputs.time >= self.seconds - 1e-9


def test_a_task_sets_draws_observes_rewards_and_terminates():
    """Task contract on the single env: its draws reach the reset info, its entries the
    observation (and the observation space), its reward is what the env returns, its
    termination ends the episode (terminated, not truncated)."""
    env = gym.make(ENV_ID, task=SwimEitherWay())
    assert env.observation_space.shape == (20,)
    signs = set()
    for seed in range(6):
        obs, info = env.reset(seed=seed)
        signs.add(info["direction"])
        assert obs[18] == info["direction"] and env.observation_space.contains(obs)
        for k in range(10):
            obs, reward, terminated, truncated, info = env.step(np.array([0.8, -0.8]))
            assert reward == pytest.approx(obs[18] * info["x_velocity"], rel=1e-12, abs=1e-15)
            assert obs[19] == info["y_position"]
            assert terminated == (k == 9) and not truncated
    assert signs == {-1.0, 1.0}


def test_the_vector_env_runs_a_task_as_single_envs_do():
    """One code path: with the same task, seeds and actions the native vector env
    reproduces single envs bit for bit (observations, rewards, terminations, draws)."""
    n = 3
    venv = DuckSwimV1VectorEnv(num_envs=n, task=SwimEitherWay())
    envs = [gym.make(ENV_ID, task=SwimEitherWay()) for _ in range(n)]
    obs, info = venv.reset(seed=5)
    for i, env in enumerate(envs):
        single_obs, single_info = env.reset(seed=5 + i)
        assert np.array_equal(obs[i], single_obs)
        assert info["direction"][i] == single_info["direction"]
    rng = np.random.default_rng(0)
    for _ in range(10):
        actions = rng.uniform(-1, 1, (n, 2))
        obs, rewards, terminated, truncated, _ = venv.step(actions)
        for i, env in enumerate(envs):
            single = env.step(actions[i])
            assert np.array_equal(obs[i], single[0])
            assert rewards[i] == single[1] and terminated[i] == single[2]
    assert terminated.all()


def test_a_task_is_copied_per_env_and_checked():
    """Each env keeps its own copy of a task's state; anything else is a TypeError."""
    task = SwimEitherWay()
    first, second = gym.make(ENV_ID, task=task), gym.make(ENV_ID, task=task)
    assert first.unwrapped.task is not second.unwrapped.task
    assert not hasattr(task, "sign")  # the caller's instance is not bound
    with pytest.raises(TypeError, match="task"):
        gym.make(ENV_ID, task="forward")
    assert isinstance(gym.make(ENV_ID).unwrapped.task, SwimForward)


class BonusEveryStep(SwimEitherWay):
    """SwimEitherWay plus a constant bonus of 1 per step."""

    def rewards(self, step):
        reward, terms = super().rewards(step)
        return reward + 1.0, {**terms, "reward_alive": np.ones_like(reward)}


def test_the_vector_env_autoreset_step_pays_nothing_and_reports_the_draws():
    """Gymnasium's next-step autoreset: the step that resets a sub-env returns reward 0
    (and zero terms) for it whatever the task pays, and its info carries the task's new
    draws for the reset sub-envs only."""
    venv = DuckSwimV1VectorEnv(num_envs=2, task=BonusEveryStep(seconds=0.1))
    venv.reset(seed=0)
    for _ in range(5):
        _, rewards, terminated, _, _ = venv.step(np.zeros((2, 2)))
        assert (rewards > 0.5).all()
    assert terminated.all()
    _, rewards, terminated, truncated, info = venv.step(np.zeros((2, 2)))
    assert np.array_equal(rewards, [0.0, 0.0]) and not terminated.any()
    assert np.array_equal(info["reward_alive"], [0.0, 0.0])
    assert info["_direction"].all() and set(info["direction"]) <= {-1.0, 1.0}
    _, rewards, _, _, info = venv.step(np.zeros((2, 2)))
    assert (rewards > 0.5).all() and "direction" not in info


def test_task_and_reward_weights_do_not_mix():
    """The reward weights configure the default SwimForward task; given with a task,
    they would be ignored, so that raises."""
    with pytest.raises(ValueError, match="set them on the task"):
        gym.make(ENV_ID, task=SwimEitherWay(), energy_cost_weight=0.1)
