"""TorchRL on the native vector env: ``GymWrapper`` over ``gymnasium.make_vec`` with
Gymnasium's DISABLED autoreset (the mode TorchRL asks for), its spec check, rollouts
through partial resets, and a data collector."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("torchrl")

import torch  # noqa: E402

try:  # torchrl >= 0.15 names it Collector
    from torchrl.collectors import Collector  # noqa: E402
except ImportError:
    from torchrl.collectors import SyncDataCollector as Collector  # noqa: E402
from torchrl.envs import GymWrapper  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

import duck_env  # noqa: E402


def _native(num_envs: int, **kwargs) -> gym.vector.VectorEnv:
    return gym.make_vec(duck_env.ENV_ID, num_envs=num_envs,
                        vectorization_mode="vector_entry_point", autoreset_mode="Disabled",
                        **kwargs)


def test_torchrl_wraps_the_native_vector_env_and_passes_its_spec_check():
    """TorchRL's contract: the wrapped env has the batch size of the vector env, specs
    that match what it returns (``check_env_specs``), and TorchRL's resets of finished
    sub-envs start them afresh: over 60 steps of 25-step episodes every vehicle is back
    under 0.5 s of simulated time, and every reward is finite."""
    venv = _native(3, episode_seconds=0.5)
    env = GymWrapper(venv, device="cpu")
    assert env.batch_size == torch.Size([3])
    check_env_specs(env, seed=0)
    rollout = env.rollout(60, break_when_any_done=False)
    assert rollout.batch_size == torch.Size([3, 60])
    done = rollout["next", "done"][..., 0]
    assert done.sum(dim=1).tolist() == [2, 2, 2]  # steps 25 and 50 of each vehicle
    assert torch.isfinite(rollout["next", "reward"]).all()
    assert (venv.unwrapped.batch.outputs.time < 0.5).all()


def test_a_torchrl_collector_gathers_frames_from_the_native_vector_env():
    """A collector (``Collector``, formerly ``SyncDataCollector``) with a random policy
    fills its batches from the native vector env: the frames asked for, finite
    observations inside the declared bounds."""
    venv = _native(4, episode_seconds=0.2)
    env = GymWrapper(venv, device="cpu")
    collector = Collector(env, policy=None, frames_per_batch=80, total_frames=240)
    high = torch.as_tensor(venv.single_observation_space.high)
    frames = 0
    for batch in collector:
        frames += batch.numel()
        observation = batch["next", "observation"]
        assert torch.isfinite(observation).all()
        assert (observation.abs() <= high).all()
    collector.shutdown()
    assert frames == 240
    assert np.isfinite(venv.unwrapped.batch.outputs.qpos).all()
