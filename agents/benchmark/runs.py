"""Run a multi-seed training benchmark: every setting × env × seed as one duck-train run,
its evaluations written as raw CSVs.

Each run trains with :func:`agents.training.sb3.train` (no end-of-run comparison), then its
best policy is scored over the usual seeded episodes (seeds 0-9, as ``duck-train``'s own
comparison): the 30-s distance (m), the hull's depth change (m, up positive) and lateral
drift (m) over the episode. The folder gets ``runs.json`` (what ran, on what machine, with
which package versions and threads; per run its figures and throughput) and
``raw/<run>.csv`` (``env_steps, wall_s, return, metric``: one row per evaluation during
training; the metric is the 30-s distance). The best policy is the run's delivered gait
(``final`` in ``runs.json``); its last policy is scored too (``last``).
"""

from __future__ import annotations

import csv
import json
import os
import platform
import shutil
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

import duck_env
from agents.evaluation.tasks import judged_by_task
from agents.training.config import resolve_config
from agents.training.run_files import EVAL_LOG
from agents.training.sb3 import train
from duck_env.simulation.cpus import available_cpus

# 1.5 × the paper's faster drive (t0 = 1 s: 5.75 m in 30 s, README), the gait criterion
PAPER_DRIVE_DISTANCE = 5.75  # m
THRESHOLD = 1.5 * PAPER_DRIVE_DISTANCE  # 8.625 m
# the paper's drive at t0 = 1 s on each env version's vehicle (m in 30 s): v0's swims
# 1.245 m (docs/v0.md, duck-evaluate --env-id duck_env/DuckSwim-v0)
PAPER_DRIVE_DISTANCES = {0: 1.245, 1: PAPER_DRIVE_DISTANCE}


def threshold_of(env_id: str) -> float:
    """The gait criterion on ``env_id`` (m in 30 s): 1.5 × the paper's drive at t0 = 1 s
    on that env's vehicle (its version's: v0's is not v1's)."""
    return 1.5 * PAPER_DRIVE_DISTANCES[duck_env.version_of(env_id).number]


@dataclass(frozen=True)
class Setting:
    """One trained configuration: a label, the algorithm, its preset and any ``a.b=v``
    assignments (as ``duck-train --set``)."""

    label: str
    algo: str = "ppo"
    preset: str | None = None
    assignments: tuple[str, ...] = field(default_factory=tuple)


OFF_POLICY_BUDGET = ("stop.wall_s=150", "eval.freq=5000")

SETTINGS: dict[str, Setting] = {
    "ppo-fast": Setting("PPO fast", "ppo", "fast"),
    # the zoo's settings are timed to the threshold only: they need 1 M steps to finish
    # (at most 450k steps: the slowest of five seeds needed 420k)
    "ppo-zoo": Setting("PPO zoo (to the threshold)", "ppo", "zoo",
                       (f"stop.distance={THRESHOLD}", "total_timesteps=450000")),
    # off-policy: one gradient step per vector step is out of reach of PPO's step budget
    # here, so each gets the same wall-time budget (evaluated often enough to stop near it)
    "sac": Setting("SAC (zoo MuJoCo settings, 150 s)", "sac", None, OFF_POLICY_BUDGET),
    "td3": Setting("TD3 (zoo MuJoCo settings, 150 s)", "td3", None, OFF_POLICY_BUDGET),
}


# The open-loop references of the forward task: the paper's drive, the bang-bang strokes
# and the best stroke CMA-ES found (scripts/search_stroke.py; committed)
CMA_STROKE = Path(__file__).resolve().parents[1] / "pretrained" / "cma_stroke_duckswim_v1"


def baselines() -> dict[str, tuple[str, Callable[[Any], Any] | Path]]:
    """name -> (label, policy folder or builder) of the forward task's open-loop strokes."""
    from agents.evaluation.limits import HarshDrive
    from agents.policies.sinusoidal import SinusoidalPolicy

    found = {"cma-stroke": ("CMA-ES open-loop stroke (Fourier, 3 harmonics per foot)",
                            CMA_STROKE)} if CMA_STROKE.exists() else {}
    return {
        "paper-t0-1": ("paper's drive, t0 = 1 s", lambda env: SinusoidalPolicy(env, period_s=1.0)),
        "paper-t0-2": ("paper's drive, t0 = 2 s", lambda env: SinusoidalPolicy(env, period_s=2.0)),
        "bang-bang": ("bang-bang (±1, switching every 0.1 s)",
                      lambda env: HarshDrive("bang_bang", env.unwrapped.dt)),
        "bang-bang-antiphase": ("bang-bang, feet in antiphase",
                                lambda env: HarshDrive("bang_bang_antiphase", env.unwrapped.dt)),
        **found,
    }


def score_baselines(env_ids: list[str], episodes: int = 10,
                    scored: list[dict[str, Any]] | None = None) -> list[dict[str, Any]]:
    """The open-loop strokes scored as the runs' gaits are, on the forward-task envs; rows
    already in ``scored`` (a previous call's, by name) are kept, not scored again."""
    kept = {row["name"]: row for row in scored or []}
    rows = []
    for env_id in env_ids:
        if judged_by_task(duck_env.task_of(env_id)):
            continue  # the strokes swim straight on; such tasks name their own baselines
        for name, (label, policy) in baselines().items():
            if isinstance(policy, Path) and searched_env(policy) != env_id:
                continue  # a searched stroke is scored on the env it was searched on
            row_name = f"{name}_{env_id.split('/')[-1]}"
            rows.append(kept.get(row_name) or {
                "name": row_name, "baseline": name, "label": label, "env_id": env_id,
                "final": gait_figures(env_id, policy, {}, episodes)})
    return rows


def searched_env(folder: Path) -> str:
    """The env an open-loop stroke folder was searched on (its stroke.json's record)."""
    search = json.loads((folder / "stroke.json").read_text()).get("info", {}).get("search", {})
    return search.get("env_id", duck_env.ENV_ID)


def versions() -> dict[str, str]:
    """Versions of the packages a result depends on."""
    out = {"python": platform.python_version()}
    for name in ("duck_env", "mujoco", "gymnasium", "stable_baselines3", "torch", "numpy"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def machine(torch_threads: int) -> dict[str, Any]:
    """The CPU and the thread counts the runs used."""
    model = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": model, "cpus": os.cpu_count(), "available_cpus": available_cpus(),
            "torch_threads": torch_threads, "platform": platform.platform(),
            "kernel_threads": "min(available CPUs, n_envs) (the native vector env's default)"}


def gait_figures(env_id: str, policy: Path | Callable[[Any], Any], env_kwargs: dict[str, Any],
                 episodes: int = 10) -> dict[str, float]:
    """Mean over ``episodes`` seeded episodes (seeds 0, 1, ...) of the policy's 30-s
    distance (m), the hull's depth change (m, z end - start, up positive) and lateral
    drift (m, y end - start). ``policy``: a policy folder (``agents.load_policy``) or a
    function of the env that builds one (a baseline)."""
    import gymnasium as gym

    from agents.evaluation.rollouts import rollout
    from agents.policies.loading import load_policy
    from agents.training.settings import build_env_kwargs

    env = gym.make(env_id, **build_env_kwargs(env_kwargs, single=True))
    policy = policy(env) if callable(policy) else load_policy(policy, env)
    start = env.unwrapped.init_qpos[:3]  # the hull's reset position (m): no reset noise
    distance, depth, drift = [], [], []
    for seed in range(episodes):
        summary, _ = rollout(env, policy, seed=seed)
        end = env.unwrapped.data.qpos[:3]  # the hull's free joint after the last step
        distance.append(summary.distance)
        depth.append(float(end[2] - start[2]))
        drift.append(float(end[1] - start[1]))
    env.close()
    return {"metric": float(np.mean(distance)), "distance_min": float(np.min(distance)),
            "depth_change": float(np.mean(depth)), "lateral_drift": float(np.mean(drift)),
            "episodes": episodes}


def write_raw_csv(eval_log: Path, path: Path) -> int:
    """``eval_log.csv`` of a run as the benchmark's raw rows; returns their count."""
    with open(eval_log, newline="") as handle:
        rows = list(csv.DictReader(handle))
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["env_steps", "wall_s", "return", "metric"])
        for row in rows:
            writer.writerow([row["timesteps"], row["wall_s"], row["mean_return"],
                             row["mean_distance"]])
    return len(rows)


def run_benchmark(settings: list[str], env_ids: list[str], seeds: list[int], out: str | Path,
                  *, assignments: list[str] | None = None,
                  final_episodes: int = 10) -> dict[str, Any]:
    """Train every setting × env × seed in ``out`` (each run in ``out/runs/<name>``) and
    write ``out/runs.json`` and ``out/raw/<name>.csv``; ``assignments`` (``a.b=v``) apply
    to every run after the setting's own; then score the open-loop baselines
    (:func:`score_baselines`). Runs and baselines already in ``runs.json`` are kept, not
    re-run, so a killed benchmark continues where it stopped."""
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    for name in settings:
        if name not in SETTINGS:
            raise ValueError(f"setting {name!r} is not one of {sorted(SETTINGS)}")
    index_path = out / "runs.json"
    index = (json.loads(index_path.read_text()) if index_path.exists()
             else {"created": time.strftime("%Y-%m-%dT%H:%M:%S"), "runs": []})
    threads = resolve_config("ppo")["torch_threads"]
    index.update({"versions": versions(), "machine": machine(threads)})
    index.pop("threshold", None)  # each run carries its env's own (threshold_of)
    done = {run["name"] for run in index["runs"]}
    cases = [(s, e, k) for s in settings for e in env_ids for k in seeds]
    for setting_name, env_id, seed in tqdm(cases, desc="benchmark runs", unit="run"):
        setting = SETTINGS[setting_name]
        name = f"{setting_name}_{env_id.split('/')[-1]}_seed{seed}"
        if name in done:
            continue
        config = resolve_config(setting.algo, overrides={"env_id": env_id, "seed": seed},
                                assignments=[*setting.assignments, *(assignments or [])],
                                preset=setting.preset)
        run_dir = out / "runs" / name
        if run_dir.exists():  # a run killed before it was indexed: start it again
            shutil.rmtree(run_dir)
        started = time.time()
        summary = train(config, run_dir, progress_bar=False, final_eval=False)
        process_wall = time.time() - started
        raw = Path("raw") / f"{name}.csv"
        write_raw_csv(run_dir / EVAL_LOG, out / raw)
        index["runs"].append({
            "name": name, "setting": setting_name, "label": setting.label,
            "algo": setting.algo, "preset": config.get("preset"), "env_id": env_id,
            "seed": seed, "setting_assignments": list(setting.assignments),
            "assignments": list(assignments or []),
            "metric": "30-s distance", "metric_unit": "m", "threshold": threshold_of(env_id),
            "raw_csv": str(raw), "env_steps": summary["num_timesteps"],
            "train_wall_s": summary["wall_s_this_session"],
            "run_wall_s": round(process_wall, 1),
            "env_steps_per_s": summary["fps_this_session"],
            # the run's delivered gait (its best evaluation) and its last policy
            "final": gait_figures(env_id, run_dir / "best", config["env_kwargs"],
                                  final_episodes),
            "last": gait_figures(env_id, run_dir / "final", config["env_kwargs"],
                                 final_episodes),
            "setting_detail": asdict(setting),
        })
        index_path.write_text(json.dumps(index, indent=1))
    # as the runs: baselines already scored in runs.json are kept
    index["baselines"] = score_baselines(env_ids, final_episodes, index.get("baselines"))
    index_path.write_text(json.dumps(index, indent=1))
    return index
