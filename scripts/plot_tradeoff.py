"""Distance against cost of transport for the policies of a ``duck-evaluate --out`` run.

    duck-evaluate --periods 1 2 --model agents/pretrained/ppo_duckswim_v1 \
        --model agents/pretrained/ppo_duckswim_v1_energy --episodes 10 --out results/eval
    python scripts/plot_tradeoff.py results/eval/results.json --out docs/distance_vs_cot.png
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from agents.evaluation.plots import plot_distance_vs_cost


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results", type=Path, help="results.json of duck-evaluate --out")
    parser.add_argument("--out", type=Path, default=Path("results/distance_vs_cot.png"))
    args = parser.parse_args(argv)
    print(plot_distance_vs_cost(json.loads(args.results.read_text()), args.out))


if __name__ == "__main__":
    main()
