"""Time-step convergence of DuckSwim-v1 under the servo's harshest open-loop strokes.

The strokes of :data:`agents.paper.convergence.STRESS_STROKES` (bang-bang, a 5 Hz sine at
full command, antiphase bang-bang), 30 s each at each physics step (the control step stays
20 ms), on the default vehicle and, with ``--ideal-servo``, on the same vehicle with an
ideal torque source in place of the servo's torque-speed line (no back-EMF): the two
tables say where the integration error of these strokes lives. Prints a Markdown table
with the change from the previous (twice as long) step.

    python scripts/stroke_convergence.py
    python scripts/stroke_convergence.py --ideal-servo --timesteps 0.00125 0.000625
"""

from __future__ import annotations

import argparse
import dataclasses
import math

from tqdm import tqdm

from agents.paper.convergence import STRESS_STROKES, stroke_distance
from duck_env import DuckConfig


def main(argv: list[str] | None = None) -> dict[tuple[str, float], float]:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--timesteps", type=float, nargs="+",
                        default=[0.00125, 0.000625, 0.0003125])
    parser.add_argument("--ideal-servo", action="store_true",
                        help="an ideal torque source (no_load_speed = inf) in place of the servo")
    parser.add_argument("--seconds", type=float, default=30.0)
    args = parser.parse_args(argv)
    base = DuckConfig()
    if args.ideal_servo:
        base = dataclasses.replace(base, mechanism=dataclasses.replace(
            base.mechanism, no_load_speed=math.inf))
    jobs = [(name, h) for name in STRESS_STROKES for h in args.timesteps]
    distance = {(name, h): stroke_distance(name, dataclasses.replace(base, timestep=h),
                                           args.seconds)
                for name, h in tqdm(jobs, desc="strokes", unit="run")}
    print(f"\n{'ideal torque source' if args.ideal_servo else 'the servo (default)'}\n\n"
          "| stroke | timestep (s) | 30-s distance (m) | change from 2× step |\n"
          "|---|---|---|---|")
    for name in STRESS_STROKES:
        previous = None
        for h in args.timesteps:
            d = distance[name, h]
            change = "" if previous is None else f"{100 * (d / previous - 1):+.2f}%"
            print(f"| {name} | {h:g} | {d:.4f} | {change} |")
            previous = d
    return distance


if __name__ == "__main__":
    main()
