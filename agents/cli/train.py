"""``duck-train``: train a DuckSwim gait (v2 by default) with PPO (default), SAC or TD3, then
compare it with the paper's drive (t0 = 1 s).

PPO's defaults are the ``fast`` preset (``agents/training/presets.py``: 64 native envs ×
64 steps, KL-adaptive learning rate, 400k steps; 1 M on DuckSwim-v2); ``--preset zoo``
gives rl-baselines3-zoo's PPO Swimmer settings (4 envs × 1024 steps, gamma 0.9999, 1 M
steps). Precedence: preset < the env's < ``--config`` YAML < flags < ``--hp`` / ``--env`` /
``--set``. Examples::

    duck-train                                         # the fast preset on DuckSwim-v2, 1 M steps
    duck-train --preset zoo                            # the zoo's Swimmer settings, 1 M steps
    duck-train --preset energy                         # the energy task, 2.4 M steps
    DUCK_ENV_BACKEND=numpy duck-train                  # on the NumPy reference path
    duck-train --total-timesteps 100000 --hp learning_rate=3e-4 --hp n_epochs=5
    duck-train --algo sac --total-timesteps 200000
    duck-train --env ctrl_cost_weight=0.01 --env config.mechanism.torque_limit=1.5
    duck-train --set clock_period=0.5                  # add a fixed sin/cos clock input
    duck-train --env energy_cost_weight=0.08           # trade speed for cost of transport
    duck-train --env-id duck_env/DuckSwim-v1           # v1's fin law (the committed gaits')
    duck-train --env-id duck_env/DuckSwim-v0           # the original v0 vehicle
    duck-train --resume runs/ppo_duckswim_v1_seed0_...  # continue a killed run
    duck-train --print-config > my.yaml; duck-train --config my.yaml
    duck-train --engine rllib --address HEAD:6379     # PPO on a Ray cluster (agents.training.rllib)
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import Any

import yaml

from agents.training.presets import PRESETS


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="duck-train", description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--algo", choices=("ppo", "sac", "td3"), default=None,
                        help="algorithm (default: the YAML's, else ppo)")
    parser.add_argument("--preset", choices=tuple(PRESETS), default=None,
                        help="PPO settings: fast (default), energy (the energy task: fast "
                             "with an energy-weight curriculum, 2.4 M steps) or zoo "
                             "(rl-baselines3-zoo's Swimmer settings)")
    parser.add_argument("--engine", choices=("sb3", "rllib"), default="sb3",
                        help="sb3 (default) or rllib: PPO on a Ray cluster, with its own "
                             "options (duck-train --engine rllib --help)")
    parser.add_argument("--config", type=Path, default=None, help="YAML file of settings")
    parser.add_argument("--env-id", default=None,
                        help="registered env (default duck_env/DuckSwim-v2; "
                             "duck_env/DuckSwim-v1 for v1's fin law, the committed gaits', "
                             "duck_env/DuckSwim-v0 for the original release)")
    parser.add_argument("--total-timesteps", type=int, default=None)
    parser.add_argument("--seed", type=int, default=None)
    parser.add_argument("--n-envs", type=int, default=None)
    parser.add_argument("--vec-env", choices=("subproc", "dummy", "native"), default=None)
    parser.add_argument("--eval-freq", type=int, default=None, help="env steps between evals")
    parser.add_argument("--eval-episodes", type=int, default=None)
    parser.add_argument("--checkpoint-freq", type=int, default=None, help="env steps")
    parser.add_argument("--hp", action="append", default=[], metavar="KEY=VALUE",
                        help="algorithm hyperparameter (YAML value), e.g. n_steps=1024 or "
                             "policy_kwargs={net_arch: [64, 64]}; repeatable")
    parser.add_argument("--env", action="append", default=[], metavar="KEY=VALUE",
                        help="env kwarg, e.g. ctrl_cost_weight=0.01 or config.rho=1025")
    parser.add_argument("--set", action="append", default=[], metavar="DOTTED.KEY=VALUE",
                        help="any config entry, e.g. normalize.norm_reward=false")
    parser.add_argument("--run-dir", type=Path, default=None,
                        help="run folder (default runs/<algo>_duckswim_<v>_seed<seed>_<time>)")
    parser.add_argument("--init-from", type=Path, default=None, metavar="POLICY_DIR",
                        help="start from this policy's weights and observation statistics "
                             "(e.g. agents/pretrained/ppo_duckswim_v1) instead of afresh")
    parser.add_argument("--resume", type=Path, default=None, metavar="RUN_DIR",
                        help="continue this run from its newest checkpoint (its config.yaml "
                             "is used; only --total-timesteps may change)")
    parser.add_argument("--export", type=Path, default=None, metavar="DIR",
                        help="copy the best policy, its eval and learning curve here at the end")
    parser.add_argument("--no-final-eval", action="store_true",
                        help="skip the comparison with the paper's drive at the end")
    parser.add_argument("--no-progress-bar", action="store_true")
    parser.add_argument("--print-config", action="store_true",
                        help="print the resolved config as YAML and exit")
    parser.add_argument("-v", "--verbose", type=int, default=0)
    return parser


def resolved_config(args: argparse.Namespace) -> dict:
    from agents.training.config import resolve_config

    overrides: dict = {}
    for key in ("env_id", "total_timesteps", "seed", "n_envs", "vec_env", "checkpoint_freq"):
        if getattr(args, key) is not None:
            overrides[key] = getattr(args, key)
    if args.init_from is not None:
        overrides["init_from"] = str(args.init_from)
    if args.eval_freq is not None:
        overrides.setdefault("eval", {})["freq"] = args.eval_freq
    if args.eval_episodes is not None:
        overrides.setdefault("eval", {})["episodes"] = args.eval_episodes
    assignments = ([f"hyperparams.{a}" for a in args.hp] + [f"env_kwargs.{a}" for a in args.env]
                   + list(args.set))
    return resolve_config(args.algo, args.config, overrides, assignments, preset=args.preset)


def main(argv: list[str] | None = None) -> None:
    """Console entry point (``duck-train``; ``--engine rllib`` hands the rest of the
    arguments to :func:`run_rllib`, which trains with :mod:`agents.training.rllib`)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    engine, rest = split_engine(argv)
    if engine == "rllib":
        run_rllib(rest)
    else:
        run(rest)


def split_engine(argv: list[str]) -> tuple[str, list[str]]:
    """``(engine, the other arguments)`` of ``--engine NAME`` (``sb3``, the default, or
    ``rllib``) in ``argv``; ``SystemExit`` (argparse's) for another name."""
    parser = argparse.ArgumentParser(prog="duck-train", add_help=False)
    parser.add_argument("--engine", choices=("sb3", "rllib"), default="sb3")
    known, rest = parser.parse_known_args(argv)
    return known.engine, rest


def run(argv: list[str] | None = None) -> dict:
    """Parse ``argv``, train (or resume), optionally export; returns the run summary."""
    args = build_parser().parse_args(argv)
    from agents.training.config import default_run_dir
    from agents.training.sb3 import export_policy, train

    command = "duck-train " + " ".join(
        shlex.quote(a) for a in (sys.argv[1:] if argv is None else argv))
    if args.resume is not None:
        extra = {"total_timesteps": args.total_timesteps} if args.total_timesteps else None
        run_dir = args.resume
        config = extra
    else:
        config = resolved_config(args)
        if args.print_config:
            print(yaml.safe_dump(config, sort_keys=False))
            return config
        run_dir = args.run_dir or default_run_dir(config)
    print(f"run folder: {run_dir}")
    summary = train(config, run_dir, resume=args.resume is not None,
                    progress_bar=not args.no_progress_bar, final_eval=not args.no_final_eval,
                    verbose=args.verbose, command=command if args.resume is None else None)
    print(f"\n{summary['steps_this_session']} steps in {summary['wall_s_this_session']:.0f} s "
          f"({summary['fps_this_session']} env steps/s); total {summary['num_timesteps']}")
    print(f"best policy: {run_dir}/best   (duck-evaluate --model {run_dir}/best --out ...)")
    if args.export is not None:
        export_policy(Path(run_dir), args.export)
        print(f"exported to {args.export}")
    return summary


def run_rllib(argv: list[str] | None = None) -> None:
    """``duck-train --engine rllib``: parse ``argv`` and train on Ray RLlib
    (:func:`agents.training.rllib.train_rllib`)."""
    import duck_env
    from agents.training import rllib
    from agents.training.settings import parse_assignment, set_path

    parser = argparse.ArgumentParser(
        prog="duck-train --engine rllib", description=rllib.__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env-id", default=duck_env.ENV_ID)
    parser.add_argument("--address", default=None,
                        help="Ray cluster (HOST:PORT or 'auto'); default: a local Ray")
    parser.add_argument("--iterations", type=int, default=10)
    parser.add_argument("--num-env-runners", type=int, default=2)
    parser.add_argument("--envs-per-runner", type=int, default=4)
    parser.add_argument("--cpus-per-runner", type=float, default=1.0,
                        help="Ray CPUs per runner; also its kernel's threads (floor, >= 1)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--hp", action="append", default=[], metavar="KEY=VALUE",
                        help="PPOConfig.training() argument, e.g. lr=1e-4")
    parser.add_argument("--env", action="append", default=[], metavar="KEY=VALUE",
                        help="env kwarg (dotted for config fields: config.rho=1025)")
    parser.add_argument("--run-dir", default="runs/rllib")
    args = parser.parse_args(argv)
    hyperparams: dict[str, Any] = {}
    for text in args.hp:
        path, value = parse_assignment(text)
        hyperparams[".".join(path)] = value  # parse_assignment reads 3e-4 as a number
    env_kwargs: dict[str, Any] = {}
    for text in args.env:
        path, value = parse_assignment(text)
        set_path(env_kwargs, path, value)
    rllib.train_rllib(args.env_id, address=args.address, iterations=args.iterations,
                      num_env_runners=args.num_env_runners,
                      envs_per_runner=args.envs_per_runner,
                      cpus_per_runner=args.cpus_per_runner, env_kwargs=env_kwargs,
                      seed=args.seed, hyperparams=hyperparams, run_dir=args.run_dir)



if __name__ == "__main__":
    main()
