"""Roll out a policy on DuckSwim and summarize the run (distance, power, cost of transport)."""

from __future__ import annotations

import math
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
    electrical_energy: float  # J, energy the servos drew (NaN on v0, which does not say)
    electrical_cost_of_transport: float  # J/m, electrical_energy / distance
    peak_stop_force: float  # N·m, largest stop torque seen at a control step
    episode_return: float
    diverged: bool

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def positive_work(power: np.ndarray, dt: float) -> float:
    """Shaft work (J) of power samples (W, any shape, each held for ``dt`` s), with the
    negative (regenerative) parts counted as 0: a servo does not recover energy."""
    return float(np.maximum(power, 0.0).sum() * dt)


def cost_of_transport(work: float, distance: float) -> float:
    """Energy per distance (J/m); inf unless the vehicle went forward."""
    return work / distance if distance > 0 else float("inf")


TRACE_KEYS = ("time", "x_position", "shaft_angle", "fin_angle", "power", "stop_torque",
              "fin_thrust", "shaft_speed", "shaft_torque", "servo_command")
V1_NAMES = {"stop_force": "stop_torque", "fin_force": "fin_thrust"}  # DuckSwim-v0's info keys


def rollout(
    env: gym.Env, policy: Any, seed: int | None = 0, record: bool = False
) -> tuple[RunSummary, dict[str, np.ndarray]]:
    """Run one episode of ``policy`` (SB3-style ``predict``) on ``env``.

    Returns the summary and, if ``record``, per-step arrays: the policy's ``action``
    (clipped to [-1, 1], as the env applies it) and ``time``, ``x_position``,
    ``shaft_angle``, ``fin_angle``, ``power``, ``stop_torque``, ``fin_thrust``; on v1 also
    ``shaft_speed``, ``shaft_torque`` and ``servo_command``. v0's info names
    (``stop_force``, ``fin_force``) are read under the v1 names.
    """
    obs, info = env.reset(seed=seed)
    dt = env.unwrapped.dt
    x0, state, start = info["x_position"], None, np.ones(1, dtype=bool)
    info = {V1_NAMES.get(k, k): v for k, v in info.items()}
    keys = [k for k in TRACE_KEYS if k in info]
    trace: dict[str, list] = {k: [] for k in ["action", *keys]}
    total_power, work, peak_stop, ret = 0.0, 0.0, 0.0, 0.0
    drawn = 0.0 if "electrical_power" in info else math.nan
    steps, diverged, done = 0, False, False
    while not done:
        action, state = policy.predict(obs, state=state, episode_start=start, deterministic=True)
        start = np.zeros(1, dtype=bool)
        obs, reward, terminated, truncated, info = env.step(action)
        info = {V1_NAMES.get(k, k): v for k, v in info.items()}
        done = terminated or truncated
        diverged = diverged or bool(info["diverged"])
        ret += reward
        steps += 1
        total_power += float(np.sum(info["power"]))
        work += positive_work(info["power"], dt)
        if "electrical_power" in info:
            drawn += positive_work(info["electrical_power"], dt)
        peak_stop = max(peak_stop, float(np.max(info["stop_torque"])))
        if record:
            trace["action"].append(np.clip(np.ravel(action), -1.0, 1.0))
            for k in keys:
                trace[k].append(np.copy(info[k]))
    distance = info["x_position"] - x0
    duration = info["time"]
    summary = RunSummary(
        distance=distance,
        duration=duration,
        mean_speed=distance / duration,
        mean_power=total_power / max(steps, 1),
        positive_work=work,
        cost_of_transport=cost_of_transport(work, distance),
        electrical_energy=drawn,
        electrical_cost_of_transport=cost_of_transport(drawn, distance),
        peak_stop_force=peak_stop,
        episode_return=ret,
        diverged=diverged,
    )
    return summary, {k: np.asarray(v) for k, v in trace.items()}


SUMMARY_KEYS = (
    "distance", "mean_speed", "mean_power", "positive_work", "cost_of_transport",
    "electrical_energy", "electrical_cost_of_transport", "peak_stop_force", "episode_return",
)


@dataclass
class PolicyEvaluation:
    """``episodes`` seeded runs of one policy: their summaries and the first run's trace."""

    name: str
    summaries: list[RunSummary]
    trace: dict[str, np.ndarray]
    seeds: list[int]

    def stats(self) -> dict[str, dict[str, float]]:
        """Mean, std (over episodes, ddof 0), min and max of each summary figure."""
        out = {}
        for key in SUMMARY_KEYS:
            values = np.array([getattr(s, key) for s in self.summaries], dtype=float)
            with np.errstate(invalid="ignore"):  # cost of transport is inf if distance <= 0
                std = float(np.std(values)) if np.isfinite(values).all() else float("nan")
            out[key] = {"mean": float(np.mean(values)), "std": std,
                        "min": float(np.min(values)), "max": float(np.max(values))}
        return out

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "episodes": len(self.summaries),
            "seeds": self.seeds,
            "stats": self.stats(),
            "gait": gait_stats(self.trace) if len(self.trace.get("time", ())) else {},
            "runs": [s.as_dict() for s in self.summaries],
            "diverged": any(s.diverged for s in self.summaries),
        }


def evaluate(
    env: gym.Env, policy: Any, episodes: int = 1, seed: int = 0, name: str = "policy"
) -> PolicyEvaluation:
    """``episodes`` rollouts with seeds ``seed, seed + 1, ...``; the first is recorded."""
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    summaries, trace = [], {}
    seeds = [seed + i for i in range(episodes)]
    for i, episode_seed in enumerate(seeds):
        summary, run_trace = rollout(env, policy, seed=episode_seed, record=i == 0)
        summaries.append(summary)
        if i == 0:
            trace = run_trace
    return PolicyEvaluation(name, summaries, trace, seeds)


def gait_stats(trace: dict[str, np.ndarray], settle_fraction: float = 0.5) -> dict[str, Any]:
    """What the shafts do in steady state (the last ``1 - settle_fraction`` of a trace).

    ``period_s``: fundamental period of the left shaft angle (peak of a zero-padded
    FFT); ``amplitude_deg`` and ``mean_deg``: half the peak-to-peak range and the
    mid-range of each shaft angle; ``phase_right_minus_left_deg``: phase of the right
    shaft's fundamental relative to the left's (0 = in phase, ±180 = alternating);
    ``fin_open_deg``: min and max fin opening per foot.
    """
    time = np.asarray(trace["time"], dtype=float)
    shaft = np.degrees(np.asarray(trace["shaft_angle"], dtype=float))
    fin = np.degrees(np.asarray(trace["fin_angle"], dtype=float))
    keep = time >= time[0] + settle_fraction * (time[-1] - time[0])
    t, shaft, fin = time[keep], shaft[keep], fin[keep]
    dt = float(np.median(np.diff(t)))
    centred = shaft - shaft.mean(axis=0)
    n_fft = 16 * int(2 ** np.ceil(np.log2(len(t))))
    spectrum = np.fft.rfft(centred, n=n_fft, axis=0)
    freqs = np.fft.rfftfreq(n_fft, dt)
    power = np.abs(spectrum[:, 0]) ** 2 + np.abs(spectrum[:, 1]) ** 2
    power[freqs < 1.0 / (t[-1] - t[0])] = 0.0  # skip DC and drift
    peak = int(np.argmax(power))
    f0 = float(freqs[peak])
    # Phase from a least-squares fit at f0 (exact for a sinusoid, independent of padding).
    basis = np.stack([np.cos(2 * np.pi * f0 * t), np.sin(2 * np.pi * f0 * t)], axis=1)
    coef, *_ = np.linalg.lstsq(basis, centred, rcond=None)
    phase = np.arctan2(-coef[1], coef[0])  # x ≈ A cos(ωt + phase)
    relative = float(np.degrees(np.angle(np.exp(1j * (phase[1] - phase[0])))))
    return {
        "period_s": 1.0 / f0 if f0 > 0 else float("inf"),
        "amplitude_deg": [float(v) for v in (shaft.max(axis=0) - shaft.min(axis=0)) / 2],
        "mean_deg": [float(v) for v in (shaft.max(axis=0) + shaft.min(axis=0)) / 2],
        "phase_right_minus_left_deg": relative,
        "fin_open_deg": [[float(fin[:, i].min()), float(fin[:, i].max())] for i in range(2)],
    }
