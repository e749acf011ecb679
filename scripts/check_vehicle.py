"""Is a DuckSwim vehicle one that could be built? Print the figures that say so.

Two Markdown tables, both on one vehicle: that of the env the ``--model`` gaits were
trained on (v1's without one), or of the version ``--vehicle`` names:

1. the paper's drive φ = 60° sin(2πt/t0), 30 s, torque-driven (the env and the
   SinusoidalPolicy) and prescribed (the rig), at t0 = 1 s and 2 s, also with every fin
   added-mass coefficient ×0.7 and ×1.3: share of the power strokes with the fins open
   (≥ 80°), share of the recoveries folded (≤ 20°), distance, depth change, drift;
2. extremes over every physics substep of 30 s of the harsh drives (±1 bang-bang every
   0.1 s, in and out of phase; uniform random) and of each ``--model``: how far past its
   stops a fin or shaft went, how deep a fin point got into the hull (< 0: it did not),
   the servo's largest torque, speed and power against its limits.

    python scripts/check_vehicle.py --model agents/pretrained/ppo_duckswim_v1
    python scripts/check_vehicle.py --vehicle v2 --limits-only     # DuckSwim-v2's vehicle
    python scripts/check_vehicle.py --timestep 0.0025 --limits-only   # a coarser step
    python scripts/check_vehicle.py --vehicle v0 --scales 1 --folding-only  # v0's fins
    python scripts/check_vehicle.py --env config.mechanism.fin_stall_law=viterna --limits-only

``--timestep`` runs the vehicle at another physics step, its stops stiffened or softened
to 2 × that step (the stiffest MuJoCo allows), to show what the step costs the stops.
``--env config.SECTION.FIELD=VALUE`` (repeatable, ``duck-train --env``'s syntax) changes
the vehicle in both tables (for a policy trained with such a change, e.g.).
"""

from __future__ import annotations

import argparse
import dataclasses

from tqdm import tqdm

import duck_env
from agents.evaluation.limits import HARSH_DRIVES, run_limits
from agents.paper.experiment import run_metrics, run_prescribed, run_torque
from agents.policies.loading import load_policy, trained_env
from agents.training.settings import VEHICLES, models_vehicle, vehicle_from_assignments
from duck_env import DuckConfig


def folding_table(scales: list[float], periods: list[float], base: DuckConfig) -> str:
    rows = ["| drive | t0 (s) | fin added mass | open share of power strokes | folded share of "
            "recoveries | 30-s distance (m) | depth change (m) | drift (m) |",
            "|---|---|---|---|---|---|---|---|"]
    jobs = [(d, p, s) for s in scales for d in ("torque", "prescribed") for p in periods]
    for drive, period, scale in tqdm(jobs, desc="paper's drive", unit="run"):
        mech = base.mechanism
        cfg = dataclasses.replace(base, mechanism=dataclasses.replace(
            mech, fin_added_mass_coefficient=scale * mech.fin_added_mass_coefficient))
        trace = (run_prescribed if drive == "prescribed" else run_torque)(period, config=cfg)
        m = run_metrics(trace, period, cfg)
        rows.append(f"| {drive} | {period:g} | ×{scale:g} | {100 * m.power_open_fraction:.1f} % "
                    f"| {100 * m.recovery_folded_fraction:.1f} % | {m.distance:.3f} | "
                    f"{m.depth_change:+.3f} | {m.lateral_drift:.3f} |")
    return "\n".join(rows)


def at_timestep(timestep: float | None, cfg: DuckConfig | None = None) -> DuckConfig:
    """``cfg`` (default: the default vehicle), at ``timestep`` with every stop at 2 × it
    (None: as is)."""
    cfg = cfg or DuckConfig()
    if timestep is None:
        return cfg
    stiff = 2 * timestep
    stops = dataclasses.replace(cfg.stops, bar_timeconst=stiff, buffer_timeconst=stiff,
                                gear_timeconst=stiff, shaft_timeconst=stiff)
    return dataclasses.replace(cfg, timestep=timestep, stops=stops)


def trained_on(drive: str) -> tuple[str, dict]:
    """The env ``drive`` runs on and the options its observation needs: a policy folder's
    own (a heading or waypoint gait on its task, an onboard gait on its sensors),
    DuckSwim-v1 for the harsh drives."""
    return (duck_env.ENV_ID_V1, {}) if drive in HARSH_DRIVES else trained_env(drive)


def limits_table(models: list[str], config: DuckConfig | None = None) -> str:
    rows = ["| drive | fin below buffer (°) | fin past bar (°) | shaft past stop (°) | "
            "fin into hull (mm) | shaft on its stop | max shaft-stop torque (N·m) | "
            "max shaft speed (rad/s) | max servo torque (N·m) | max power (W) | "
            "mean power (W) | 30-s distance (m) |", "|" + "---|" * 12]
    drives = [(name, name) for name in HARSH_DRIVES] + [(m, m) for m in models]
    limit = None
    for label, drive in tqdm(drives, desc="limits", unit="run"):
        env_id, observation = trained_on(drive)
        env = duck_env.make(env_id, reset_noise_scale=0.0, config=config, **observation)
        policy = drive if drive in HARSH_DRIVES else load_policy(drive, env)
        lim = run_limits(env, policy)
        env.close()
        limit = lim
        rows.append(f"| {label} | {lim.fin_below_buffer_deg:+.2f} | {lim.fin_past_bar_deg:+.2f} "
                    f"| {lim.shaft_past_stop_deg:+.2f} | {lim.fin_penetration_mm:+.1f} | "
                    f"{100 * lim.shaft_stop_share:.1f} % | {lim.max_shaft_stop_torque:.2f} | "
                    f"{lim.max_shaft_speed:.2f} | {lim.max_torque:.3f} | {lim.max_power:.2f} | "
                    f"{lim.mean_power:.2f} | {lim.distance:.2f} |")
    mech = (config or DuckConfig()).mechanism
    step = (config or DuckConfig()).timestep
    rows.append(f"\nphysics step {1e3 * step:g} ms; limits: stops ±3°, hull 0 mm; servo stall "
                f"torque {mech.torque_limit:.3f} N·m, no-load speed "
                f"{mech.no_load_speed:.2f} rad/s, peak power {limit.peak_power_limit:.2f} W "
                "per servo")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", action="append", default=[], help="policy folder")
    parser.add_argument("--scales", type=float, nargs="+", default=[1.0, 0.7, 1.3])
    parser.add_argument("--periods", type=float, nargs="+", default=[1.0, 2.0])
    parser.add_argument("--timestep", type=float, default=None,
                        help="physics step (s) of the limits table (stops at 2x it)")
    parser.add_argument("--limits-only", action="store_true", help="skip the folding table")
    parser.add_argument("--folding-only", action="store_true", help="skip the limits table")
    parser.add_argument("--vehicle", choices=sorted(VEHICLES), default=None,
                        help="the env version whose vehicle both tables run (default: the "
                             "models' env's, else v1)")
    parser.add_argument("--env", action="append", default=[], metavar="config.KEY=VALUE",
                        help="a field of the vehicle, as duck-train's --env; repeatable")
    args = parser.parse_args(argv)
    if args.folding_only and args.limits_only:
        parser.error("--folding-only and --limits-only exclude each other")
    vehicle = vehicle_from_assignments(args.env, models_vehicle(args.model, args.vehicle))
    if not args.limits_only:
        print(folding_table(args.scales, args.periods, vehicle))
        print()
    if not args.folding_only:
        print(limits_table(args.model, at_timestep(args.timestep, vehicle)))


if __name__ == "__main__":
    main()
