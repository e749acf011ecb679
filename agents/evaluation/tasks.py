"""Evaluate policies on DuckHeading-v1 and DuckWaypoint-v1: success, time, cost of transport.

For each seeded episode (:func:`task_rollout`):

* heading: the time the heading error first falls within ``HEADING_TOLERANCE`` (10°),
  the mean |error| from then on (holding), and success = within 10° at the end, averaged
  over the last ``HOLD_WINDOW`` (5 s);
* waypoint: success = arrival within the task's radius, and the time it took;
* both: the hull's horizontal path length (m), the servos' electrical energy (J) and the
  cost of transport, energy per path length (J/m).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import duck_env
from agents.evaluation.rollouts import positive_work
from duck_env.tasks import HoldHeading, ReachWaypoint

HEADING_TOLERANCE = math.radians(10.0)
HOLD_WINDOW = 5.0  # s


@dataclass(frozen=True)
class TaskRun:
    """Figures of one episode (NaN where a figure does not apply or was never reached)."""

    success: bool
    time_to_goal: float  # s: within 10° of the heading / at the waypoint
    hold_error_deg: float  # heading: mean |error| after first reaching 10° (degrees)
    final_distance: float  # waypoint: distance left at the end (m)
    path_length: float  # m, the hull's horizontal path
    electrical_energy: float  # J
    cost_of_transport: float  # J/m, electrical_energy / path_length
    episode_return: float
    diverged: bool

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def task_rollout(env: gym.Env, policy: Any, seed: int) -> tuple[TaskRun, np.ndarray]:
    """One episode of ``policy`` (SB3-style ``predict``) on a task env; also returns the
    hull's horizontal path (steps + 1, 2) (m)."""
    task = env.unwrapped.task
    heading = isinstance(task, HoldHeading)
    if not (heading or isinstance(task, ReachWaypoint)):
        raise ValueError(f"not a DuckHeading or DuckWaypoint env (task "
                         f"{type(task).__name__})")
    obs, info = env.reset(seed=seed)
    dt = env.unwrapped.dt
    path = [(info["x_position"], info["y_position"])]
    errors, times = [], []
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
        if heading:
            errors.append(abs(info["heading_error"]))
    path_xy = np.asarray(path)
    length = float(np.hypot(*np.diff(path_xy, axis=0).T).sum())
    nan = math.nan
    if heading:
        errors_arr, times_arr = np.asarray(errors), np.asarray(times)
        within = np.flatnonzero(errors_arr < HEADING_TOLERANCE)
        reached = len(within) > 0
        last = errors_arr[times_arr > times_arr[-1] - HOLD_WINDOW]
        run = TaskRun(
            success=bool(reached and last.mean() < HEADING_TOLERANCE),
            time_to_goal=float(times_arr[within[0]]) if reached else nan,
            hold_error_deg=float(np.degrees(errors_arr[within[0]:].mean())) if reached else nan,
            final_distance=nan, path_length=length, electrical_energy=energy,
            cost_of_transport=energy / length if length > 0 else math.inf,
            episode_return=ret, diverged=diverged)
    else:
        arrived = bool(terminated and not diverged)
        run = TaskRun(
            success=arrived, time_to_goal=float(info["time"]) if arrived else nan,
            hold_error_deg=nan, final_distance=float(info["distance_to_target"]),
            path_length=length, electrical_energy=energy,
            cost_of_transport=energy / length if length > 0 else math.inf,
            episode_return=ret, diverged=diverged)
    return run, path_xy


def summarize(runs: list[TaskRun]) -> dict[str, float]:
    """Success rate, and mean ± std of each figure over the runs where it applies."""
    out: dict[str, float] = {"episodes": len(runs),
                             "success_rate": float(np.mean([r.success for r in runs]))}
    for key in ("time_to_goal", "hold_error_deg", "final_distance", "path_length",
                "electrical_energy", "cost_of_transport", "episode_return"):
        values = np.array([getattr(r, key) for r in runs], dtype=float)
        values = values[np.isfinite(values)]
        out[f"{key}_mean"] = float(values.mean()) if len(values) else math.nan
        out[f"{key}_std"] = float(values.std()) if len(values) else math.nan
    out["diverged"] = float(any(r.diverged for r in runs))
    return out


def markdown_table(results: dict[str, dict[str, float]], heading: bool) -> str:
    """One row per policy of :func:`summarize` results."""
    goal = "time to within 10° (s)" if heading else "time to target (s)"
    extra = "mean error holding (°)" if heading else "distance left (m)"
    extra_key = "hold_error_deg" if heading else "final_distance"
    lines = [f"| policy | success | {goal} | {extra} | path (m) | electrical CoT (J/m) |",
             "|---|---|---|---|---|---|"]

    def cell(stats, key, digits):
        mean, std = stats[f"{key}_mean"], stats[f"{key}_std"]
        return "—" if not math.isfinite(mean) else f"{mean:.{digits}f} ± {std:.{digits}f}"

    for name, stats in results.items():
        lines.append(
            f"| {name} | {stats['success_rate'] * stats['episodes']:.0f}/{stats['episodes']:.0f}"
            f" | {cell(stats, 'time_to_goal', 1)} | {cell(stats, extra_key, 2)} | "
            f"{cell(stats, 'path_length', 2)} | {cell(stats, 'cost_of_transport', 1)} |")
    return "\n".join(lines)


def compare(env_id: str, models: list[str], episodes: int = 20, out: str | Path | None = None,
            randomize: bool = False, paths: int = 4, names: list[str] | None = None,
            env_kwargs: dict[str, Any] | None = None) -> dict[str, Any]:
    """Evaluate the steering baseline and each trained policy folder of ``models`` for
    ``episodes`` seeded episodes (seeds 0, 1, ...) on ``env_id``; with ``out``, write
    ``results.json``, ``results.md`` (the :func:`markdown_table`) and ``paths.png``."""
    from tqdm import tqdm

    from agents.evaluation.plots import plot_paths
    from agents.policies.loading import load_policy
    from agents.policies.steering import HeadingController

    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    env = duck_env.make(env_id, **{**(env_kwargs or {}), **({"randomize": True} if randomize
                                                        else {})})
    heading = isinstance(env.unwrapped.task, HoldHeading)
    policies = {"steering baseline (paper's drive, t0 = 1 s)": HeadingController(env)}
    names = names or [f"PPO ({_label(Path(folder))})" for folder in models]
    if len(set(names)) != len(names):
        raise ValueError(f"two policies share a name: {names}")
    for name, folder in zip(names, models, strict=True):
        policies[name] = load_policy(folder, env)
    results, drawn = {}, {}
    for name, policy in policies.items():
        runs = []
        for seed in tqdm(range(episodes), desc=name, leave=False):
            run, path = task_rollout(env, policy, seed)
            runs.append(run)
            if seed < paths:
                drawn.setdefault(name, []).append(path)
        results[name] = {"summary": summarize(runs), "runs": [r.as_dict() for r in runs]}
    table = markdown_table({n: r["summary"] for n, r in results.items()}, heading)
    report = {"env_id": env_id, "episodes": episodes, "randomize": randomize,
              "models": list(models), "table": table, "policies": results}
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "results.json").write_text(json.dumps(report, indent=2))
        (out / "results.md").write_text(table + "\n")
        plot_paths(drawn, env, out / "paths.png", env_id.split("/")[-1])
    env.close()
    return report


def _label(folder: Path) -> str:
    """A policy folder's name for tables: ``run/best`` for a run's best/ or final/."""
    return f"{folder.parent.name}/{folder.name}" if folder.name in ("best", "final") \
        else folder.name
