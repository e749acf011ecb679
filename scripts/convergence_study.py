"""Time-step convergence of a DuckSwim vehicle: 30-s distance vs physics time step.

Runs the paper's drive both ways (``torque``: the env with the SinusoidalPolicy;
``prescribed``: the rig of :mod:`duck_env.simulation.rigs`) at each period, and any trained gaits
(``--model``), at each physics step. The control step stays 20 ms (frame_skip scales with
1/timestep), so only the physics integration changes. Prints a Markdown table with the
change from the previous (twice as long) step; ``tests/test_convergence.py`` checks the
default step against its half. Steps longer than the default are refused by DuckConfig:
v1's stops are as stiff as MuJoCo allows at the default step (time constant 2 × step).

    python scripts/convergence_study.py --timesteps 0.00125 0.000625 0.0003125 \
        --model agents/pretrained/ppo_duckswim_v1

The vehicle is that of the env the ``--model`` gaits were trained on (v1's without one);
``--vehicle v1`` (or ``v0``, ``v2``) names it, and ``--env config.SECTION.FIELD=VALUE``
(``duck-train --env``'s syntax, repeatable) changes it (a gait trained on it, e.g.).
"""

from __future__ import annotations

import argparse
import dataclasses

from tqdm import tqdm

from agents.paper.convergence import CONTROL_STEP, distance_at
from agents.training.settings import VEHICLES, models_vehicle, vehicle_from_assignments


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--timesteps", type=float, nargs="+",
                        default=[0.00125, 0.000625, 0.0003125])
    parser.add_argument("--periods", type=float, nargs="+", default=[1.0, 2.0])
    parser.add_argument("--model", action="append", default=[],
                        help="trained policy folder (repeatable)")
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--env", action="append", default=[], metavar="config.KEY=VALUE",
                        help="a field of the vehicle, as duck-train's --env; repeatable")
    parser.add_argument("--vehicle", choices=sorted(VEHICLES), default=None,
                        help="the env version whose vehicle runs (default: the models' "
                             "env's, else v1)")
    args = parser.parse_args(argv)

    base = vehicle_from_assignments(args.env, models_vehicle(args.model, args.vehicle))
    runs = [(drive, f"t0 = {p:g} s", p) for drive in ("torque", "prescribed")
            for p in args.periods] + [("model", m, m) for m in args.model]
    jobs = [(run, h) for run in runs for h in args.timesteps]
    distance = {}
    for (kind, label, what), h in tqdm(jobs, desc="runs", unit="run"):
        if abs(round(CONTROL_STEP / h) * h - CONTROL_STEP) > 1e-12:
            raise SystemExit(f"the {CONTROL_STEP}-s control step is not a multiple of {h}")
        config = dataclasses.replace(base, timestep=h)
        distance[label, kind, h] = distance_at(kind, what, config, args.seconds)
    print("\n| run | timestep (s) | 30-s distance (m)* | change from 2× step |\n"
          "|---|---|---|---|")
    for kind, label, _ in runs:
        previous = None
        for h in args.timesteps:
            d = distance[label, kind, h]
            change = "" if previous is None else f"{100 * (d / previous - 1):+.2f}%"
            print(f"| {kind} {label} | {h:g} | {d:.4f} | {change} |")
            previous = d
    print("\n* a heading gait's row: its horizontal displacement (m) in 30 s on its task; a "
          "waypoint gait's: its time to the target (s)")


if __name__ == "__main__":
    main()
