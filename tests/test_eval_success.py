"""Training's evaluations judge a task's episodes by the task's own success test.

``EvalEpisodes`` sees an episode one step info at a time (SB3's ``evaluate_policy``
callback); ``task_rollout`` runs it whole. Law: the same episode gets the same verdict
from both, on success and on failure, for a task that ends at its goal (DuckWaypoint:
termination, not the time limit, is arrival) and one that does not (DuckHeading).
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import duck_env  # noqa: E402
from agents.evaluation.tasks import task_rollout  # noqa: E402
from agents.policies.baseline import baseline_policy  # noqa: E402
from agents.training.callbacks import EvalEpisodes, judging_task  # noqa: E402


class _Still:
    """Zero command on both shafts: the vehicle neither turns nor swims."""

    def __init__(self, env):
        self.shape = env.action_space.shape

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((len(obs), *self.shape) if obs.ndim > 1 else self.shape), state


def _verdicts_in_training(env_id, make_policy, seeds):
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import DummyVecEnv

    verdicts = []
    for seed in seeds:
        venv = DummyVecEnv([lambda: duck_env.make(env_id)])
        venv.seed(seed)  # the first reset's seed: the episode task_rollout runs
        policy = make_policy(venv.envs[0])
        figures = EvalEpisodes(judging_task(venv))
        evaluate_policy(policy, venv, n_eval_episodes=1, deterministic=True, warn=False,
                        callback=figures)
        verdicts.extend(figures.successes)
        venv.close()
    return verdicts


def _verdicts_whole(env_id, make_policy, seeds):
    env = duck_env.make(env_id)
    policy = make_policy(env)
    verdicts = [task_rollout(env, policy, seed)[0].success for seed in seeds]
    env.close()
    return verdicts


@pytest.mark.parametrize("env_id", [duck_env.HEADING_ENV_ID, duck_env.WAYPOINT_ENV_ID])
def test_training_evaluations_give_each_episode_the_tasks_own_verdict(env_id):
    seeds = [0, 1]
    passing = _verdicts_in_training(env_id, baseline_policy, seeds)
    assert passing == _verdicts_whole(env_id, baseline_policy, seeds)
    assert any(passing), "the steering baseline should pass some episodes"
    still = _verdicts_in_training(env_id, _Still, seeds)
    assert still == _verdicts_whole(env_id, _Still, seeds)
    assert not any(still), "a vehicle that does not move should fail every episode"


def test_the_forward_task_has_no_verdict_of_its_own():
    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = DummyVecEnv([lambda: duck_env.make(duck_env.ENV_ID)])
    assert judging_task(venv) is None
    venv.close()
