"""Search the best open-loop periodic stroke with CMA-ES (agents.training.open_loop) and
save it as a policy folder, scored over the benchmark's 10 seeded episodes.

    python scripts/search_stroke.py --env-id duck_env/DuckSwim-v1 \
        --out agents/pretrained/cma_stroke_duckswim_v1   # the committed v1 stroke

The folder's ``stroke.json`` loads with ``agents.load_policy`` (so ``duck-evaluate
--policy model:<folder>``, ``scripts/check_vehicle.py --model <folder>`` and
``scripts/convergence_study.py --model <folder>`` take it); ``search.png`` plots the best
and median distance of each generation.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import duck_env
from agents.training.open_loop import StrokeSearch, search_stroke


def main(argv: list[str] | None = None) -> None:
    defaults = StrokeSearch()
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True, help="policy folder to write")
    parser.add_argument("--harmonics", type=int, default=defaults.harmonics)
    parser.add_argument("--start-periods", type=float, nargs="+",
                        default=list(defaults.start_periods))
    parser.add_argument("--generations", type=int, default=defaults.generations)
    parser.add_argument("--popsize", type=int, default=defaults.popsize)
    parser.add_argument("--sigma0", type=float, default=defaults.sigma0)
    parser.add_argument("--seed", type=int, default=defaults.seed)
    parser.add_argument("--env-id", default=duck_env.ENV_ID)
    parser.add_argument("--episodes", type=int, default=10,
                        help="seeded episodes the found stroke is scored over")
    args = parser.parse_args(argv)
    settings = StrokeSearch(harmonics=args.harmonics, start_periods=tuple(args.start_periods),
                            generations=args.generations, popsize=args.popsize,
                            sigma0=args.sigma0, seed=args.seed, env_id=args.env_id)
    stroke = search_stroke(settings)
    stroke.save(args.out)
    from agents.benchmark.scoring import gait_figures

    scored = gait_figures(args.env_id, args.out, {}, episodes=args.episodes)
    stroke.info["score"] = scored
    stroke.save(args.out)
    _plot(stroke.info["history"], args.out / "search.png")
    print(json.dumps({"period_s": stroke.period, "coefficients": stroke.coefficients.tolist(),
                      **stroke.info["search"], "score": scored}, indent=2))


def _plot(history: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    starts = sorted({row["start_period_s"] for row in history})
    for start in starts:
        rows = [row for row in history if row["start_period_s"] == start]
        line, = ax.plot([r["generation"] for r in rows], [r["best_distance"] for r in rows],
                        label=f"best, from T0 = {start:g} s")
        ax.plot([r["generation"] for r in rows], [r["median_distance"] for r in rows], ":",
                color=line.get_color())
    ax.set_xlabel("CMA-ES generation")
    ax.set_ylabel("30-s distance (m)")
    ax.set_title("open-loop stroke search (dotted: the generation's median)")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
