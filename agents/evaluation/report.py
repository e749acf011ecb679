"""The duck-evaluate report: policies compared over seeded episodes, as Markdown, JSON
and plots, and the paper's baseline table.

A policy spec is ``baseline:period=T,amplitude=S0[,phase=deg,kp=..,kd=..]`` or
``model:PATH`` (a policy folder or model zip, loaded by ``agents.load_policy``).
"""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import duck_env  # registers the envs
from agents.evaluation.rollouts import PolicyEvaluation, RunSummary, evaluate, rollout
from agents.policies.sinusoidal import SinusoidalPolicy

COLUMNS = (
    ("period (s)", None),
    ("{seconds:g}-s distance (m)", "distance"),
    ("mean speed (m/s)", "mean_speed"),
    ("mean power (W)", "mean_power"),
    ("cost of transport (J/m)", "cost_of_transport"),
    ("electrical cost of transport (J/m)", "electrical_cost_of_transport"),
    ("peak stop torque (N·m)", "peak_stop_force"),
)


def markdown_table(rows: list[tuple[float, RunSummary]]) -> str:
    """Render (period, summary) rows as a Markdown table (episode length from the runs)."""
    seconds = rows[0][1].duration if rows else 30.0
    lines = ["| " + " | ".join(name.format(seconds=seconds) for name, _ in COLUMNS) + " |",
             "|" + "---|" * len(COLUMNS)]
    for period, summary in rows:
        values = [f"{period:g}"] + [f"{getattr(summary, key):.4g}" for _, key in COLUMNS[1:]]
        lines.append("| " + " | ".join(values) + " |")
    return "\n".join(lines)


BASELINE_KEYS = {"period": "period_s", "amplitude": "amplitude_deg", "phase": "phase_deg",
                 "kp": "kp", "kd": "kd"}
REPORT_COLUMNS = (
    ("{seconds:g}-s distance (m)", "distance"),
    ("mean speed (m/s)", "mean_speed"),
    ("mean power (W)", "mean_power"),
    ("cost of transport (J/m)", "cost_of_transport"),
    ("electrical cost of transport (J/m)", "electrical_cost_of_transport"),
    ("return", "episode_return"),
)


def parse_policy_spec(spec: str, env: gym.Env, name: str | None = None) -> tuple[str, object]:
    """``baseline:period=1,amplitude=60`` or ``model:PATH`` (or a bare path) -> (name, policy)."""
    kind, _, rest = spec.partition(":")
    if kind == "baseline":
        kwargs = {}
        for item in filter(None, rest.split(",")):
            key, _, value = item.partition("=")
            if key.strip() not in BASELINE_KEYS:
                raise ValueError(f"{spec!r}: unknown baseline key {key!r} "
                                 f"(use {', '.join(BASELINE_KEYS)})")
            kwargs[BASELINE_KEYS[key.strip()]] = float(value)
        policy = SinusoidalPolicy(env, **kwargs)
        label = name or (f"paper's drive t0 = {policy.period:g} s, "
                         f"S0 = {np.degrees(policy.amplitude):g}°")
        return label, policy
    from agents.policies.loading import load_policy

    path = rest if kind == "model" else spec
    policy = load_policy(path, env)
    config = getattr(policy, "config", None)
    algo = "open-loop stroke" if config is None else str(config.get("algo", "model")).upper()
    return name or f"{algo} ({Path(path).name})", policy


def _fmt(stat: dict[str, float]) -> str:
    return f"{stat['mean']:.4g} ± {stat['std']:.2g}"


def report_table(evaluations: list[PolicyEvaluation], seconds: float) -> str:
    """Markdown table: mean ± std over episodes, and the steady gait of the first run."""
    head = (["policy", "episodes"] + [c.format(seconds=seconds) for c, _ in REPORT_COLUMNS]
            + ["stroke period (s)", "amplitude L/R (°)", "phase R−L (°)"])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for ev in evaluations:
        stats, gait = ev.stats(), ev.as_dict()["gait"]
        row = [ev.name, str(len(ev.summaries))] + [_fmt(stats[k]) for _, k in REPORT_COLUMNS]
        phase = gait["phase_right_minus_left_deg"]
        row += [f"{gait['period_s']:.3g}",
                "/".join(f"{a:.0f}" for a in gait["amplitude_deg"]),
                f"{0.0 if abs(phase) < 0.5 else phase:.0f}"]  # no "-0"
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def evaluate_and_report(
    specs: list[str],
    episodes: int = 1,
    seed: int = 0,
    out: str | Path | None = None,
    env_kwargs: dict | None = None,
    names: list[str | None] | None = None,
    seconds: float = 30.0,
    reset_noise_scale: float | None = None,
    quiet: bool = False,
    env_id: str = duck_env.ENV_ID,
) -> dict:
    """Evaluate each policy spec over ``episodes`` seeded runs on the same env; print the
    table and, if ``out``, write ``results.md``, ``results.json``, ``comparison.png``
    (one column per policy) and ``distance.png``. Returns the JSON-able results."""
    env_kwargs = dict(env_kwargs or {})
    env_kwargs.setdefault("episode_seconds", seconds)
    if reset_noise_scale is not None:
        env_kwargs["reset_noise_scale"] = reset_noise_scale
    env = duck_env.make(env_id, **env_kwargs)
    names = list(names or []) + [None] * (len(specs) - len(names or []))
    evaluations = []
    for spec, name in tqdm(list(zip(specs, names, strict=True)), desc="policies",
                           unit="policy", disable=quiet):
        label, policy = parse_policy_spec(spec, env, name)
        evaluations.append(evaluate(env, policy, episodes=episodes, seed=seed, name=label))
    noise = env.unwrapped.reset_noise_scale
    seconds = env.unwrapped.episode_seconds
    env.close()
    table = report_table(evaluations, seconds)
    header = (f"{episodes} episode(s) per policy, seeds {seed}..{seed + episodes - 1}, "
              f"{seconds:g} s simulated, reset_noise_scale = {noise:g}; "
              "mean ± std over episodes")
    if not quiet:
        print(f"\n{header}\n\n{table}")
    results = {
        "settings": {"episodes": episodes, "seed": seed, "episode_seconds": seconds,
                     "reset_noise_scale": noise, "specs": specs},
        "policies": [{"spec": spec, **ev.as_dict()} for spec, ev in zip(specs, evaluations,
                                                                          strict=True)],
    }
    if out is not None:
        from agents.evaluation.plots import (  # matplotlib: [train] extra
            plot_comparison,
            plot_distance,
        )

        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "results.md").write_text(f"{header}\n\n{table}\n")
        (out / "results.json").write_text(json.dumps(json_safe(results), indent=2))
        plot_comparison(evaluations, out / "comparison.png")
        plot_distance(evaluations, out / "distance.png")
        if not quiet:
            print(f"\nwrote {out}/results.md, results.json, comparison.png, distance.png")
    return results


def json_safe(value):
    """JSON-safe copy: inf/nan become null (strict JSON has neither)."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def baseline_rows(periods: list[float], amplitude_deg: float = 60.0, seconds: float = 30.0,
                  seed: int = 0, reset_noise_scale: float = 0.0,
                  env_kwargs: dict | None = None, env_id: str = duck_env.ENV_ID,
                  quiet: bool = False) -> list[tuple[float, RunSummary]]:
    """One deterministic run of the paper's drive per stroke period: (period, summary)
    rows for :func:`markdown_table`."""
    env = duck_env.make(env_id, episode_seconds=seconds,
                        reset_noise_scale=reset_noise_scale, **(env_kwargs or {}))
    rows = []
    for period in tqdm(periods, desc="baseline runs", unit="run", disable=quiet):
        policy = SinusoidalPolicy(env, amplitude_deg=amplitude_deg, period_s=period)
        summary, _ = rollout(env, policy, seed=seed)
        rows.append((period, summary))
    env.close()
    return rows
