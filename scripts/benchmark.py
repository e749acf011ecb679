"""Speed of DuckSwim-v0 beside its references, measured in one process.

``--vector 1 16 64 256`` adds a table of vector envs: the native batched env, Gymnasium's
SyncVectorEnv/AsyncVectorEnv of single envs, SB3's SubprocVecEnv (at N = 2, two worker
processes), Swimmer-v5's SyncVectorEnv, and raw ``mujoco.batch`` substeps/s of the same
compiled model with hydrodynamics off on one thread.

Prints env steps/s of ``duck_env/DuckSwim-v0`` under a constant action, raw ``mj_step``
substeps/s of the same compiled model with hydrodynamics off, a ``DuckSim`` substep
with hydrodynamics on, and env steps/s of Gymnasium's ``Swimmer-v5``, with ratios. Each
figure is the best of ``--repeats`` interleaved rounds (the machine is noisy).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

import duck_env  # noqa: F401  (registers the env)
from duck_env import DuckSim


def _rate(fn, n: int) -> float:
    start = time.perf_counter()
    fn(n)
    return n / (time.perf_counter() - start)


def duck_env_steps(n: int, env: gym.Env) -> None:
    action = np.full(2, 0.3, dtype=np.float32)
    for _ in range(n):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()


def swimmer_steps(n: int, env: gym.Env) -> None:
    action = np.full(env.action_space.shape, 0.3, dtype=np.float32)
    for _ in range(n):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()


def _vector_rate(venv, num_envs: int, steps: int) -> float:
    """Env steps/s (all sub-envs together) of a Gymnasium or SB3 vector env; closes it."""
    try:
        actions = np.full((num_envs,) + venv.action_space.shape[-1:], 0.3, dtype=np.float32)
        venv.reset()
        venv.step(actions)
        start = time.perf_counter()
        for _ in range(steps):
            venv.step(actions)
        return steps * num_envs / (time.perf_counter() - start)
    finally:
        venv.close()


def vector_table(sizes: list[int], env_steps: int, async_max: int) -> list[dict]:
    """Env steps/s per vectorization at each N, with MuJoCo's own batch as reference."""
    from gymnasium.vector import AsyncVectorEnv, SyncVectorEnv
    from mujoco.batch import Batch
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from duck_env.envs.duck_swim_vector import DuckSwimVectorEnv

    rows = []
    for n in sizes:
        steps = max(5, env_steps // n)
        row = {"num_envs": n, "native": _vector_rate(DuckSwimVectorEnv(num_envs=n), n, steps)}
        row["sync"] = _vector_rate(SyncVectorEnv([_make_duck] * n), n, steps)
        row["async"] = (_vector_rate(AsyncVectorEnv([_make_duck] * n), n, steps)
                        if n <= async_max else None)
        row["sb3_subproc"] = (_vector_rate(SubprocVecEnv([_make_duck] * n), n, steps)
                              if n == 2 else None)
        row["swimmer_sync"] = _vector_rate(
            SyncVectorEnv([lambda: gym.make("Swimmer-v5")] * n), n, steps)
        sim = DuckSim(hydrodynamics=False)
        batch = Batch(sim.model, nsim=n, nthread=1)
        batch.ctrl = np.full((n, 2), 0.3)
        frame_skip = 4
        start = time.perf_counter()
        batch.step(nstep=steps * frame_skip)
        row["mujoco_batch_substeps"] = n * steps * frame_skip / (time.perf_counter() - start)
        row["native_substeps_over_batch"] = row["native"] * frame_skip / row[
            "mujoco_batch_substeps"]
        row["native_over_sync"] = row["native"] / row["sync"]
        rows.append(row)
        print(_format_row(row), flush=True)
    return rows


def _make_duck() -> gym.Env:
    return gym.make("duck_env/DuckSwim-v0")  # worker processes re-import this module


COLUMNS = ("num_envs", "native", "sync", "async", "sb3_subproc", "swimmer_sync",
           "mujoco_batch_substeps", "native_substeps_over_batch", "native_over_sync")


def _format_row(row: dict) -> str:
    cells = []
    for key in COLUMNS:
        value = row[key]
        if value is None:
            cells.append("—")
        elif isinstance(value, int) or value >= 10:
            cells.append(f"{value:,.0f}")
        else:
            cells.append(f"{value:.3f}")
    return "| " + " | ".join(cells) + " |"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=3000, help="env steps per round")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--vector", type=int, nargs="*", default=None,
                        help="also time vector envs at these N (e.g. 1 16 64 256)")
    parser.add_argument("--async-max", type=int, default=16,
                        help="largest N for AsyncVectorEnv (one process per env)")
    args = parser.parse_args(argv)

    duck = gym.make("duck_env/DuckSwim-v0").unwrapped
    duck.reset(seed=0)
    swimmer = gym.make("Swimmer-v5").unwrapped
    swimmer.reset(seed=0)
    raw = DuckSim(duck.config, hydrodynamics=False)
    hydro = DuckSim(duck.config)
    raw.data.ctrl[:] = hydro.data.ctrl[:] = 0.3
    substeps = args.steps * duck.frame_skip

    def raw_steps(n: int) -> None:
        for _ in range(n):
            mujoco.mj_step(raw.model, raw.data)

    def hydro_steps(n: int) -> None:
        for _ in range(n):
            hydro.step()

    best = {"duck_env": 0.0, "raw_mj_step": 0.0, "duck_substep": 0.0, "swimmer_v5": 0.0}
    for _ in range(args.repeats):
        best["duck_env"] = max(best["duck_env"], _rate(lambda n: duck_env_steps(n, duck),
                                                       args.steps))
        best["raw_mj_step"] = max(best["raw_mj_step"], _rate(raw_steps, substeps))
        best["duck_substep"] = max(best["duck_substep"], _rate(hydro_steps, substeps))
        best["swimmer_v5"] = max(best["swimmer_v5"], _rate(lambda n: swimmer_steps(n, swimmer),
                                                           args.steps))
    frame_skip = duck.frame_skip
    result = {
        "duck_env_steps_per_s": best["duck_env"],
        "duck_substeps_per_s_with_hydro": best["duck_substep"],
        "raw_mj_step_per_s_hydro_off": best["raw_mj_step"],
        "swimmer_v5_steps_per_s": best["swimmer_v5"],
        "frame_skip": frame_skip,
        "timestep_s": duck.config.timestep,
        "ratio_env_to_swimmer": best["duck_env"] / best["swimmer_v5"],
        "ratio_env_substeps_to_raw": best["duck_env"] * frame_skip / best["raw_mj_step"],
        "ratio_hydro_substep_to_raw": best["duck_substep"] / best["raw_mj_step"],
        "share_of_env_step_in_substeps": best["duck_env"] * frame_skip / best["duck_substep"],
    }
    width = max(map(len, result))
    for key, value in result.items():
        print(f"{key:<{width}}  {value:,.3f}" if isinstance(value, float) else
              f"{key:<{width}}  {value}")
    if args.vector:
        print("\nenv steps/s (all sub-envs); mujoco.batch: raw substeps/s, hydro off, 1 thread")
        print("| " + " | ".join(COLUMNS) + " |\n|" + "---|" * len(COLUMNS))
        result["vector"] = vector_table(args.vector, args.steps, args.async_max)
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
