"""rl-baselines3-zoo trains a duck_env env with the shipped hyperparameters, and
duck_env loads the result (the zoo's layout) with its VecNormalize statistics."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("rl_zoo3")

HYPERPARAMS = Path(__file__).resolve().parents[1] / "agents" / "zoo" / "ppo.yml"


@pytest.mark.parametrize("env_id", ["duck_env/DuckSwim-v1"])
def test_zoo_trains_with_the_shipped_file_and_its_model_loads_normalized(tmp_path, env_id):
    """Client contract: the zoo's own ``train`` runs a few thousand steps on DuckSwim-v1
    through ``--gym-packages duck_env --conf-file agents/zoo/ppo.yml`` (physics set from
    the YAML-style nested dict), and ``agents.load_policy`` finds the run's
    ``vecnormalize.pkl`` in the zoo's layout; without it, it refuses loudly."""
    logs = tmp_path / "logs"
    result = subprocess.run(
        [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", env_id,
         "--gym-packages", "duck_env", "--conf-file", str(HYPERPARAMS), "-n", "2048",
         "-f", str(logs), "--eval-freq", "-1", "--seed", "0", "--hyperparams", "n_steps:256",
         "--env-kwargs", "config:{'rho':1025.0}", "episode_seconds:2.0"],
        capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    run = logs / "ppo" / f"{env_id.replace('/', '-')}_1"
    from agents import load_policy

    env = gym.make(env_id, episode_seconds=2.0)
    with pytest.warns(UserWarning, match="unpickles"):
        policy = load_policy(run, env)
    assert policy.vecnormalize is not None
    action, _ = policy.predict(env.reset(seed=0)[0])
    assert action.shape == (2,) and np.isfinite(action).all()
    stripped = tmp_path / "no_stats"
    shutil.copytree(run, stripped)
    (stripped / env_id.replace("/", "-") / "vecnormalize.pkl").unlink()
    with pytest.raises(FileNotFoundError, match="trained with VecNormalize"):
        load_policy(stripped, env)
