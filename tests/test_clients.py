"""Third-party clients: rl-baselines3-zoo trains a duck_env env with the shipped
hyperparameters and records it, duck_env loads the result (the zoo's layout) with its
VecNormalize statistics, and Gymnasium's RecordVideo records an episode."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("rl_zoo3")

HYPERPARAMS = Path(__file__).resolve().parents[1] / "agents" / "training" / "zoo" / "ppo.yml"


@pytest.mark.parametrize("env_id", ["duck_env/DuckSwim-v1"])
def test_zoo_trains_with_the_shipped_file_and_its_model_loads_normalized(tmp_path, env_id):
    """Client contract: the zoo's own ``train`` runs a few thousand steps on DuckSwim-v1
    through ``--gym-packages duck_env --conf-file agents/training/zoo/ppo.yml`` (physics set from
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
    # the zoo's record_video (through the wrapper that imports duck_env) writes a video
    script = Path(__file__).resolve().parents[1] / "scripts" / "zoo_record_video.py"
    video = subprocess.run(
        [sys.executable, str(script), "--algo", "ppo", "--env", env_id, "-f", str(logs),
         "--exp-id", "1", "-n", "50", "-o", str(tmp_path / "video"), "--env-kwargs",
         "episode_seconds:2.0"],
        capture_output=True, text=True, timeout=600, env={**os.environ, "MUJOCO_GL": "egl"})
    assert video.returncode == 0, video.stderr[-3000:]
    assert [p.stat().st_size > 1000 for p in (tmp_path / "video").rglob("*.mp4")] == [True]
    stripped = tmp_path / "no_stats"
    shutil.copytree(run, stripped)
    (stripped / env_id.replace("/", "-") / "vecnormalize.pkl").unlink()
    with pytest.raises(FileNotFoundError, match="trained with VecNormalize"):
        load_policy(stripped, env)


def test_gymnasium_record_video_writes_an_mp4(tmp_path):
    """Client contract: Gymnasium's RecordVideo wrapper (moviepy, in the video extra)
    records a DuckSwim-v1 episode rendered off-screen."""
    pytest.importorskip("moviepy")
    env = gym.wrappers.RecordVideo(
        gym.make("duck_env/DuckSwim-v1", render_mode="rgb_array", episode_seconds=0.5,
                 width=160, height=120), str(tmp_path), episode_trigger=lambda _: True)
    env.reset(seed=0)
    done = False
    while not done:
        *_, terminated, truncated, _ = env.step(np.zeros(2))
        done = terminated or truncated
    env.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000
