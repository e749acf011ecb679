"""PPO on Ray RLlib: duck_env past one machine (``duck-train --engine rllib``).

Each RLlib env runner (a Ray actor, on any node of the cluster) steps one native vector
env of ``--envs-per-runner`` vehicles (``gymnasium.make_vec`` with
``vectorization_mode="vector_entry_point"``); its compiled kernel runs as many threads as
the CPUs Ray gave the runner (``--cpus-per-runner``, default 1; :func:`duck_env.simulation.cpus.
ray_actor_cpus`), so runners sharing a node do not oversubscribe it. The learner runs in
the driver. ``--address`` names a running cluster (``ray start --head`` on one node,
``ray start --address=HEAD:PORT`` on the others; see ``docs/training.md``); without it
Ray starts a local one for the run.

    duck-train --engine rllib --address 127.0.0.1:6379 --num-env-runners 2 --iterations 50

Needs the ``rllib`` extra (``pip install -e ".[rllib]"``), which pins the gymnasium that
Ray supports. Results: one line per iteration, ``results.json`` (per-iteration env steps,
mean episode return, wall time) and an RLlib checkpoint in ``--run-dir``.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

import duck_env
from agents.training.settings import build_env_kwargs

RESULTS_FILE = "results.json"


def build_config(env_id: str, *, num_env_runners: int, envs_per_runner: int,
                 cpus_per_runner: float, env_kwargs: dict[str, Any], seed: int,
                 hyperparams: dict[str, Any]) -> Any:
    """The RLlib ``PPOConfig``: ``env_id`` (a duck_env id) as a native vector env per
    runner, RLlib's default PPO network, ``hyperparams`` passed to ``.training()``."""
    from ray.rllib.algorithms.ppo import PPOConfig

    if env_id not in duck_env.ENV_IDS:
        raise ValueError(f"env_id={env_id!r} is not a registered duck_env env "
                         f"({', '.join(duck_env.ENV_IDS)})")
    if num_env_runners < 1 or envs_per_runner < 1:
        raise ValueError(f"num_env_runners ({num_env_runners}) and envs_per_runner "
                         f"({envs_per_runner}) must be >= 1")
    if not (math.isfinite(cpus_per_runner) and cpus_per_runner > 0):
        raise ValueError(f"cpus_per_runner must be > 0, got {cpus_per_runner!r}")
    training = {"gamma": 0.99, "lr": 3e-4, "train_batch_size_per_learner": 4000,
                "minibatch_size": 256, "num_epochs": 10, **hyperparams}
    return (
        PPOConfig()
        # "module:id" so that each runner's process imports duck_env (and registers it)
        .environment(env=f"duck_env:{env_id}", env_config=dict(env_kwargs))
        .env_runners(num_env_runners=num_env_runners, num_envs_per_env_runner=envs_per_runner,
                     num_cpus_per_env_runner=cpus_per_runner,
                     gym_env_vectorize_mode="vector_entry_point")
        .training(**training)
        .debugging(seed=seed)
    )


def runner_placement(algo: Any) -> list[dict[str, Any]]:
    """Of each remote runner: the Ray node it runs on, its compiled kernel's threads (what
    Ray's CPU share gave it) and its backend (``numpy`` on a node without a C compiler,
    many times slower: worth seeing)."""
    def where(runner: Any) -> dict[str, Any]:
        import ray

        stepper = runner.env.unwrapped.batch.stepper
        return {"node": ray.get_runtime_context().get_node_id(),
                "kernel_threads": stepper.num_threads, "backend": stepper.backend}

    return algo.env_runner_group.foreach_env_runner(where, local_env_runner=False)


def train_rllib(env_id: str = duck_env.ENV_ID, *, address: str | None = None,
                iterations: int = 10, num_env_runners: int = 2, envs_per_runner: int = 4,
                cpus_per_runner: float = 1.0, env_kwargs: dict[str, Any] | None = None,
                seed: int = 0, hyperparams: dict[str, Any] | None = None,
                run_dir: str | Path = "runs/rllib") -> dict[str, Any]:
    """Train PPO for ``iterations`` RLlib iterations on the cluster at ``address``
    (``None``: a local Ray) and save the results and a checkpoint in ``run_dir``.
    Returns the summary written to ``results.json``."""
    try:
        import ray
        import ray.rllib  # noqa: F401
    except ImportError as error:
        raise SystemExit(f"duck-train --engine rllib needs Ray RLlib ({error}): "
                         f"pip install -e \".[rllib]\" -c constraints/cpu.txt") from None
    if iterations < 1:
        raise ValueError(f"iterations must be >= 1, got {iterations}")
    # checked before a cluster is joined or started
    config = build_config(env_id, num_env_runners=num_env_runners,
                          envs_per_runner=envs_per_runner, cpus_per_runner=cpus_per_runner,
                          env_kwargs=build_env_kwargs(env_kwargs or {}), seed=seed,
                          hyperparams=hyperparams or {})
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    ray.init(address=address, log_to_driver=False, include_dashboard=False)
    try:
        needed, available = num_env_runners * cpus_per_runner, ray.cluster_resources().get(
            "CPU", 0.0)
        if needed > available:  # Ray would leave the runners pending, and wait forever
            raise ValueError(f"{num_env_runners} runners x {cpus_per_runner} CPUs need "
                             f"{needed:g} CPUs; the cluster has {available:g}")
        algo = config.build_algo()
        placement = runner_placement(algo)
        threads = [runner["kernel_threads"] for runner in placement]
        backends = sorted({runner["backend"] for runner in placement})
        nodes = sorted({node["NodeID"] for node in ray.nodes() if node["Alive"]})
        runner_nodes = len({runner["node"] for runner in placement})
        print(f"RLlib PPO on {env_id}: {num_env_runners} runners x {envs_per_runner} envs on "
              f"{runner_nodes} of the cluster's {len(nodes)} node(s), kernel threads per "
              f"runner {threads}, backend {'/'.join(backends)}", flush=True)
        if "numpy" in backends:
            print("warning: some runners step on the NumPy backend (no C compiler on their "
                  "node?): many times slower", flush=True)
        history, start = [], time.perf_counter()
        for iteration in range(1, iterations + 1):
            result = algo.train()
            runners = result.get("env_runners", {})
            row = {
                "iteration": iteration,
                "env_steps": int(runners.get("num_env_steps_sampled_lifetime", 0)),
                "episode_return_mean": float(runners.get("episode_return_mean", math.nan)),
                "seconds": round(time.perf_counter() - start, 2),
            }
            history.append(row)
            print(f"iteration {iteration}: {row['env_steps']:,} env steps, mean episode "
                  f"return {row['episode_return_mean']:.2f}, {row['seconds']:.0f} s",
                  flush=True)
        checkpoint = algo.save_to_path(str((run_dir / "checkpoint").resolve()))
        algo.stop()
        summary = {"env_id": env_id, "address": address, "nodes": len(nodes),
                   "runner_nodes": runner_nodes,
                   "num_env_runners": num_env_runners, "envs_per_runner": envs_per_runner,
                   "kernel_threads": threads, "backends": backends, "iterations": history,
                   "checkpoint": str(checkpoint)}
        (run_dir / RESULTS_FILE).write_text(json.dumps(summary, indent=2, default=str))
        return summary
    finally:
        ray.shutdown()
