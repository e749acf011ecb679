"""``duck-evaluate``: the paper's sinusoidal drive at t0 = 2 s and 1 s, as a table.

With no arguments it prints the baseline table (one deterministic run per period). With
``--policy`` / ``--model`` / ``--episodes`` / ``--out`` it evaluates any policies over N
seeded episodes and writes a Markdown + JSON table and plots::

    duck-evaluate --model agents/pretrained/ppo_duckswim_v1 --episodes 10 --out results/eval
    duck-evaluate --policy baseline:period=0.5,amplitude=60 --policy model:runs/x/best

A policy spec is ``baseline:period=T,amplitude=S0[,phase=deg,kp=..,kd=..]`` or
``model:PATH`` (a policy folder or model zip, loaded by ``agents.load_policy``).
The evaluation and its report are :mod:`agents.evaluation.report`.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import duck_env
from agents.evaluation.report import baseline_rows, evaluate_and_report, json_safe, markdown_table
from agents.evaluation.tasks import forward_env_ids


def models_env(models: list[str]) -> str:
    """The forward env the ``models`` were trained on, if they name one and agree; else
    the current one (``duck_env.ENV_ID``)."""
    from agents.policies.loading import recorded_env

    recorded = [recorded_env(model) for model in models]
    trained = {record[0] for record in recorded if record is not None}
    if recorded and None not in recorded and len(trained) == 1 \
            and next(iter(trained)) in forward_env_ids():
        return trained.pop()
    return duck_env.ENV_ID


def _env_assignments(items: list[str]) -> dict:
    from agents.training.settings import build_env_kwargs, parse_assignment, set_path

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
    parser.add_argument("--env-id", default=None, choices=forward_env_ids(),
                        help="registered env to evaluate on (default: the one the --model "
                             f"gaits were trained on, if they agree, else {duck_env.ENV_ID})")
    parser.add_argument("--env", action="append", default=[], metavar="KEY=VALUE",
                        help="env kwarg, e.g. ctrl_cost_weight=0.01 or config.rho=1025")
    args = parser.parse_args(argv)

    if args.env_id is None:
        args.env_id = models_env(args.model)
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
            args.json.write_text(json.dumps(json_safe(results), indent=2))
        return

    noise = 0.0 if args.reset_noise is None else args.reset_noise
    rows = baseline_rows(args.periods, args.amplitude_deg, args.seconds, args.seed, noise,
                         _env_assignments(args.env), args.env_id)
    print(f"\nSinusoidal baseline, S0 = {args.amplitude_deg:g}°, {args.seconds:g} s simulated\n")
    print(markdown_table(rows))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(
            [{"period_s": p, **s.as_dict()} for p, s in rows], indent=2))


if __name__ == "__main__":
    main()
