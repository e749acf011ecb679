"""Ray RLlib on a real two-node cluster on this machine: PPO with the native vector env in
each env runner (``duck-train --engine rllib``). The test starts the cluster with
``ray start`` on the loopback address and stops it afterwards."""

from __future__ import annotations

import json
import math
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("ray.rllib")

RAY = str(Path(sys.executable).with_name("ray"))
# A throwaway cluster on the loopback address: no usage stats, and no token authentication
# (Ray 2.61 may start with token authentication on, and then `ray start` refuses to run
# without a token made beforehand)
RAY_ENV = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_AUTH_MODE": "disabled"}


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _ray_running() -> bool:
    """A Ray node (its raylet process) runs on this machine."""
    for comm in Path("/proc").glob("[0-9]*/comm"):
        try:
            if comm.read_text().strip() == "raylet":
                return True
        except OSError:  # the process ended meanwhile
            continue
    return False


@pytest.fixture
def two_node_cluster(tmp_path):
    """A head node and a worker node, one CPU each, on 127.0.0.1; ``ray stop`` after
    (which stops every Ray process on the machine: skipped where one already runs)."""
    if _ray_running():
        pytest.skip("a Ray node already runs on this machine; `ray stop` would stop it")
    port = _free_port()
    env = RAY_ENV
    common = ["--node-ip-address=127.0.0.1", "--num-cpus=1", "--disable-usage-stats"]
    try:
        subprocess.run([RAY, "start", "--head", f"--port={port}", "--include-dashboard=false",
                        *common], check=True, env=env, capture_output=True, timeout=120)
        subprocess.run([RAY, "start", f"--address=127.0.0.1:{port}", *common], check=True,
                       env=env, capture_output=True, timeout=120)
        yield f"127.0.0.1:{port}"
    finally:
        subprocess.run([RAY, "stop", "--force"], env=env, capture_output=True, timeout=120)


def test_ppo_trains_on_a_two_node_cluster_one_kernel_thread_per_runner(two_node_cluster,
                                                                       tmp_path):
    """Two runners of one CPU each land on the two nodes (one each), each runner's kernel
    runs one thread (Ray's share, not the machine's two cores), and three PPO iterations
    of 25-step episodes give finite mean returns."""
    run_dir = tmp_path / "rllib"
    subprocess.run(
        [sys.executable, "-m", "agents.cli.train", "--engine", "rllib",
         "--address", two_node_cluster, "--iterations", "3", "--num-env-runners", "2",
         "--envs-per-runner", "2", "--env", "episode_seconds=0.5",
         "--hp", "train_batch_size_per_learner=200", "--hp", "minibatch_size=50",
         "--hp", "num_epochs=2", "--run-dir", str(run_dir)],
        check=True, timeout=600, env=RAY_ENV)
    summary = json.loads((run_dir / "results.json").read_text())
    assert summary["nodes"] == 2 and summary["runner_nodes"] == 2
    assert summary["kernel_threads"] == [1, 1] and summary["backends"] == ["c"]
    history = summary["iterations"]
    assert [row["iteration"] for row in history] == [1, 2, 3]
    assert history[-1]["env_steps"] >= 600
    assert all(math.isfinite(row["episode_return_mean"]) for row in history)
    assert Path(summary["checkpoint"]).exists()
