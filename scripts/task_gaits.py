"""Train a task's gait on every seed by the documented chain and judge each by the task's
success test.

    python scripts/task_gaits.py --env-id duck_env/DuckHeading-v1 --seeds 0 1 2 3 4 \
        --out results/task_gaits/heading
    python scripts/task_gaits.py --env-id duck_env/DuckWaypoint-v1 --seeds 0 1 2 3 4 \
        --start-from results/task_gaits/heading --preset zoo --set hyperparams.learning_rate=3e-4 \
        --out results/task_gaits/waypoint
    python scripts/task_gaits.py --env-id duck_env/DuckHeadingOnboard-v1 --seeds 0 1 2 3 4 \
        --env privileged_observation=true --env randomize=true \
        --env task_weights.heading_weight=3 --randomize --select-episodes 20 \
        --set total_timesteps=1200000 --set checkpoint_freq=200000 \
        --out results/task_gaits/heading_onboard_w3

Per seed (:func:`agents.benchmark.task_gaits.run_task_gaits`): a clone of the steering
baseline, ``duck-train``'s default preset from it, and the best policy beside the baseline
over ``--episodes`` seeded episodes; with ``--select-episodes N``, the gait is instead the
checkpoint with the most successes over N validation episodes, which no comparison
episode is among. Writes ``runs.json``, ``summary.md`` and each seed's
run folder (``runs/seed<k>/best`` is its gait). A killed run continues with the same
``--out``.
"""

from __future__ import annotations

import argparse

from agents.benchmark.task_gaits import run_task_gaits, summary_table
from agents.training.presets import PRESETS


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env-id", required=True,
                        help="a registered duck_env env whose task has a success test")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--env", action="append", default=[], metavar="KEY=VALUE",
                        help="env kwarg for the clone and the PPO run, as duck-train's")
    parser.add_argument("--set", action="append", default=[], metavar="DOTTED.KEY=VALUE",
                        help="any duck-train config entry of the PPO runs")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--clone-steps", type=int, default=100_000,
                        help="baseline env steps the clone is fitted on")
    parser.add_argument("--randomize", action="store_true",
                        help="judge the gaits in randomized water")
    parser.add_argument("--start-from", default=None, metavar="DIR",
                        help="start each seed from DIR/runs/seed<k>/best (an earlier "
                             "--out) instead of a clone of the baseline")
    parser.add_argument("--preset", choices=tuple(PRESETS), default=None,
                        help="the PPO runs' settings (duck-train --preset; default fast)")
    parser.add_argument("--select-episodes", type=int, default=None, metavar="N",
                        help="each seed's gait is its checkpoint (or best/) with the most "
                             "successes over N validation episodes (seeds 1000, ...), not "
                             "the best-return one; adds the selection to seeds already run")
    parser.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    if args.select_episodes is not None and args.select_episodes < 1:
        parser.error(f"--select-episodes must be >= 1, got {args.select_episodes}")
    index = run_task_gaits(args.env_id, args.seeds, args.out,
                           assignments=[f"env_kwargs.{a}" for a in args.env] + args.set,
                           episodes=args.episodes, randomize=args.randomize,
                           clone_steps=args.clone_steps, start_from=args.start_from,
                           preset=args.preset, select_episodes=args.select_episodes)
    print(summary_table(index))
    return index


if __name__ == "__main__":
    main()
