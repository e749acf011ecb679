"""Uncertainty bands on the headline numbers: the fin model's coefficients sampled over
their published spread, propagated through the env to the paper's drive, the fold
fractions and the committed gaits.

Each :class:`Factor` is one coefficient of :class:`~duck_env.vehicle.config.DuckConfig`
with a stated, sourced range. A design (a seeded Latin hypercube for the bands, Morris
trajectories from SALib for the sensitivities) gives one vehicle per sample; each sample
runs, on the env's own code:

* the paper's drive φ = 60° sin(2πt/t0) at t0 = 1 and 2 s (torque-driven through the
  servo, no reset noise; :func:`agents.paper.experiment.run_torque`): the 30-s distance and
  the share of recovery time a fin pair is folded;
* each committed gait (a PPO policy or the CMA-ES open-loop stroke; one seeded episode):
  the 30-s distance and the electrical cost of transport.

Some coefficients live in the MuJoCo model (the stops' solref, the servo's constants, the
rotor's armature), so each sample is a vehicle of its own: one sub-env of a native vector
env built with ``configs=`` (:mod:`agents.uncertainty.batch`), all samples of a design
stepped together, each equal to the single env of its vehicle to the last digit.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from duck_env.vehicle.config import DuckConfig, MechanismConfig

PRETRAINED = Path(__file__).resolve().parents[1] / "pretrained"
# the committed gaits whose figures the README reports: (label, folder)
GAITS = (("PPO default", PRETRAINED / "ppo_duckswim_v1"),
         ("PPO energy", PRETRAINED / "ppo_duckswim_v1_energy"),
         ("CMA-ES stroke", PRETRAINED / "cma_stroke_duckswim_v1"))
DRIVE_PERIODS = (1.0, 2.0)  # s: the paper's t0
FOLD_CLAIM = 0.80  # "fins fold >= 80 % of the recovery"
MIN_COT_DISTANCE = 1.0  # m in 30 s: below it a cost per metre says nothing
ENERGY_GOAL = (9.0, 6.5)  # m, J/m: the energy task's goal (docs/training.md)
KEEP = 0.9  # a gait "keeps" its distance on a vehicle where it swims this share of it

_LIFT_SLOPE = MechanismConfig().lift_slope  # 1/rad, the finite-span value in use


@dataclass(frozen=True)
class Factor:
    """An uncertain coefficient: its config fields (``section.field``, all set to the
    sampled value), its range (low, high) in the field's units, and where the range is
    from."""

    name: str
    fields: tuple[str, ...]
    low: float
    high: float
    source: str

    @property
    def nominal(self) -> float:
        """The value v1's vehicle uses (its first field's)."""
        return self.nominal_on(DuckConfig())

    def nominal_on(self, base: DuckConfig) -> float:
        """The value the vehicle ``base`` uses (its first field's)."""
        return float(_get(base, self.fields[0]))


def _get(config: Any, path: str) -> Any:
    section, _, name = path.rpartition(".")
    holder = getattr(config, section) if section else config
    if name == "fin_lift_slope":  # None: the finite-span value
        return holder.lift_slope
    return getattr(holder, name)


FACTORS: tuple[Factor, ...] = (
    Factor("fin normal-plate C_D", ("mechanism.fin_drag_coefficient",), 1.10, 1.50,
           "DNV-RP-H103 Table B-2, b/h 1-10 (1.16-1.50); Hoerner 1965: 1.17 at Re >= 1e4"),
    Factor("fin lift slope (1/rad)", ("mechanism.fin_lift_slope",), 0.6 * _LIFT_SLOPE,
           _LIFT_SLOPE,
           "0.6-1.0 x the lifting-line value 2pi/(1 + 2/A): the plate law's C_N is 25-61 % "
           "above Pelletier & Mueller (2000) AR 2 at 10-25 deg (docs/validation.md); the "
           "stall angle follows from it and C_D under the Hoerner cap"),
    Factor("fin added-mass C_A", ("mechanism.fin_added_mass_coefficient",), 0.69, 0.90,
           "DNV-RP-H103 Table A-2, b/a 1.5-5 (0.690-0.897)"),
    Factor("fin-pair added mass, open (x)", ("mechanism.fin_pair_added_mass_open",), 1.2,
           2.0, "+-25 % on 1.6 (two plates in contact, docs/physics.md): no measurement"),
    Factor("fin-pair added mass, folded (x)", ("mechanism.fin_pair_added_mass_folded",),
           0.375, 0.625,
           "+-25 % on 0.5 (two stacked plates move as one of chord c, each carrying half "
           "its added mass; MechanismConfig): no measurement"),
    Factor("fin-pair normal force, folded (x)", ("mechanism.fin_pair_force_folded",),
           0.375, 0.625,
           "+-25 % on 0.5 (two stacked plates shed one wake, each feeling half a plate's "
           "force; MechanismConfig): no measurement"),
    Factor("hull axial C_D", ("hull.drag_coefficient_axial",), 0.10, 0.30,
           "0.1-0.3 for a streamlined slender body (Hoerner 1965, HullConfig)"),
    Factor("hull cross-flow C_D", ("hull.drag_coefficient_cross",), 1.0, 1.2,
           "circular cylinder at Re 1e4-1e5 (Hoerner 1965, HullConfig)"),
    Factor("stop time constant (s)", ("stops.bar_timeconst", "stops.buffer_timeconst",
                                      "stops.shaft_timeconst"), 0.0025, 0.005,
           "stiffest MuJoCo allows at the 1.25-ms step (2 dt) to twice as soft: a rubber "
           "buffer's stiffness is known to a factor of 2 (StopConfig)"),
    Factor("servo stall torque (N m)", ("mechanism.torque_limit",),
           0.9 * MechanismConfig().torque_limit, 1.1 * MechanismConfig().torque_limit,
           "+-10 %: unit-to-unit and supply spread of a datasheet figure (Savox SW-1212SG)"),
    Factor("servo no-load speed (rad/s)", ("mechanism.no_load_speed",),
           0.9 * MechanismConfig().no_load_speed, 1.1 * MechanismConfig().no_load_speed,
           "+-10 %: as the stall torque"),
    Factor("servo rotor inertia at the shaft (kg m^2)", ("mechanism.servo_armature",),
           0.5 * MechanismConfig().servo_armature, 2.0 * MechanismConfig().servo_armature,
           "x0.5-2 on 1.8e-3: a 16-mm coreless rotor's ~1e-7 kg m^2 behind the ~135:1 gear "
           "train the no-load speed implies, both estimates, not datasheet figures "
           "(MechanismConfig.servo_armature)"),
)


_V2_SLOPE = DuckConfig.v2().mechanism.fin_lift_slope  # 1/rad, the fitted one
# v2's fin law is fitted: its slope and stall angle are the uncertain coefficients, the
# rest as v1's (its lift-slope factor is replaced, the stall angle added)
V2_FACTORS: tuple[Factor, ...] = (
    FACTORS[0],
    Factor("fin lift slope (1/rad)", ("mechanism.fin_lift_slope",), 0.95 * _V2_SLOPE,
           1.16 * _V2_SLOPE,
           "-5 %: the fit to Pelletier & Mueller's AR-2 plate at 10-15 deg, whose C_L and C_D "
           "are rounded to 0.05 (+-5 % on C_N there); +16 %: that, and the fin's aspect ratio "
           "2.5 against the plate's 2, whose lifting-line slopes differ by 11 %"),
    Factor("fin stall angle (deg)", ("mechanism.fin_stall_angle",), 12.0, 20.0,
           "16 +- 4 deg: a fitted parameter 4 deg below the AR-2 plate's reported stall "
           "(20 deg; AR 1 stalls at 25-28 deg, Pelletier & Mueller 2000)"),
    *FACTORS[2:],
)
V2_GAITS = (("PPO default", PRETRAINED / "ppo_duckswim_v2"),)


@dataclass(frozen=True)
class Study:
    """What one study samples: the vehicle it samples around (``base``), its uncertain
    coefficients, the committed gaits it runs, its page (``page``: ``<page>.md`` and a
    folder of that name) and what the page says it leaves out."""

    version: int
    base: Callable[[], DuckConfig]
    factors: tuple[Factor, ...]
    gaits: tuple[tuple[str, Path], ...]
    page: str
    not_sampled: str

    @property
    def outputs(self) -> tuple[tuple[str, str], ...]:
        """The outputs in the page's order, with their units."""
        drives = [(f"drive {p:g} s distance", "m") for p in DRIVE_PERIODS] + [
            (f"drive {p:g} s folded", "share") for p in DRIVE_PERIODS]
        gaits = [(f"{label} {what}", unit) for label, _ in self.gaits
                 for what, unit in (("distance", "m"), ("CoT", "J/m"))]
        return tuple(drives + gaits)


_NOT_SAMPLED = ("the shaft and hull added mass (inertia\ncoefficients of a cylinder, known to "
                "a few per cent), the joints' viscous friction and\nthe stops' damping ratio "
                "(choices with no measurement, whose effect on these numbers the\nideal-fluid "
                "energy budget bounds: docs/physics.md).")
V1 = Study(1, DuckConfig, FACTORS, GAITS, "uncertainty",
           "Not sampled: the stall angle (it follows from the lift slope and C_D, since the "
           "normal\nforce is capped at the broadside plate's), " + _NOT_SAMPLED)
V2 = Study(2, DuckConfig.v2, V2_FACTORS, V2_GAITS, "uncertainty_v2",
           "The vehicle is DuckSwim-v2's (the fin law fitted to measured AR-2 plates: lift\n"
           "slope 2.63/rad, Viterna & Corrigan's post-stall force from a 16° stall), the gait\n"
           "its committed PPO one (v2 has no energy gait yet; its open-loop stroke, off by\n"
           "12 % at half the step, would band an integration error). Not sampled:\n"
           + _NOT_SAMPLED)
STUDIES = {"v1": V1, "v2": V2}


def config_of(values: Sequence[float], factors: Sequence[Factor] = FACTORS,
              base: DuckConfig | None = None) -> DuckConfig:
    """The vehicle ``base`` (default: v1's) with each factor's fields set to its value;
    ``ValueError`` (the config's own) naming a value out of the config's allowed range."""
    if len(values) != len(factors):
        raise ValueError(f"{len(values)} values for {len(factors)} factors")
    config = DuckConfig() if base is None else base
    changes: dict[str, dict[str, float]] = {}
    for factor, value in zip(factors, values, strict=True):
        for path in factor.fields:
            section, _, name = path.partition(".")
            changes.setdefault(section, {})[name] = float(value)
    for section, fields in changes.items():
        config = dataclasses.replace(
            config, **{section: dataclasses.replace(getattr(config, section), **fields)})
    return config


def latin_hypercube(samples: int, seed: int, factors: Sequence[Factor] = FACTORS
                    ) -> np.ndarray:
    """``samples`` × factors values: a seeded Latin hypercube (scipy.stats.qmc) over each
    factor's range, one sample in each of the ``samples`` equal strata of every factor."""
    from scipy.stats import qmc

    if samples < 2:
        raise ValueError(f"samples must be >= 2, got {samples}")
    unit = qmc.LatinHypercube(d=len(factors), seed=seed).random(samples)
    return qmc.scale(unit, [f.low for f in factors], [f.high for f in factors])


def morris_problem(factors: Sequence[Factor] = FACTORS) -> dict[str, Any]:
    """SALib's problem description of the factors."""
    return {"num_vars": len(factors), "names": [f.name for f in factors],
            "bounds": [[f.low, f.high] for f in factors]}


def morris_design(trajectories: int, seed: int, levels: int = 4,
                  factors: Sequence[Factor] = FACTORS) -> np.ndarray:
    """Morris's one-at-a-time trajectories (SALib): ``trajectories`` × (factors + 1)
    samples."""
    from SALib.sample import morris

    if trajectories < 2:
        raise ValueError(f"trajectories must be >= 2, got {trajectories}")
    return morris.sample(morris_problem(factors), N=trajectories, num_levels=levels,
                         seed=seed)


# Evaluation -------------------------------------------------------------------------
_POLICIES: dict[str, Any] = {}


def headline_numbers(config: DuckConfig, gaits: Sequence[tuple[str, str]] = GAITS
                     ) -> dict[str, float]:
    """The headline numbers of the vehicle ``config``: for the paper's drive at each t0
    ``drive <t0> s distance`` (m) and ``drive <t0> s folded`` (share of recovery time a
    pair is folded); for each gait ``<label> distance`` (m) and ``<label> CoT`` (J/m,
    electrical). ``RuntimeError`` if a gait's run diverges."""
    import duck_env
    from agents.evaluation.rollouts import rollout
    from agents.paper.experiment import run_metrics, run_torque
    from agents.policies.loading import load_policy

    out: dict[str, float] = {}
    for period in DRIVE_PERIODS:
        metrics = run_metrics(run_torque(period, config=config), period, config)
        out[f"drive {period:g} s distance"] = metrics.distance
        out[f"drive {period:g} s folded"] = metrics.recovery_folded_fraction
    env = duck_env.make(duck_env.ENV_ID_V1, config=config)
    try:
        for label, folder in gaits:
            key = str(folder)
            if key not in _POLICIES:  # once per worker: the policy does not read the config
                _POLICIES[key] = load_policy(folder, env)
            summary, _ = rollout(env, _POLICIES[key], seed=0)
            if summary.diverged:
                raise RuntimeError(f"{label} diverged on the vehicle {config}")
            out[f"{label} distance"] = summary.distance
            out[f"{label} CoT"] = summary.electrical_cost_of_transport
    finally:
        env.close()
    return out


def evaluate_all(design: np.ndarray, threads: int | None = None, progress: bool = True,
                 desc: str = "samples", study: Study = V1) -> list[dict[str, float]]:
    """The headline numbers of every row of ``design``, in order: one native vector env
    with a sub-env per row (:func:`agents.uncertainty.batch.batch_headline_numbers`; each
    row's figures equal :func:`headline_numbers`'s of its vehicle to the last digit), the kernel on
    ``threads`` threads (default: the CPUs this process may use), with a tqdm bar over the
    runs' control steps."""
    from tqdm import tqdm

    from agents.uncertainty.batch import batch_headline_numbers

    configs = [config_of(tuple(map(float, row)), study.factors, study.base())
               for row in design]
    steps = round(30.0 / 0.02) * (len(DRIVE_PERIODS) + len(study.gaits))
    with tqdm(total=steps, desc=desc, unit="step", disable=not progress) as bar:
        return batch_headline_numbers(configs, study.gaits, DRIVE_PERIODS, num_threads=threads,
                                      progress=bar.update, version=study.version)


# Summaries --------------------------------------------------------------------------
def bands(results: list[dict[str, float]], low: float = 5.0, high: float = 95.0
          ) -> dict[str, dict[str, float]]:
    """Per output: its ``low``-th, 50th and ``high``-th percentiles over the samples."""
    # nearest sample, no interpolation: a gait that swims backwards has an infinite CoT
    return {key: {"p_low": float(np.percentile(values, low, method="nearest")),
                  "median": float(np.percentile(values, 50.0, method="nearest")),
                  "p_high": float(np.percentile(values, high, method="nearest"))}
            for key, values in _columns(results).items()}


def claims(results: list[dict[str, float]], nominal: dict[str, float] | None = None,
           study: Study = V1) -> dict[str, int]:
    """In how many samples each headline claim holds; with the ``nominal`` vehicle's
    figures, also in how many each gait keeps ``KEEP`` of its nominal distance."""
    columns = _columns(results)
    drive = columns["drive 1 s distance"]
    folded = np.minimum(*(columns[f"drive {p:g} s folded"] for p in DRIVE_PERIODS))
    counted = {"samples": len(drive),
               "PPO default beats the paper's drive (t0 = 1 s)": int(np.sum(
                   columns["PPO default distance"] > drive)),
               f"fins fold ≥ {100 * FOLD_CLAIM:.0f} % of the recovery (t0 = 1 and 2 s)": int(
                   np.sum(folded >= FOLD_CLAIM))}
    if "PPO energy distance" in columns:  # (v1's study: v2 has no energy gait yet)
        counted[f"the energy gait meets the energy goal (>= {ENERGY_GOAL[0]:g} m at <= "
                f"{ENERGY_GOAL[1]:g} J/m)"] = int(np.sum(
                    (columns["PPO energy distance"] >= ENERGY_GOAL[0])
                    & (columns["PPO energy CoT"] <= ENERGY_GOAL[1])))
    for label, _ in (() if nominal is None else study.gaits):
        key = f"{label} distance"
        counted[f"{label} keeps >= {100 * KEEP:.0f} % of its nominal distance "
                f"({nominal[key]:.2f} m)"] = int(np.sum(columns[key] >= KEEP * nominal[key]))
    ranking = gait_ranking(results, study)
    nominal_order = max(set(ranking), key=ranking.count)
    counted[f"the gaits rank {nominal_order} by distance"] = ranking.count(nominal_order)
    return counted


def gait_ranking(results: list[dict[str, float]], study: Study = V1) -> list[str]:
    """Each sample's order of the gaits and the t0 = 1 s drive by distance, fastest
    first (``a > b > c``)."""
    labels = ["drive 1 s", *(label for label, _ in study.gaits)]
    return [" > ".join(sorted(labels, key=lambda name: -row[f"{name} distance"]))
            for row in results]


def morris_indices(design: np.ndarray, results: list[dict[str, float]], seed: int,
                   levels: int = 4, factors: Sequence[Factor] = FACTORS
                   ) -> dict[str, dict[str, list[float]]]:
    """Per output, Morris's μ* (mean absolute elementary effect: how far the output moves
    across a factor's range, in its own units), σ and μ*'s 95 % CI, per factor (SALib);
    a gait's CoT is left out if in some sample it swam less than ``MIN_COT_DISTANCE``."""
    from SALib.analyze import morris

    out = {}
    columns = _columns(results)
    for key, values in columns.items():
        if key.endswith(" CoT") and np.min(columns[key[:-4] + " distance"]) < MIN_COT_DISTANCE:
            continue  # a cost per metre of a gait that barely moves has no meaningful effect
        result = morris.analyze(morris_problem(factors), design, np.asarray(values),
                                num_levels=levels, seed=seed)
        out[key] = {"mu_star": [float(v) for v in result["mu_star"]],
                    "sigma": [float(v) for v in result["sigma"]],
                    "mu_star_conf": [float(v) for v in result["mu_star_conf"]]}
    return out


def _columns(results: list[dict[str, float]]) -> dict[str, np.ndarray]:
    if not results:
        raise ValueError("no samples")
    columns = {key: np.array([row[key] for row in results]) for key in results[0]}
    for key, values in columns.items():
        if np.any(np.isnan(values)):
            raise ValueError(f"{key}: NaN in samples {np.flatnonzero(np.isnan(values)).tolist()}")
    return columns


def nominal_values(factors: Sequence[Factor] = FACTORS, base: DuckConfig | None = None
                   ) -> list[float]:
    """Each factor at the vehicle ``base``'s value (default: v1's)."""
    base = DuckConfig() if base is None else base
    return [f.nominal_on(base) for f in factors]


def check_ranges(factors: Sequence[Factor] = FACTORS, base: DuckConfig | None = None) -> None:
    """``ValueError`` naming a factor whose range is empty or leaves out its nominal (on
    ``base``, default v1's vehicle)."""
    base = DuckConfig() if base is None else base
    for factor in factors:
        nominal = factor.nominal_on(base)
        if not (factor.low < factor.high and factor.low - 1e-12 <= nominal
                <= factor.high + 1e-12 and math.isfinite(factor.low)):
            raise ValueError(f"{factor.name}: range [{factor.low}, {factor.high}] must be "
                             f"increasing and hold the nominal {nominal}")
