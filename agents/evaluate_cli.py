"""``duck-evaluate``: the paper's sinusoidal drive at t0 = 2 s and 1 s, as a table.

With no arguments it prints the baseline table (one deterministic run per period). With
``--policy`` / ``--model`` / ``--episodes`` / ``--out`` it evaluates any policies over N
seeded episodes and writes a Markdown + JSON table and plots::

    duck-evaluate --model agents/pretrained/ppo_duckswim_v1 --episodes 10 --out results/eval
    duck-evaluate --policy baseline:period=0.5,amplitude=60 --policy model:runs/x/best

A policy spec is ``baseline:period=T,amplitude=S0[,phase=deg,kp=..,kd=..]`` or
``model:PATH`` (a policy folder or model zip, loaded by ``agents.load_policy``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import duck_env  # registers the envs
from agents.evaluation import PolicyEvaluation, RunSummary, evaluate, rollout
from agents.sinusoidal import SinusoidalPolicy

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
    from agents.loading import load_policy

    path = rest if kind == "model" else spec
    policy = load_policy(path, env)
    algo = str(policy.config.get("algo", "model")).upper()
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
        from agents.plots import plot_comparison, plot_distance  # matplotlib: [train] extra

        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "results.md").write_text(f"{header}\n\n{table}\n")
        (out / "results.json").write_text(json.dumps(_finite(results), indent=2))
        plot_comparison(evaluations, out / "comparison.png")
        plot_distance(evaluations, out / "distance.png")
        if not quiet:
            print(f"\nwrote {out}/results.md, results.json, comparison.png, distance.png")
    return results


def _finite(value):
    """JSON-safe copy: inf/nan become null (strict JSON has neither)."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def _env_assignments(items: list[str]) -> dict:
    from agents.settings import build_env_kwargs, parse_assignment, set_path

    kwargs: dict = {}
    for text in items:
        path, value = parse_assignment(text)
        set_path(kwargs, path, value)
    return build_env_kwargs(kwargs)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--periods", type=float, nargs="+", default=[2.0, 1.0],
                        help="stroke periods t0 (s) of the baseline runs; the paper uses 2 "
                             "and 1 (ignored if --policy is given)")
    parser.add_argument("--amplitude-deg", type=float, default=60.0, help="S0 (degrees)")
    parser.add_argument("--seconds", type=float, default=30.0, help="episode length (s)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    parser.add_argument("--json", type=Path, default=None, help="also write the rows here")
    parser.add_argument("--policy", action="append", default=[], metavar="SPEC",
                        help="baseline:period=T,amplitude=S0[,phase=,kp=,kd=] or model:PATH; "
                             "repeatable")
    parser.add_argument("--model", action="append", default=[], metavar="PATH",
                        help="a trained policy folder or zip (agents.load_policy); repeatable; "
                             "compared with the baseline at --periods unless --policy is given. "
                             "A folder in the safe format (policy.pt, policy.json) loads "
                             "without unpickling; a bare SB3 .zip/.pkl is a pickle, and "
                             "loading one runs its code: load only models you trust")
    parser.add_argument("--episodes", type=int, default=1, help="seeded episodes per policy")
    parser.add_argument("--out", type=Path, default=None,
                        help="write results.md, results.json and plots into this folder")
    parser.add_argument("--reset-noise", type=float, default=None,
                        help="env reset_noise_scale; default 0 for the plain baseline table, "
                             "the env's 0.01 (the training distribution) otherwise")
    parser.add_argument("--env-id", default=duck_env.ENV_ID,
                        choices=[duck_env.ENV_ID, duck_env.ENV_ID_V0],
                        help=f"registered env to evaluate on (default {duck_env.ENV_ID}; the "
                             "committed v0 gait needs duck_env/DuckSwim-v0)")
    parser.add_argument("--env", action="append", default=[], metavar="KEY=VALUE",
                        help="env kwarg, e.g. ctrl_cost_weight=0.01 or config.rho=1025")
    args = parser.parse_args(argv)

    legacy = not (args.policy or args.model or args.out or args.episodes != 1)
    if not legacy:
        specs = list(args.policy) or [
            f"baseline:period={p},amplitude={args.amplitude_deg}" for p in args.periods]
        specs += [f"model:{m}" for m in args.model]
        results = evaluate_and_report(
            specs, episodes=args.episodes, seed=args.seed, out=args.out,
            env_kwargs=_env_assignments(args.env), seconds=args.seconds,
            reset_noise_scale=args.reset_noise, env_id=args.env_id,
        )
        if args.json is not None:
            args.json.parent.mkdir(parents=True, exist_ok=True)
            args.json.write_text(json.dumps(_finite(results), indent=2))
        return

    noise = 0.0 if args.reset_noise is None else args.reset_noise
    env = duck_env.make(args.env_id, episode_seconds=args.seconds,
                   reset_noise_scale=noise, **_env_assignments(args.env))
    rows = []
    for period in tqdm(args.periods, desc="baseline runs", unit="run"):
        policy = SinusoidalPolicy(env, amplitude_deg=args.amplitude_deg, period_s=period)
        summary, _ = rollout(env, policy, seed=args.seed)
        rows.append((period, summary))
    env.close()
    print(f"\nSinusoidal baseline, S0 = {args.amplitude_deg:g}°, {args.seconds:g} s simulated\n")
    print(markdown_table(rows))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(
            [{"period_s": p, **s.as_dict()} for p, s in rows], indent=2))


if __name__ == "__main__":
    main()
