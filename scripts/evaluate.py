"""Evaluate the paper's sinusoidal drive (t0 = 2 s and 1 s) or any policy, e.g. a trained
model (``--model agents/pretrained/ppo_duckswim_v1``): see ``duck-evaluate --help``."""

from agents.cli.evaluate import main

if __name__ == "__main__":
    main()
