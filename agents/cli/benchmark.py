"""``duck-benchmark``: train settings × envs × seeds, then aggregate them with rliable.

Examples::

    duck-benchmark                       # every setting (below), seeds 0-4
    duck-benchmark --settings ppo-fast --seeds 0 1 --out results/try
    duck-benchmark --settings ppo-heading ppo-waypoint   # the task chain only
    duck-benchmark --aggregate-only --out results/benchmark   # redo summary and plots

The settings: PPO fast (the default preset) and the zoo's, SAC and TD3 on the forward
envs of ``--env-ids`` (default DuckSwim-v2, ``duck_env.ENV_ID``); the energy preset on
DuckSwim-v1; PPO on DuckHeading-v1 from a clone of the steering controller, and on
DuckWaypoint-v1 from each seed's heading gait (the waypoint setting needs the heading one:
list both, or have its runs in ``--out`` already).

Writes into ``--out``: ``runs.json``, ``raw/<run>.csv`` (one row per evaluation: env steps,
wall seconds, return, the task's metric: the 30-s distance or the success rate, and the
electrical cost of transport), ``summary.md`` / ``summary.json`` (a section per task: IQM
with 95 % stratified-bootstrap CIs, median and range, how many gaits meet the task's goal,
steps and seconds to it) and ``learning_curves.png`` / ``performance_profile.png`` (a row
or panel per task). A killed benchmark continues where it stopped when run again with the
same ``--out``.
"""

from __future__ import annotations

import argparse

import duck_env


def build_parser() -> argparse.ArgumentParser:
    from agents.benchmark.settings import SETTINGS

    parser = argparse.ArgumentParser(prog="duck-benchmark", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--settings", nargs="+", default=list(SETTINGS),
                        choices=sorted(SETTINGS), help="what to train (default: all)")
    parser.add_argument("--env-ids", nargs="+", default=[duck_env.ENV_ID])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    parser.add_argument("--out", default="results/benchmark")
    parser.add_argument("--set", action="append", default=[], metavar="DOTTED.KEY=VALUE",
                        help="a duck-train config entry for every run, e.g. "
                             "total_timesteps=8192; repeatable")
    parser.add_argument("--final-episodes", type=int, default=10,
                        help="seeded episodes scoring each run's gait (default 10)")
    parser.add_argument("--clone-steps", type=int, default=None,
                        help="baseline steps a task run's clone is fitted on (default "
                             "100,000)")
    parser.add_argument("--select-episodes", type=int, default=None,
                        help="validation episodes choosing a task run's gait (default: "
                             "the setting's, 20)")
    parser.add_argument("--aggregate-only", action="store_true",
                        help="only redo summary and plots from the folder's runs")
    return parser


def main(argv: list[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    from agents.benchmark.aggregate import aggregate
    from agents.benchmark.runs import run_benchmark

    for flag, value in (("--final-episodes", args.final_episodes),
                        ("--clone-steps", args.clone_steps),
                        ("--select-episodes", args.select_episodes)):
        if value is not None and value < 1:
            raise SystemExit(f"{flag} must be >= 1, got {value}")
    if not args.aggregate_only:
        run_benchmark(args.settings, args.env_ids, args.seeds, args.out,
                      assignments=args.set, final_episodes=args.final_episodes,
                      clone_steps=args.clone_steps, select_episodes=args.select_episodes)
    aggregate(args.out)
    print(open(f"{args.out}/summary.md").read())


if __name__ == "__main__":
    main()
