"""``duck-uncertainty``: uncertainty bands on the headline numbers.

    duck-uncertainty                         # 64 + 104 vehicles; docs/uncertainty.md
    duck-uncertainty --samples 16 --trajectories 2 --out /tmp/unc
    duck-uncertainty --report-only           # the page again from docs/uncertainty/results.json
    duck-uncertainty --vehicle v2            # DuckSwim-v2: docs/uncertainty_v2.md

Samples the fin model's uncertain coefficients over their sourced ranges (a seeded Latin
hypercube for the 5-95 % bands, Morris trajectories for the sensitivities), runs the
paper's drive at t0 = 1 and 2 s and every committed gait on each sampled vehicle, and
writes ``OUT/uncertainty.md``, ``OUT/uncertainty/{bands,morris}.png`` and
``OUT/uncertainty/results.json``. The study and the page are :mod:`agents.uncertainty`.
"""

from __future__ import annotations

import argparse
import shlex
import sys

import numpy as np


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="duck-uncertainty", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--samples", type=int, default=64,
                        help="Latin-hypercube vehicles for the bands (default 64)")
    parser.add_argument("--trajectories", type=int, default=8,
                        help="Morris trajectories, each factors + 1 vehicles (default 8)")
    parser.add_argument("--levels", type=int, default=4, help="Morris grid levels (default 4)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=None,
                        help="threads of the compiled kernel, which steps every sampled "
                             "vehicle in one native vector env (default: the CPUs this "
                             "process may use)")
    parser.add_argument("--out", default="docs", help="folder of uncertainty.md (default docs)")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    parser.add_argument("--vehicle", choices=("v1", "v2"), default="v1",
                        help="the vehicle sampled around and its committed gaits: v1's "
                             "(default; docs/uncertainty.md) or v2's (docs/uncertainty_v2.md)")
    parser.add_argument("--report-only", action="store_true",
                        help="write the page and plots again from OUT/uncertainty/"
                             "results.json, running nothing")
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    for name in ("samples", "trajectories", "levels"):
        if getattr(args, name) < 2:
            raise SystemExit(f"--{name} must be >= 2, got {getattr(args, name)}")
    if args.threads is not None and args.threads < 1:
        raise SystemExit(f"--threads must be >= 1, got {args.threads}")
    from agents.uncertainty.report import rewrite_report, write_report
    from agents.uncertainty.study import STUDIES

    study = STUDIES[args.vehicle]
    if args.report_only:
        print(f"wrote {rewrite_report(args.out, study)}")
        return 0
    from agents.uncertainty.study import (
        check_ranges,
        evaluate_all,
        latin_hypercube,
        morris_design,
        morris_indices,
        nominal_values,
    )

    base, factors = study.base(), study.factors
    check_ranges(factors, base)
    command = shlex.join(["duck-uncertainty", *argv])
    progress = not args.quiet
    nominal = evaluate_all(np.array([nominal_values(factors, base)]), args.threads,
                           progress, "nominal", study)[0]
    lhs = latin_hypercube(args.samples, args.seed, factors)
    lhs_results = evaluate_all(lhs, args.threads, progress, "Latin hypercube", study)
    morris = morris_design(args.trajectories, args.seed, args.levels, factors)
    morris_results = evaluate_all(morris, args.threads, progress, "Morris", study)
    indices = morris_indices(morris, morris_results, args.seed, args.levels, factors)
    settings = {"samples": args.samples, "trajectories": args.trajectories,
                "levels": args.levels, "seed": args.seed, "threads": args.threads}
    page = write_report(args.out, command, nominal, lhs, lhs_results, morris,
                        morris_results, indices, settings, study)
    print(f"{command}\nwrote {page}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
