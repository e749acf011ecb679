"""Roll out a policy on DuckSwim-v0 and summarize the run (distance, power, cost of transport)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import gymnasium as gym
import numpy as np


@dataclass(frozen=True)
class RunSummary:
    """Figures of one episode. Powers and energies are the two shafts together."""

    distance: float  # m, hull x displacement over the episode
    duration: float  # s, simulated
    mean_speed: float  # m/s, distance / duration
    mean_power: float  # W, mean shaft mechanical power
    positive_work: float  # J, shaft work with negative (regenerative) parts counted as 0
    cost_of_transport: float  # J/m, positive_work / distance (inf if distance <= 0)
    peak_stop_force: float  # N·m, largest stop torque seen at a control step
    episode_return: float
    diverged: bool

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def rollout(
    env: gym.Env, policy: Any, seed: int | None = 0, record: bool = False
) -> tuple[RunSummary, dict[str, np.ndarray]]:
    """Run one episode of ``policy`` (SB3-style ``predict``) on ``env``.

    Returns the summary and, if ``record``, per-step arrays (``time``, ``x_position``,
    ``shaft_angle``, ``fin_angle``, ``power``, ``stop_force``, ``fin_force``).
    """
    obs, info = env.reset(seed=seed)
    dt = env.unwrapped.dt
    x0, state, start = info["x_position"], None, np.ones(1, dtype=bool)
    keys = ("time", "x_position", "shaft_angle", "fin_angle", "power", "stop_force", "fin_force")
    trace: dict[str, list] = {k: [] for k in keys}
    total_power, positive_work, peak_stop, ret = 0.0, 0.0, 0.0, 0.0
    steps, diverged, done = 0, False, False
    while not done:
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros(1, dtype=bool)
        obs, reward, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        diverged = diverged or bool(info["diverged"])
        ret += reward
        steps += 1
        total_power += float(np.sum(info["power"]))
        positive_work += float(np.sum(np.maximum(info["power"], 0.0))) * dt
        peak_stop = max(peak_stop, float(np.max(info["stop_force"])))
        if record:
            for k in keys:
                trace[k].append(np.copy(info[k]))
    distance = info["x_position"] - x0
    duration = info["time"]
    summary = RunSummary(
        distance=distance,
        duration=duration,
        mean_speed=distance / duration,
        mean_power=total_power / max(steps, 1),
        positive_work=positive_work,
        cost_of_transport=positive_work / distance if distance > 0 else float("inf"),
        peak_stop_force=peak_stop,
        episode_return=ret,
        diverged=diverged,
    )
    return summary, {k: np.asarray(v) for k, v in trace.items()}
