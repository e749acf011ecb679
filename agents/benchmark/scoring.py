"""Score a gait as the benchmark reports it, and the references it is set beside.

A forward-task gait: the 30-s distance, the hull's depth change and lateral drift, the
electrical cost of transport, over seeded episodes (:func:`gait_figures`). A task gait:
the fraction of episodes passing the task's own success test (:func:`task_figures`). The
references are the open-loop strokes on the forward task (the paper's drive, bang-bang,
the CMA-ES stroke) and the task's scripted baseline on the others
(:func:`score_baselines`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import duck_env
from agents.evaluation.tasks import judged_by_task
from agents.policies.loading import trained_env

# the best stroke CMA-ES found (scripts/search_stroke.py; committed)
CMA_STROKE = Path(__file__).resolve().parents[1] / "pretrained" / "cma_stroke_duckswim_v1"

PolicySource = Path | Callable[[Any], Any]  # a policy folder, or a builder given the env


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
    """The references scored as the runs' gaits are, on each of ``env_ids``: the open-loop
    strokes on the forward task, the task's scripted baseline (``baseline_policy``) where
    the task has its own success test (over ``2 * episodes`` episodes, as the task runs'
    gaits). Rows already in ``scored`` (a previous call's, by name) are kept."""
    from agents.policies.baseline import baseline_label, baseline_policy

    kept = {row["name"]: row for row in scored or []}
    rows = []
    for env_id in env_ids:
        short = env_id.split("/")[-1]
        if judged_by_task(duck_env.task_of(env_id)):
            row_name = f"task-baseline_{short}"
            if row_name not in kept:
                env = duck_env.make(env_id)
                label = baseline_label(env)
                env.close()
                kept[row_name] = {"name": row_name, "baseline": "task-baseline",
                                  "label": label, "env_id": env_id,
                                  "final": task_figures(env_id, baseline_policy, {},
                                                        2 * episodes)}
            rows.append(kept[row_name])
            continue
        for name, (label, policy) in baselines().items():
            if isinstance(policy, Path) and searched_env(policy) != env_id:
                continue  # a searched stroke is scored on the env it was searched on
            row_name = f"{name}_{short}"
            rows.append(kept.get(row_name) or {
                "name": row_name, "baseline": name, "label": label, "env_id": env_id,
                "final": gait_figures(env_id, policy, {}, episodes)})
    # another env's references stay: a later call may run fewer envs
    return rows + [row for row in scored or [] if row["env_id"] not in env_ids]


def searched_env(folder: Path) -> str:
    """The env an open-loop stroke folder was searched on (its stroke.json's record)."""
    return trained_env(folder)[0]


def gait_figures(env_id: str, policy: PolicySource, env_kwargs: dict[str, Any],
                 episodes: int = 10) -> dict[str, float]:
    """Mean over ``episodes`` seeded episodes (seeds 0, 1, ...) of the policy's 30-s
    distance (m), the hull's depth change (m, z end - start, up positive) and lateral
    drift (m, y end - start); the electrical cost of transport (J/m, all episodes' energy
    over their distance). ``policy``: a policy folder (``agents.load_policy``) or a
    function of the env that builds one (a baseline)."""
    import gymnasium as gym

    from agents.evaluation.rollouts import rollout
    from agents.policies.loading import load_policy
    from agents.training.settings import build_env_kwargs

    env = gym.make(env_id, **build_env_kwargs(env_kwargs, single=True))
    policy = policy(env) if callable(policy) else load_policy(policy, env)
    start = env.unwrapped.init_qpos[:3]  # the hull's reset position (m): no reset noise
    distance, depth, drift, energy = [], [], [], []
    for seed in range(episodes):
        summary, _ = rollout(env, policy, seed=seed)
        end = env.unwrapped.data.qpos[:3]  # the hull's free joint after the last step
        distance.append(summary.distance)
        energy.append(summary.electrical_energy)
        depth.append(float(end[2] - start[2]))
        drift.append(float(end[1] - start[1]))
    env.close()
    total = float(np.sum(distance))
    return {"metric": float(np.mean(distance)), "distance_min": float(np.min(distance)),
            "depth_change": float(np.mean(depth)), "lateral_drift": float(np.mean(drift)),
            "cost_of_transport": float(np.sum(energy)) / total if total > 0 else float("nan"),
            "episodes": episodes}


def task_figures(env_id: str, policy: PolicySource, env_kwargs: dict[str, Any],
                 episodes: int = 20) -> dict[str, float]:
    """A task gait over ``episodes`` seeded episodes (seeds 0, 1, ...; the comparison's,
    :func:`agents.evaluation.tasks.compare`): ``metric``, the fraction that pass the
    task's success test; the count; the mean return; the electrical cost of transport
    (J/m, energy over the hull's path, all episodes together)."""
    from agents.evaluation.tasks import task_rollout
    from agents.policies.loading import load_policy
    from agents.training.settings import build_env_kwargs

    env = duck_env.make(env_id, **build_env_kwargs(env_kwargs, single=True))
    policy = policy(env) if callable(policy) else load_policy(policy, env)
    runs = [task_rollout(env, policy, seed)[0] for seed in range(episodes)]
    env.close()
    path = sum(run.path_length for run in runs)
    return {"metric": float(np.mean([run.success for run in runs])),
            "successes": int(sum(run.success for run in runs)), "episodes": episodes,
            "mean_return": float(np.mean([run.episode_return for run in runs])),
            "cost_of_transport": (sum(run.electrical_energy for run in runs) / path
                                  if path > 0 else float("nan"))}
