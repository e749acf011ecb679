"""The lean deterministic predict (agents.policies.mean_action) gives SB3's actions bit
for bit: a diagonal Gaussian's mode is its mean, clipped to the action space as SB3's
``predict`` clips it."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from agents.policies.mean_action import MeanActionModel, has_mean_action  # noqa: E402
from agents.training.native_vec_env import DuckSwimSB3VecEnv  # noqa: E402


@pytest.fixture(scope="module")
def venv():
    env = DuckSwimSB3VecEnv(1)
    yield env
    env.close()


def test_the_mean_action_is_sb3s_deterministic_action_bit_for_bit(venv):
    from stable_baselines3 import PPO

    # a wide initial mean spread so that some actions fall outside [-1, 1] and are clipped
    model = PPO("MlpPolicy", venv, seed=3, device="cpu",
                policy_kwargs={"net_arch": [32], "ortho_init": False})
    with_bias = model.policy.action_net
    with_bias.bias.data += 0.8
    lean = MeanActionModel(model)
    assert has_mean_action(model.policy) and lean.num_timesteps == model.num_timesteps
    rng = np.random.default_rng(0)
    n_obs = venv.observation_space.shape[0]
    clipped = 0
    for shape in [(n_obs,), (1, n_obs), (33, n_obs)]:
        for _ in range(5):
            obs = (5.0 * rng.standard_normal(shape)).astype(np.float32)
            expected, _ = model.predict(obs, deterministic=True)
            actions, state = lean.predict(obs, state=None, deterministic=True)
            assert actions.shape == expected.shape and actions.dtype == expected.dtype
            np.testing.assert_array_equal(actions, expected)
            clipped += int((np.abs(expected) == 1.0).sum())
            assert state is None
    assert clipped > 0  # the clipping path was exercised
    # a float64 observation (a raw env's) is cast as SB3 casts it
    obs = rng.standard_normal(n_obs)
    np.testing.assert_array_equal(lean.predict(obs, deterministic=True)[0],
                                  model.predict(obs, deterministic=True)[0])


def test_stochastic_calls_and_other_policies_go_to_the_models_own_predict(venv):
    from stable_baselines3 import PPO, SAC

    ppo = PPO("MlpPolicy", venv, seed=0, device="cpu")
    obs = np.zeros(venv.observation_space.shape[0], dtype=np.float32)
    ppo.set_random_seed(5)
    expected, _ = ppo.predict(obs, deterministic=False)
    ppo.set_random_seed(5)
    np.testing.assert_array_equal(MeanActionModel(ppo).predict(obs, deterministic=False)[0],
                                  expected)
    sac = SAC("MlpPolicy", venv, seed=0, device="cpu", learning_starts=0, buffer_size=100)
    assert not has_mean_action(sac.policy)  # a squashed Gaussian: its own predict
    np.testing.assert_array_equal(MeanActionModel(sac).predict(obs, deterministic=True)[0],
                                  sac.predict(obs, deterministic=True)[0])
