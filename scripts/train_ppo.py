"""Train a PPO (or, with --algo sac, SAC) gait on DuckSwim-v1: see ``duck-train --help``."""

from agents.cli.train import main

if __name__ == "__main__":  # SubprocVecEnv workers re-import this module
    main()
