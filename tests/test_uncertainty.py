"""duck-uncertainty: the sampled vehicles, the design's properties, the sensitivity
indices on a known function, and the page (the figures come from ``duck-uncertainty``)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from agents.uncertainty.study import (
    FACTORS,
    bands,
    check_ranges,
    claims,
    config_of,
    latin_hypercube,
    nominal_values,
)
from duck_env.vehicle.config import DuckConfig


def test_every_range_is_sourced_and_holds_its_nominal_value():
    check_ranges()
    assert len(FACTORS) >= 8 and all(f.source for f in FACTORS)
    with pytest.raises(ValueError, match="must be increasing and hold the nominal"):
        check_ranges((dataclasses.replace(FACTORS[0], low=1.3),))


def test_the_latin_hypercube_puts_one_sample_in_every_stratum_of_every_factor():
    """Latin-hypercube design: each factor's range cut into N equal strata holds exactly
    one of the N samples; the design is a function of its seed."""
    design = latin_hypercube(64, seed=3)
    assert design.shape == (64, len(FACTORS))
    for column, factor in zip(design.T, FACTORS, strict=True):
        strata = np.floor((column - factor.low) / (factor.high - factor.low) * 64)
        assert sorted(strata.astype(int)) == list(range(64))
    np.testing.assert_array_equal(design, latin_hypercube(64, seed=3))
    assert not np.array_equal(design, latin_hypercube(64, seed=4))
    with pytest.raises(ValueError, match="samples must be >= 2"):
        latin_hypercube(1, seed=0)


def test_a_sample_sets_every_field_of_its_factors_and_nothing_else():
    values = [f.high for f in FACTORS]
    config = config_of(values)
    stops = config.stops
    assert stops.bar_timeconst == stops.buffer_timeconst == stops.shaft_timeconst == 0.005
    assert config.mechanism.fin_drag_coefficient == 1.5
    assert config.hull.drag_coefficient_axial == 0.3
    # untouched fields keep the default vehicle's values
    default = DuckConfig()
    assert config.mechanism.fin_span == default.mechanism.fin_span
    assert config.hull.added_mass_coefficient_cross == default.hull.added_mass_coefficient_cross
    assert config.rho == default.rho and config.timestep == default.timestep
    with pytest.raises(ValueError, match="3 values for"):
        config_of([1.0, 2.0, 3.0])


def test_the_nominal_sample_is_the_default_vehicle_and_hull_drag_slows_the_drive():
    """Identity: every factor at its nominal value swims the paper's drive exactly as the
    default vehicle does. Morison drag opposes motion: under the same drive, a hull of
    lower axial C_D swims farther, of higher C_D less far."""
    from agents.paper.experiment import run_metrics, run_torque

    def distance(config: DuckConfig) -> float:
        return run_metrics(run_torque(1.0, seconds=5.0, config=config), 1.0, config).distance

    nominal = distance(config_of(nominal_values()))
    assert nominal == distance(DuckConfig())
    index = [f.fields for f in FACTORS].index(("hull.drag_coefficient_axial",))
    low, high = nominal_values(), nominal_values()
    low[index], high[index] = FACTORS[index].low, FACTORS[index].high
    assert distance(config_of(low)) > nominal > distance(config_of(high))


def _synthetic(rows: int, rng: np.random.Generator) -> list[dict[str, float]]:
    return [{"drive 1 s distance": 5.0 + rng.normal(0, 0.1), "drive 1 s folded": 0.9,
             "drive 2 s distance": 2.0, "drive 2 s folded": 0.85 if k % 2 else 0.7,
             "PPO default distance": 10.0 if k < rows - 1 else 4.0,
             "PPO default CoT": 20.0, "PPO energy distance": 9.0, "PPO energy CoT": 5.0,
             "CMA-ES stroke distance": 0.5 if k == 0 else 8.0,
             "CMA-ES stroke CoT": math.inf if k == 0 else 17.0} for k in range(rows)]


def test_bands_and_claims_count_the_samples_where_each_claim_holds():
    results = _synthetic(10, np.random.default_rng(0))
    spread = bands(results)
    assert spread["PPO energy CoT"] == {"p_low": 5.0, "median": 5.0, "p_high": 5.0}
    # nearest-sample percentiles: the sample that swam backwards (CoT ∞) is the top one
    assert spread["CMA-ES stroke CoT"]["p_low"] == 17.0
    assert math.isinf(spread["CMA-ES stroke CoT"]["p_high"])
    counted = claims(results)
    assert counted["samples"] == 10
    assert counted["PPO default beats the paper's drive (t0 = 1 s)"] == 9
    assert counted["fins fold ≥ 80 % of the recovery (t0 = 1 and 2 s)"] == 5
    assert counted["the energy gait meets the energy goal (>= 9 m at <= 6.5 J/m)"] == 10
    kept = claims(results, nominal={**results[1], "CMA-ES stroke distance": 8.5})
    assert kept["CMA-ES stroke keeps >= 90 % of its nominal distance (8.50 m)"] == 9
    assert kept["PPO default keeps >= 90 % of its nominal distance (10.00 m)"] == 9
    with pytest.raises(ValueError, match="PPO energy CoT: NaN in samples"):
        claims([{**results[0], "PPO energy CoT": math.nan}])


def test_morris_indices_find_the_one_factor_a_known_function_depends_on():
    """Morris's μ* of y = 3 x₀ (x₀ the fin C_D, over its 1.1-1.5 range) is 3 for that
    factor (the slope, per unit of the factor) and 0 for every other; a gait's CoT is
    left out when in some sample that gait barely moved."""
    pytest.importorskip("SALib")
    from agents.uncertainty.study import morris_design, morris_indices

    design = morris_design(4, seed=0)
    assert design.shape == (4 * (len(FACTORS) + 1), len(FACTORS))
    base = _synthetic(len(design), np.random.default_rng(1))
    results = [{**row, "drive 1 s distance": 3.0 * x[0]}
               for row, x in zip(base, design, strict=True)]
    indices = morris_indices(design, results, seed=0)
    mu = indices["drive 1 s distance"]["mu_star"]
    # SALib's elementary effects are per unit of the scaled factor: slope × range
    assert mu[0] == pytest.approx(3.0 * (FACTORS[0].high - FACTORS[0].low))
    assert max(mu[1:]) == pytest.approx(0.0, abs=1e-12)
    assert "CMA-ES stroke CoT" not in indices and "PPO energy CoT" in indices


def test_the_page_writes_its_tables_plots_and_raw_results(tmp_path):
    pytest.importorskip("SALib")
    import json

    from agents.uncertainty.report import write_report
    from agents.uncertainty.study import morris_design, morris_indices

    rng = np.random.default_rng(2)
    lhs = latin_hypercube(8, seed=0)
    morris = morris_design(2, seed=0)
    lhs_results, morris_results = _synthetic(8, rng), _synthetic(len(morris), rng)
    indices = morris_indices(morris, morris_results, seed=0)
    nominal = _synthetic(2, rng)[1]
    page = write_report(tmp_path, "duck-uncertainty --samples 8", nominal, lhs, lhs_results,
                        morris, morris_results, indices,
                        {"samples": 8, "trajectories": 2, "levels": 4, "seed": 0,
                         "threads": 1})
    text = page.read_text()
    assert "| PPO energy CoT (J/m) | 5 | 5 | 5 | 5 |" in text
    assert "∞ (swam backwards)" in text
    assert "PPO default beats the paper's drive (t0 = 1 s): **7 of 8** samples" in text
    assert (tmp_path / "uncertainty" / "bands.png").stat().st_size > 0
    assert (tmp_path / "uncertainty" / "morris.png").stat().st_size > 0
    raw = json.loads((tmp_path / "uncertainty" / "results.json").read_text())
    assert len(raw["lhs"]["results"]) == 8 and raw["lhs"]["design"] == lhs.tolist()
    # --report-only: the same page again from results.json
    from agents.uncertainty.report import rewrite_report

    page.unlink()
    assert rewrite_report(tmp_path).read_text() == text


def test_the_command_refuses_a_design_too_small_to_analyse():
    from agents.cli.uncertainty import main

    with pytest.raises(SystemExit, match="--trajectories must be >= 2, got 1"):
        main(["--trajectories", "1"])


def test_the_batched_study_is_the_single_env_study_to_the_last_digit():
    """Determinism across implementations: two sampled vehicles, each a sub-env of one
    native vector env (their own models: servo, stops, coefficients), give the paper's
    drive's distance and fold share (read at every substep) and a committed gait's
    distance and cost of transport exactly as single envs of those vehicles do."""
    from agents.uncertainty.batch import batch_headline_numbers
    from agents.uncertainty.study import DRIVE_PERIODS, GAITS, config_of, headline_numbers

    configs = [config_of(row) for row in latin_hypercube(2, seed=3)]
    assert configs[0] != configs[1]
    batched = batch_headline_numbers(configs, GAITS[:1], DRIVE_PERIODS)
    single = [headline_numbers(config, GAITS[:1]) for config in configs]
    assert batched == single
    assert batched[0] != batched[1]


def test_the_v2_study_samples_around_v2s_fitted_law_and_writes_its_own_page(tmp_path):
    """``duck-uncertainty --vehicle v2``: its factors hold v2's nominal values (the fitted
    slope 2.63/rad and stall angle 16° inside their ranges), its nominal sample is v2's
    vehicle exactly, and its page (``uncertainty_v2.md``, its own folder) has a row for its
    one gait and no energy-goal claim, whose gait it does not have."""
    pytest.importorskip("SALib")
    from agents.uncertainty.report import rewrite_report, write_report
    from agents.uncertainty.study import V2, morris_design, morris_indices

    base = DuckConfig.v2()
    check_ranges(V2.factors, base)
    assert config_of(nominal_values(V2.factors, base), V2.factors, base) == base
    names = [f.fields[0] for f in V2.factors]
    assert "mechanism.fin_stall_angle" in names and "mechanism.fin_lift_slope" in names
    keep = {"drive 1 s distance", "drive 2 s distance", "drive 1 s folded", "drive 2 s folded",
            "PPO default distance", "PPO default CoT"}
    rng = np.random.default_rng(4)
    lhs = latin_hypercube(8, seed=0, factors=V2.factors)
    morris = morris_design(2, seed=0, factors=V2.factors)
    trim = lambda rows: [{k: v for k, v in row.items() if k in keep} for row in rows]  # noqa: E731
    lhs_results, morris_results = trim(_synthetic(8, rng)), trim(_synthetic(len(morris), rng))
    indices = morris_indices(morris, morris_results, seed=0, factors=V2.factors)
    nominal = trim(_synthetic(2, rng))[1]
    page = write_report(tmp_path, "duck-uncertainty --vehicle v2", nominal, lhs, lhs_results,
                        morris, morris_results, indices,
                        {"samples": 8, "trajectories": 2, "levels": 4, "seed": 0,
                         "threads": 1}, V2)
    text = page.read_text()
    assert page.name == "uncertainty_v2.md" and "(DuckSwim-v2)" in text
    assert "| PPO default distance (m) |" in text and "PPO energy" not in text
    assert "energy goal" not in text and "fin stall angle (deg) | 16 |" in text
    assert (tmp_path / "uncertainty_v2" / "bands.png").stat().st_size > 0
    page.unlink()
    assert rewrite_report(tmp_path, V2).read_text() == text
