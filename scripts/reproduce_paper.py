"""Reproduce the paper's experiment: φ = 60° sin(2πt/t0), 30 s, t0 = 2 s and 1 s.

Each period is run two ways, the shafts prescribed to follow φ(t) exactly (the paper's
ADAMS motion driver) and torque-driven through DuckSwim-v1 with the SinusoidalPolicy,
recorded at every physics substep. Writes one figure per run, a t0 = 2 s vs 1 s
comparison, and the summary (Markdown and JSON) with the paper's claims checked:

    python scripts/reproduce_paper.py                  # -> results/paper/
    python scripts/reproduce_paper.py --docs-figure docs/paper_t0_1s.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

from tqdm import tqdm

from agents.paper.experiment import (
    DRIVES,
    PAPER_AMPLITUDE_DEG,
    PAPER_PERIODS,
    PAPER_SECONDS,
    run_paper_experiment,
    substeps_of,
)
from agents.paper.figures import plot_comparison, plot_run
from agents.paper.report import json_text, markdown_report


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("results/paper"), help="output folder")
    parser.add_argument("--periods", type=float, nargs="+", default=list(PAPER_PERIODS),
                        help="stroke periods t0 (s)")
    parser.add_argument("--drives", nargs="+", default=list(DRIVES), choices=DRIVES)
    parser.add_argument("--amplitude-deg", type=float, default=PAPER_AMPLITUDE_DEG, help="S0 (°)")
    parser.add_argument("--seconds", type=float, default=PAPER_SECONDS, help="simulated time (s)")
    parser.add_argument("--dpi", type=int, default=100)
    parser.add_argument("--docs-figure", type=Path, default=None,
                        help="also write a small copy of the prescribed t0 = 1 s figure here")
    args = parser.parse_args(argv)

    total = substeps_of(args.periods, args.drives, args.seconds)
    with tqdm(total=total, desc="paper runs", unit="substep", unit_scale=True) as bar:
        experiment = run_paper_experiment(
            periods=args.periods, drives=args.drives, amplitude_deg=args.amplitude_deg,
            seconds=args.seconds, progress=bar.update,
        )
    args.out.mkdir(parents=True, exist_ok=True)
    for run in tqdm(experiment.runs, desc="figures", unit="fig"):
        plot_run(run, args.out / f"run_t0_{run.period:g}s_{run.drive}.png", dpi=args.dpi)
    if len({run.period for run in experiment.runs}) > 1:
        plot_comparison(experiment, args.out / "comparison.png", dpi=args.dpi)
    if args.docs_figure is not None:
        plot_run(experiment.run("prescribed", 1.0), args.docs_figure, dpi=70)
    report = markdown_report(experiment)
    (args.out / "summary.md").write_text(report)
    (args.out / "summary.json").write_text(json_text(experiment))
    print("\n" + report)
    print(f"wrote figures and summary.{{md,json}} to {args.out}/")


if __name__ == "__main__":
    main()
