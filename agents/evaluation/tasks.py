"""Evaluate policies on a task env: its own figures and success test, time, cost of transport.

For each seeded episode (:func:`task_rollout`) the task judges the episode
(:meth:`duck_env.tasks.Task.episode_metrics`: on DuckHeading-v1 the time to within 10°
and the mean error holding, on DuckWaypoint-v1 arrival, its time and the distance left),
and every episode reports the hull's horizontal path length and displacement (m), the
servos' electrical energy (J) and the cost of transport, energy per path length (J/m).
Nothing here knows a task by type: a new task brings its figures with it.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import duck_env
from agents.evaluation.rollouts import positive_work
from duck_env.tasks import EpisodeRecord, Task


@dataclass(frozen=True)
class TaskRun:
    """Figures of one episode: the task's own (``figures``, NaN where never reached, also
    readable as attributes: ``run.time_to_goal``) and those of every episode."""

    success: bool
    path_length: float  # m, the hull's horizontal path
    displacement: float  # m, start to end, horizontal
    electrical_energy: float  # J
    cost_of_transport: float  # J/m, electrical_energy / path_length
    episode_return: float
    diverged: bool
    figures: dict[str, float] = field(default_factory=dict)

    def __getattr__(self, name: str) -> float:
        figures = self.__dict__.get("figures", {})
        if name in figures:
            return figures[name]
        raise AttributeError(name)

    def as_dict(self) -> dict[str, Any]:
        out = asdict(self)
        return {**out.pop("figures"), **out}


def judged_by_task(task: Task) -> bool:
    """The task has its own figures and success test (else: the distance swum)."""
    return task.metric_columns is not None


def forward_env_ids() -> list[str]:
    """duck_env's registered envs judged by the distance swum (no figures of their own)."""
    return [env_id for env_id in duck_env.ENV_IDS
            if not judged_by_task(duck_env.task_of(env_id))]


def judge(task: Task, times: list[float], series: dict[str, list[Any]], path: np.ndarray,
          *, terminated: bool, diverged: bool) -> dict[str, float]:
    """The task's figures of one finished episode (its :meth:`~duck_env.tasks.Task.
    episode_metrics`, ``"success"`` among them) from its steps: the clock after each step
    (s), each of the task's ``episode_info`` entries step by step, the hull's horizontal
    path (m), whether the last step terminated it and whether it diverged."""
    record = EpisodeRecord(time=np.asarray(times),
                           info={key: np.asarray(values) for key, values in series.items()},
                           path=np.asarray(path), terminated=terminated, diverged=diverged)
    return dict(task.episode_metrics(record))


def task_rollout(env: gym.Env, policy: Any, seed: int) -> tuple[TaskRun, np.ndarray]:
    """One episode of ``policy`` (SB3-style ``predict``) on a task env; also returns the
    hull's horizontal path (steps + 1, 2) (m)."""
    task = env.unwrapped.task
    if not judged_by_task(task):
        raise ValueError(f"{type(task).__name__} has no figures of its own (metric_columns "
                         f"is None): evaluate it by distance (agents.evaluation.report)")
    obs, info = env.reset(seed=seed)
    dt = env.unwrapped.dt
    path = [(info["x_position"], info["y_position"])]
    series: dict[str, list[Any]] = {key: [] for key in task.episode_info}
    times: list[float] = []
    energy, ret, diverged = 0.0, 0.0, False
    state, start, done = None, np.ones(1, dtype=bool), False
    terminated = False
    while not done:
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros(1, dtype=bool)
        obs, reward, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        ret += float(reward)
        diverged = diverged or bool(info["diverged"])
        energy += positive_work(info["electrical_power"], dt)
        path.append((info["x_position"], info["y_position"]))
        times.append(info["time"])
        for key, values in series.items():
            values.append(info[key])
    path_xy = np.asarray(path)
    length = float(np.hypot(*np.diff(path_xy, axis=0).T).sum())
    figures = judge(task, times, series, path_xy, terminated=bool(terminated),
                    diverged=diverged)
    run = TaskRun(success=bool(figures.pop("success")), path_length=length,
                  displacement=float(np.hypot(*(path_xy[-1] - path_xy[0]))),
                  electrical_energy=energy,
                  cost_of_transport=energy / length if length > 0 else math.inf,
                  episode_return=ret, diverged=diverged, figures=figures)
    return run, path_xy


def summarize(runs: list[TaskRun]) -> dict[str, float]:
    """Success rate, and mean ± std of each figure over the runs where it applies."""
    out: dict[str, float] = {"episodes": len(runs),
                             "success_rate": float(np.mean([r.success for r in runs]))}
    figures = list(dict.fromkeys(key for r in runs for key in r.figures))
    for key in (*figures, "path_length", "displacement", "electrical_energy",
                "cost_of_transport", "episode_return"):
        values = np.array([r.figures.get(key, math.nan) if key in figures else getattr(r, key)
                           for r in runs], dtype=float)
        values = values[np.isfinite(values)]
        out[f"{key}_mean"] = float(values.mean()) if len(values) else math.nan
        out[f"{key}_std"] = float(values.std()) if len(values) else math.nan
    out["diverged"] = float(any(r.diverged for r in runs))
    return out


def markdown_table(results: dict[str, dict[str, float]],
                   columns: tuple[tuple[str, str, int], ...]) -> str:
    """One row per policy of :func:`summarize` results: success, the task's ``columns``
    (its ``metric_columns``), path and cost of transport."""
    titles = "".join(f" {title} |" for _, title, _ in columns)
    lines = [f"| policy | success |{titles} path (m) | electrical CoT (J/m) |",
             "|---|---|" + "---|" * len(columns) + "---|---|"]

    def cell(stats, key, digits):
        mean, std = stats[f"{key}_mean"], stats[f"{key}_std"]
        return "—" if not math.isfinite(mean) else f"{mean:.{digits}f} ± {std:.{digits}f}"

    for name, stats in results.items():
        lines.append(
            f"| {name} | {stats['success_rate'] * stats['episodes']:.0f}/{stats['episodes']:.0f}"
            + "".join(f" | {cell(stats, key, digits)}" for key, _, digits in columns)
            + f" | {cell(stats, 'path_length', 2)} | {cell(stats, 'cost_of_transport', 1)} |")
    return "\n".join(lines)


def compare(env_id: str, models: list[str], episodes: int = 20, out: str | Path | None = None,
            randomize: bool = False, paths: int = 4, names: list[str] | None = None,
            env_kwargs: dict[str, Any] | None = None) -> dict[str, Any]:
    """Evaluate the steering baseline and each trained policy folder of ``models`` for
    ``episodes`` seeded episodes (seeds 0, 1, ...) on ``env_id``; with ``out``, write
    ``results.json``, ``results.md`` (the :func:`markdown_table`) and ``paths.png``."""
    from tqdm import tqdm

    from agents.evaluation.plots import plot_paths
    from agents.policies.baseline import baseline_label, baseline_policy
    from agents.policies.loading import load_policy, trained_env

    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    kwargs = {**(env_kwargs or {}), **({"randomize": True} if randomize else {})}
    env = duck_env.make(env_id, **kwargs)
    task = env.unwrapped.task
    policies = {baseline_label(env): (baseline_policy(env), env)}
    names = names or [f"PPO ({_label(Path(folder))})" for folder in models]
    if len(set(names)) != len(names):
        raise ValueError(f"two policies share a name: {names}")
    for name, folder in zip(names, models, strict=True):
        # the same task and water, observed as the policy was trained to read it (an
        # onboard gait with privileged entries for its critic has more of them)
        observation = trained_env(folder)[1]
        own = (env if all(kwargs.get(k) == v for k, v in observation.items())
               else duck_env.make(env_id, **{**kwargs, **observation}))
        policies[name] = (load_policy(folder, own), own)
    results, drawn = {}, {}
    for name, (policy, policy_env) in policies.items():
        runs = []
        for seed in tqdm(range(episodes), desc=name, leave=False):
            run, path = task_rollout(policy_env, policy, seed)
            runs.append(run)
            if seed < paths:
                drawn.setdefault(name, []).append(path)
        results[name] = {"summary": summarize(runs), "runs": [r.as_dict() for r in runs]}
    table = markdown_table({n: r["summary"] for n, r in results.items()}, task.metric_columns)
    report = {"env_id": env_id, "episodes": episodes, "randomize": randomize,
              "models": list(models), "table": table, "policies": results}
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "results.json").write_text(json.dumps(report, indent=2))
        (out / "results.md").write_text(table + "\n")
        plot_paths(drawn, env, out / "paths.png", env_id.split("/")[-1])
    for policy_env in {id(e): e for _, e in policies.values()}.values():
        policy_env.close()
    return report


def _label(folder: Path) -> str:
    """A policy folder's name for tables: ``run/best`` for a run's best/ or final/."""
    return f"{folder.parent.name}/{folder.name}" if folder.name in ("best", "final") \
        else folder.name
