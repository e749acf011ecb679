"""Speed of DuckSwim beside its references, measured in one process.

Prints env steps/s of ``duck_env.ENV_ID`` (DuckSwim-v2; ``--env-id`` for another, e.g.
``duck_env/DuckSwim-v1``, whose figures docs/benchmarks.md quotes) under a constant
action (compiled kernel, and the NumPy backend), raw ``mj_step`` substeps/s of the same
compiled model with hydrodynamics off (and a control step's worth in one ``mj_step``
call), a ``DuckSim`` substep with hydrodynamics on, a whole control step's substeps in one
stepper call with no env around it (the most a single env could reach), and env steps/s
of Gymnasium's ``Swimmer-v5`` and of its own ``mj_step`` calls alone, with ratios. Each
figure is the best of ``--repeats`` interleaved rounds (the machine is noisy).

``--vector 1 16 64 256`` adds a table of vector envs: the native batched env and raw
``mujoco.batch`` substeps/s of the same compiled model with hydrodynamics off, both at
each ``--threads`` count, Gymnasium's SyncVectorEnv/AsyncVectorEnv of single envs, SB3's
SubprocVecEnv (at N = 2, two worker processes) and Swimmer-v5's SyncVectorEnv.
``--ppo-steps K`` adds PPO training frames/s of the ``fast`` and ``zoo`` presets on the
native VecEnv. ``--evaluation`` adds the seconds of one in-training evaluation with SB3's
``predict`` and with the lean mean-action predict. ``--background-eval K`` trains the
``fast`` preset for K env steps (seed 0) with its evaluations in the training process and
in a background worker (``eval.background``), in interleaved rounds, and checks that both
made the same evaluations. ``--onboard 1 16 64`` adds the cost
of the onboard observation (``observation_mode="onboard"``, noise and 0-40 ms delays on)
beside ground truth: env steps/s of the single env and of the native vector env at each
size, in interleaved rounds. ``--json``/``--markdown`` save the results.

    python scripts/benchmark.py --repeats 5 --vector 1 2 16 64 256 --ppo-steps 40960 \
        --json results/benchmark.json --markdown results/benchmark.md
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

import duck_env  # registers the envs
from agents.evaluation.tasks import forward_env_ids
from duck_env import DuckSim
from duck_env.simulation.cpus import available_cpus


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


def _vector_rate(venv, num_envs: int, steps: int, repeats: int = 1) -> float:
    """Env steps/s (all sub-envs together, best of ``repeats``) of a Gymnasium or SB3
    vector env; closes it."""
    try:
        actions = np.full((num_envs,) + venv.action_space.shape[-1:], 0.3, dtype=np.float32)
        venv.reset()
        venv.step(actions)
        best = 0.0
        for _ in range(repeats):
            start = time.perf_counter()
            for _ in range(steps):
                venv.step(actions)
            best = max(best, steps * num_envs / (time.perf_counter() - start))
        return best
    finally:
        venv.close()


def _batch_rate(n: int, threads: int, substeps: int, repeats: int) -> float:
    """Raw ``mujoco.batch`` substeps/s of the duck model, hydrodynamics off (best of rounds)."""
    from mujoco.batch import Batch

    batch = Batch(DuckSim(hydrodynamics=False).model, nsim=n, nthread=threads)
    batch.ctrl = np.full((n, 2), 0.3)
    best = 0.0
    for _ in range(repeats):
        start = time.perf_counter()
        batch.step(nstep=substeps)
        best = max(best, n * substeps / (time.perf_counter() - start))
    return best


def onboard_table(sizes: list[int], env_steps: int, repeats: int) -> list[dict]:
    """Env steps/s of ground-truth and onboard observations (noise and delays on) of
    DuckSwim-v1, single (size 1: the single env) and native vector envs, each the best of
    ``repeats`` interleaved rounds, and their ratio; prints each row."""
    onboard = {"observation_mode": "onboard", "latency": True}
    rows = []
    print("\nenv steps/s: ground truth vs onboard (noise, 0-40 ms delays)")
    print("| envs | ground truth | onboard | onboard / ground truth |\n|---|---|---|---|")
    for size in sizes:
        if size == 1:
            envs = {mode: gym.make(duck_env.ENV_ID, **options).unwrapped
                    for mode, options in (("truth", {}), ("onboard", onboard))}
            for env in envs.values():
                env.reset(seed=0)
            rate = {mode: 0.0 for mode in envs}
            for _ in range(repeats):
                for mode, env in envs.items():
                    rate[mode] = max(rate[mode], _rate(lambda n, e=env: duck_env_steps(n, e),
                                                       env_steps))
        else:
            steps = max(50, env_steps // size)
            rate = {mode: 0.0 for mode in ("truth", "onboard")}
            for _ in range(repeats):
                for mode, options in (("truth", {}), ("onboard", onboard)):
                    venv = gym.make_vec(duck_env.ENV_ID, num_envs=size,
                                        vectorization_mode="vector_entry_point", **options)
                    rate[mode] = max(rate[mode], _vector_rate(venv, size, steps))
        row = {"envs": size, "ground_truth": rate["truth"], "onboard": rate["onboard"],
               "ratio": rate["onboard"] / rate["truth"]}
        print(f"| {size} | {row['ground_truth']:,.0f} | {row['onboard']:,.0f} | "
              f"{row['ratio']:.3f} |")
        rows.append(row)
    return rows


def vector_table(sizes: list[int], threads: list[int], env_steps: int, async_max: int,
                 repeats: int) -> list[dict]:
    """Env steps/s per vectorization at each N, with MuJoCo's own batch as reference.

    The native env and ``mujoco.batch`` run at each thread count of ``threads``; the
    others are single-threaded by construction (Async/Subproc use one process per env).
    """
    from gymnasium.envs.registration import load_env_creator
    from gymnasium.vector import AsyncVectorEnv, SyncVectorEnv
    from stable_baselines3.common.vec_env import SubprocVecEnv

    vector_env = load_env_creator(gym.spec(ENV["id"]).vector_entry_point)
    frame_skip = gym.make(ENV["id"]).unwrapped.frame_skip
    rows = []
    for n in sizes:
        steps = max(5, env_steps // n)
        row: dict = {"num_envs": n}
        for t in threads:
            row[f"native_{t}t"] = _vector_rate(vector_env(num_envs=n, num_threads=t), n,
                                               steps, repeats)
            row[f"mujoco_batch_substeps_{t}t"] = _batch_rate(n, t, steps * frame_skip, repeats)
            row[f"native_substeps_over_batch_{t}t"] = (
                row[f"native_{t}t"] * frame_skip / row[f"mujoco_batch_substeps_{t}t"])
        row["sync"] = _vector_rate(SyncVectorEnv([_make_duck] * n), n, steps, repeats)
        row["async"] = (_vector_rate(AsyncVectorEnv([_make_duck] * n), n, steps)
                        if n <= async_max else None)
        row["sb3_subproc"] = (_vector_rate(SubprocVecEnv([_make_duck] * n), n, steps)
                              if n == 2 else None)
        row["swimmer_sync"] = _vector_rate(
            SyncVectorEnv([lambda: gym.make("Swimmer-v5")] * n), n, steps, repeats)
        best_native = max(row[f"native_{t}t"] for t in threads)
        row["native_over_sync"] = best_native / row["sync"]
        rows.append(row)
        print(_format_row(row, _columns(threads)), flush=True)
    return rows


def ppo_frames_per_second(presets: list[str], timesteps: int) -> dict[str, float]:
    """PPO training frames/s of each ``duck-train`` preset (``fast``, the default, and
    ``zoo``) on the native VecEnv, one after the other in this process (rollouts and
    updates, ``timesteps`` env steps each; no eval, no checkpoints)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.training.config import algo_kwargs, default_config
    from agents.training.envs import make_vec_env

    rates = {}
    for preset in presets:
        config = default_config("ppo", preset)
        torch.set_num_threads(config["torch_threads"])
        venv = VecNormalize(make_vec_env(config, stagger=config["stagger_episodes"]),
                            gamma=config["hyperparams"]["gamma"], **config["normalize"])
        model = PPO(env=venv, seed=0, device="cpu", verbose=0, **algo_kwargs(config))
        start = time.perf_counter()
        model.learn(timesteps)
        rates[preset] = model.num_timesteps / (time.perf_counter() - start)
        venv.close()
        print(f"PPO {preset} preset: {rates[preset]:,.0f} frames/s over "
              f"{model.num_timesteps} steps", flush=True)
    return rates


def evaluation_seconds(repeats: int) -> dict[str, float]:
    """Seconds of one of duck-train's in-training evaluations (a deterministic 30-s
    episode through SB3's ``evaluate_policy`` on the native evaluation env, N = 1, one
    kernel thread) with the model's own ``predict`` and with the lean
    :class:`agents.policies.mean_action.MeanActionModel`, interleaved, best of ``repeats``;
    the two must swim the same episode to the last bit."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.policies.mean_action import MeanActionModel
    from agents.training.config import algo_kwargs, default_config
    from agents.training.envs import eval_config, make_vec_env

    config = default_config("ppo")
    torch.set_num_threads(config["torch_threads"])
    venv = VecNormalize(make_vec_env(eval_config(config), n_envs=1, kind="native"),
                        training=False, norm_reward=False)
    model = PPO(env=venv, seed=0, device="cpu", verbose=0, **algo_kwargs(config))
    predictors = {"sb3_predict": model, "mean_action": MeanActionModel(model)}
    best, returns = dict.fromkeys(predictors, np.inf), {}
    for _ in range(repeats):
        for name, predictor in predictors.items():
            venv.seed(10_000)
            start = time.perf_counter()
            episode_returns, _ = evaluate_policy(predictor, venv, n_eval_episodes=1,
                                                 deterministic=True,
                                                 return_episode_rewards=True)
            best[name] = min(best[name], time.perf_counter() - start)
            returns[name] = episode_returns[0]
    venv.close()
    if returns["sb3_predict"] != returns["mean_action"]:
        raise RuntimeError(f"the two predictors swam different episodes: {returns}")
    result = {f"evaluation_s_{name}": value for name, value in best.items()}
    result["ratio_evaluation_mean_action_to_sb3"] = best["mean_action"] / best["sb3_predict"]
    for key, value in result.items():
        print(f"{key}: {value:.3f}", flush=True)
    return result


def background_evaluation_seconds(steps: int, repeats: int) -> dict[str, float]:
    """Learning seconds of a ``steps``-step ``fast`` run (seed 0) with its evaluations in
    the training process and in a background worker, interleaved, ``repeats`` rounds
    (best and median); both must log the same evaluations (env steps, returns,
    distances) to the last digit."""
    import csv
    import tempfile

    from agents.training.config import resolve_config
    from agents.training.sb3 import train

    seconds: dict[str, list[float]] = {"inline": [], "background": []}
    logs: dict[str, list[dict[str, str]]] = {}
    for _ in range(repeats):
        for name in seconds:
            config = resolve_config("ppo", assignments=[
                f"total_timesteps={steps}", f"eval.background={str(name == 'background').lower()}"])
            with tempfile.TemporaryDirectory() as folder:
                summary = train(config, Path(folder) / "run", progress_bar=False,
                                final_eval=False)
                with open(Path(folder) / "run" / "eval_log.csv") as handle:
                    logs[name] = [{k: v for k, v in row.items() if k != "wall_s"}
                                  for row in csv.DictReader(handle)]
            seconds[name].append(summary["wall_s_this_session"])
            print(f"{name}: {seconds[name][-1]:.1f} s", flush=True)
        if logs["inline"] != logs["background"]:
            raise RuntimeError("the inline and background runs logged different evaluations")
    result = {}
    for name, values in seconds.items():
        result[f"learning_s_{name}_best"] = min(values)
        result[f"learning_s_{name}_median"] = float(np.median(values))
    result["ratio_background_to_inline_best"] = (result["learning_s_background_best"]
                                                 / result["learning_s_inline_best"])
    result["ratio_background_to_inline_median"] = (result["learning_s_background_median"]
                                                   / result["learning_s_inline_median"])
    for key, value in result.items():
        print(f"{key}: {value:.3f}", flush=True)
    return result


ENV = {"id": duck_env.ENV_ID}  # the env timed (set by --env-id)


def _make_duck() -> gym.Env:
    return gym.make(ENV["id"])  # worker processes re-import this module


def _columns(threads: list[int]) -> list[str]:
    per_thread = []
    for t in threads:
        per_thread += [f"native_{t}t", f"mujoco_batch_substeps_{t}t",
                       f"native_substeps_over_batch_{t}t"]
    return ["num_envs", *per_thread, "sync", "async", "sb3_subproc", "swimmer_sync",
            "native_over_sync"]


def _format_row(row: dict, columns: list[str]) -> str:
    cells = []
    for key in columns:
        value = row[key]
        if value is None:
            cells.append("—")
        elif isinstance(value, int) or value >= 10:
            cells.append(f"{value:,.0f}")
        else:
            cells.append(f"{value:.3f}")
    return "| " + " | ".join(cells) + " |"


def markdown(result: dict) -> str:
    """The results as Markdown: single-env figures, the vector table, PPO frames/s."""
    lines = ["| quantity | value |", "|---|---|"]
    for key, value in result.items():
        if not isinstance(value, (dict, list)):
            lines.append(f"| {key} | {value:,.3f} |" if isinstance(value, float) else
                         f"| {key} | {value} |")
    if "vector" in result:
        columns = _columns(result["vector_threads"])
        lines += ["", "env steps/s (all sub-envs); mujoco.batch: raw substeps/s, hydro off",
                  "", "| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
        lines += [_format_row(row, columns) for row in result["vector"]]
    if "ppo_frames_per_s" in result:
        lines += ["", "| PPO preset (native VecEnv) | frames/s |", "|---|---|"]
        lines += [f"| {k} | {v:,.0f} |" for k, v in result["ppo_frames_per_s"].items()]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=12000,
                        help="env steps per round (shorter rounds are noisier)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--vector", type=int, nargs="*", default=None,
                        help="also time vector envs at these N (e.g. 1 16 64 256)")
    parser.add_argument("--async-max", type=int, default=16,
                        help="largest N for AsyncVectorEnv (one process per env)")
    parser.add_argument("--threads", type=int, nargs="+", default=None,
                        help="thread counts of the native env and mujoco.batch "
                             "(default: 1 and the CPUs available)")
    parser.add_argument("--ppo-steps", type=int, default=0,
                        help="also time PPO training (fast and zoo presets) for this many "
                             "env steps on the native VecEnv")
    parser.add_argument("--evaluation", action="store_true",
                        help="also time one in-training evaluation with SB3's predict and "
                             "with the lean mean-action predict")
    parser.add_argument("--background-eval", type=int, default=0, metavar="STEPS",
                        help="also time a STEPS-step fast-preset run with its evaluations "
                             "in the training process and in a background worker")
    parser.add_argument("--markdown", type=Path, default=None)
    parser.add_argument("--onboard", type=int, nargs="*", default=None,
                        help="env counts (1: the single env) for the onboard-observation "
                             "cost table")
    parser.add_argument("--env-id", default=duck_env.ENV_ID,
                        choices=forward_env_ids())
    args = parser.parse_args(argv)
    ENV["id"] = args.env_id

    duck = gym.make(args.env_id).unwrapped
    duck.reset(seed=0)
    duck_numpy = gym.make(args.env_id, backend="numpy").unwrapped
    duck_numpy.reset(seed=0)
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

    def bare_control_steps(n: int) -> None:  # a control step of bare MuJoCo, one call
        for _ in range(n):
            mujoco.mj_step(raw.model, raw.data, nstep=duck.frame_skip)

    def swimmer_physics(n: int) -> None:  # Swimmer-v5's own mj_steps of a step, one call
        for _ in range(n):
            mujoco.mj_step(swimmer.model, swimmer.data, nstep=swimmer.frame_skip)

    def kernel_steps(n: int) -> None:  # a control step's substeps in one call, no env
        stepper, frame_skip = hydro.stepper, duck.frame_skip
        for _ in range(n):
            stepper.advance(None, frame_skip)

    timed = {
        "duck_env": (lambda n: duck_env_steps(n, duck), args.steps),
        "duck_env_numpy": (lambda n: duck_env_steps(n, duck_numpy), args.steps // 4),
        "raw_mj_step": (raw_steps, substeps),
        "duck_substep": (hydro_steps, substeps),
        "kernel_control_step": (kernel_steps, args.steps),
        "bare_control_step": (bare_control_steps, args.steps),
        "swimmer_v5": (lambda n: swimmer_steps(n, swimmer), args.steps),
        "swimmer_physics": (swimmer_physics, args.steps),
    }
    best = dict.fromkeys(timed, 0.0)
    for _ in range(args.repeats):
        for name, (fn, n) in timed.items():
            best[name] = max(best[name], _rate(fn, n))
    frame_skip = duck.frame_skip
    result = {
        "env_id": args.env_id,
        "backend": duck.sim.backend,
        "duck_env_steps_per_s": best["duck_env"],
        "duck_env_steps_per_s_numpy_backend": best["duck_env_numpy"],
        "duck_substeps_per_s_with_hydro": best["duck_substep"],
        "kernel_control_steps_per_s": best["kernel_control_step"],
        "raw_mj_step_per_s_hydro_off": best["raw_mj_step"],
        "bare_mujoco_control_steps_per_s": best["bare_control_step"],
        "swimmer_v5_steps_per_s": best["swimmer_v5"],
        "swimmer_v5_physics_steps_per_s": best["swimmer_physics"],
        "frame_skip": frame_skip,
        "timestep_ms": duck.config.timestep * 1e3,
        "ratio_env_to_swimmer": best["duck_env"] / best["swimmer_v5"],
        # the most a single env could reach with no Python at all
        "ratio_kernel_floor_to_swimmer": best["kernel_control_step"] / best["swimmer_v5"],
        # MuJoCo's part of that: 16 substeps of the vehicle without water
        "ratio_bare_mujoco_to_swimmer": best["bare_control_step"] / best["swimmer_v5"],
        # how much of a Swimmer-v5 step is its physics (the rest: Gymnasium's Python)
        "share_of_swimmer_step_in_physics": best["swimmer_v5"] / best["swimmer_physics"],
        "share_of_env_step_in_kernel": best["duck_env"] / best["kernel_control_step"],
        "ratio_env_compiled_to_numpy": best["duck_env"] / best["duck_env_numpy"],
        "ratio_env_substeps_to_raw": best["duck_env"] * frame_skip / best["raw_mj_step"],
        "ratio_hydro_substep_to_raw": best["duck_substep"] / best["raw_mj_step"],
        "share_of_env_step_in_substeps": best["duck_env"] * frame_skip / best["duck_substep"],
    }
    width = max(map(len, result))
    for key, value in result.items():
        print(f"{key:<{width}}  {value:,.3f}" if isinstance(value, float) else
              f"{key:<{width}}  {value}")
    if args.vector:
        threads = args.threads or sorted({1, available_cpus()})
        columns = _columns(threads)
        print("\nenv steps/s (all sub-envs); mujoco.batch: raw substeps/s, hydro off")
        print("| " + " | ".join(columns) + " |\n|" + "---|" * len(columns))
        result["vector_threads"] = threads
        result["vector"] = vector_table(args.vector, threads, args.steps, args.async_max,
                                        args.repeats)
    if args.onboard:
        result["onboard"] = onboard_table(args.onboard, args.steps, args.repeats)
    if args.ppo_steps:
        result["ppo_frames_per_s"] = ppo_frames_per_second(["fast", "zoo"], args.ppo_steps)
    if args.evaluation:
        result.update(evaluation_seconds(args.repeats))
    if args.background_eval:
        result.update(background_evaluation_seconds(args.background_eval, args.repeats))
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2))
    if args.markdown is not None:
        args.markdown.write_text(markdown(result))


if __name__ == "__main__":
    main()
