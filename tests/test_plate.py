"""The v1 fin model: each fin a flat plate hinged at its leading edge (``fin_model="plate"``).

Laws checked on :mod:`duck_env.physics.hydro` directly (one fin translating at speed U and
incidence α in its own frame: x along the chord from the hinge, y the plate normal):
thin-airfoil normal force below stall and a broadside plate's force above it, the centre
of pressure between the quarter chord and mid-chord behind the leading edge, a plate that
trails when its hinge leads (weathervane) whatever its added-mass coefficient, the steady
Munk couple taken out, the pair factors, and dissipation at the drag points.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from duck_env import DuckConfig, DuckSim
from duck_env.physics import hydro

SPEED = 0.7  # m/s


@pytest.fixture(scope="module")
def plate():
    sim = DuckSim(DuckConfig(), backend="numpy")
    tables = sim.tables
    row = int(np.searchsorted(tables.body_ids, sim.index.fin_a_bodies[0]))
    return sim.config, tables, row


def _fin_loads(tables, row, alpha: float, hinge_leading: bool, scale: float = 1.0):
    """(normal force N, torque about the span axis z at the hinge N·m) on one fin
    translating at SPEED and incidence ``alpha``; other bodies at rest."""
    twists = np.zeros((tables.num_bodies, 6))
    sign = -1.0 if hinge_leading else 1.0
    twists[row, 3:5] = sign * SPEED * math.cos(alpha), SPEED * math.sin(alpha)
    force_scale = np.full(len(tables.plate_row), scale)
    _, wrenches, _ = hydro.drag_point_forces(twists, tables, force_scale)
    ones, zeros = np.ones(tables.num_bodies), np.zeros(tables.num_bodies)
    bias = hydro.added_mass_bias(twists, np.zeros_like(twists), tables, ones, zeros)
    return wrenches[row, 4], wrenches[row, 2] + bias[row, 2]


def _reference(cfg: DuckConfig) -> tuple[float, float]:
    """(½ρ·C_D·A, ½ρ·a·A) of one fin (kg/m)."""
    mech = cfg.mechanism
    half_rho_area = 0.5 * cfg.rho * mech.fin_chord * mech.fin_span
    return half_rho_area * mech.fin_drag_coefficient, half_rho_area * mech.lift_slope


@pytest.mark.parametrize("alpha_deg", [2.0, 5.0, 10.0, 30.0, 60.0, 90.0])
def test_normal_force_is_thin_airfoil_below_stall_and_broadside_above(plate, alpha_deg):
    """Quasi-steady flat plate: N = (½ρaA sinα cosα + ½ρC_D·A sin²α)·U² while that is below a
    broadside plate's ½ρC_D·A·U² (stall, Hoerner), which bounds it at every incidence."""
    cfg, tables, row = plate
    drag, lift = _reference(cfg)
    alpha = math.radians(alpha_deg)
    normal, _ = _fin_loads(tables, row, alpha, hinge_leading=True)
    attached = (lift * math.sin(alpha) * math.cos(alpha) + drag * math.sin(alpha) ** 2)
    expected = min(attached, drag) * SPEED**2
    assert -normal == pytest.approx(expected, rel=1e-12)
    assert -normal <= drag * SPEED**2 * (1 + 1e-12)
    assert (attached * SPEED**2 > drag * SPEED**2) == (alpha_deg >= 30.0)  # stalled there


def test_pair_shielding_scales_the_normal_force(plate):
    """Two stacked fins shed one wake: the force factor g multiplies the normal force."""
    cfg, tables, row = plate
    full, _ = _fin_loads(tables, row, math.radians(5.0), True, 1.0)
    half, _ = _fin_loads(tables, row, math.radians(5.0), True, 0.5)
    assert half == pytest.approx(0.5 * full, rel=1e-12)


@pytest.mark.parametrize("alpha_deg", [2.0, 10.0, 30.0, 60.0, 89.0])
def test_centre_of_pressure_between_quarter_chord_and_mid_chord(plate, alpha_deg):
    """Thin-airfoil theory puts the attached flow's centre of pressure at the quarter chord
    from the leading edge; separated flow moves it towards mid-chord (Hoerner). Measured
    from the hinge: in [c/4, c/2] when the hinge leads, in [c/2, 3c/4] when the free edge
    leads, and at the quarter chord itself at small incidence."""
    cfg, tables, row = plate
    chord = cfg.mechanism.fin_chord
    for hinge_leading, low, high in ((True, 0.25, 0.5), (False, 0.5, 0.75)):
        normal, torque = _fin_loads(tables, row, math.radians(alpha_deg), hinge_leading)
        x_cp = torque / normal / chord  # τ_z = x·F_y for a force on the chord line
        assert low - 1e-9 <= x_cp <= high + 1e-9, (hinge_leading, x_cp)
    normal, torque = _fin_loads(tables, row, math.radians(0.5), True)
    assert torque / normal / chord == pytest.approx(0.25, abs=0.02)


@pytest.mark.parametrize("added_mass_scale", [0.7, 1.0, 1.3])
@pytest.mark.parametrize("alpha_deg", [3.0, 15.0, 45.0])
def test_plate_hinged_at_its_leading_edge_trails(added_mass_scale, alpha_deg):
    """Weathervane law: a plate pivoted ahead of its centre of pressure turns back into
    the stream, τ_z·v_n < 0, whatever its added-mass coefficient (×0.7 … ×1.3). v0's
    isolated strips, whose Munk couple acts without circulation, turn it broadside."""
    base = DuckConfig()
    for fin_model, restoring in (("plate", True), ("isolated_strips", False)):
        mech = dataclasses.replace(
            base.mechanism, fin_model=fin_model,
            fin_lift_slope=None if fin_model == "plate" else 0.0,
            fin_added_mass_coefficient=added_mass_scale * base.mechanism.fin_added_mass_coefficient)
        sim = DuckSim(dataclasses.replace(base, mechanism=mech), backend="numpy")
        row = int(np.searchsorted(sim.tables.body_ids, sim.index.fin_a_bodies[0]))
        normal, torque = _fin_loads(sim.tables, row, math.radians(alpha_deg), True)
        v_n = SPEED * math.sin(math.radians(alpha_deg))
        assert (torque * v_n < 0) == restoring, (fin_model, torque)


def test_steady_munk_couple_is_taken_out_of_the_plate(plate):
    """For a plate in steady translation the added mass's -ξ ×* Sξ holds the Munk couple
    -m v_n v_t about the span axis (Newman §4.13); the plate model adds it back exactly
    (the quarter-chord circulation carries that moment), leaving no couple."""
    cfg, tables, row = plate
    twists = np.zeros((tables.num_bodies, 6))
    twists[row, 3:6] = [-0.4, 0.3, 0.05]
    ones, zeros = np.ones(tables.num_bodies), np.zeros(tables.num_bodies)
    kirchhoff = hydro.added_mass_bias(twists, np.zeros_like(twists), tables)
    plate_bias = hydro.added_mass_bias(twists, np.zeros_like(twists), tables, ones, zeros)
    mass = tables.plate_strip_mass.sum()
    assert kirchhoff[row, 2] == pytest.approx(-mass * 0.3 * -0.4, rel=1e-12)
    assert plate_bias[row, 2] == pytest.approx(0.0, abs=1e-15)
    assert plate_bias[row, :2] == pytest.approx(kirchhoff[row, :2], rel=1e-12)


def test_pair_factors_are_the_documented_laws(plate):
    """f(θ) = folded + (open − folded) sin²θ on each fin's added mass (1 elsewhere), with
    f(0) = ``fin_pair_added_mass_folded`` and f(π/2) = ``fin_pair_added_mass_open``;
    g(θ) = force_folded + (1 − force_folded) sin²θ; f' = (open − folded) sin 2θ."""
    cfg, tables, _ = plate
    mech = cfg.mechanism
    angles = np.array([0.0, math.pi / 6, math.pi / 2, 1.0])
    mass, slope, force = hydro.plate_factors(angles, tables)
    rise = mech.fin_pair_added_mass_open - mech.fin_pair_added_mass_folded
    assert mass == pytest.approx(mech.fin_pair_added_mass_folded + rise * np.sin(angles) ** 2)
    assert slope == pytest.approx(rise * np.sin(2 * angles))
    step = 1e-6
    numeric = (hydro.plate_factors(angles + step, tables)[0]
               - hydro.plate_factors(angles - step, tables)[0]) / (2 * step)
    assert slope == pytest.approx(numeric, rel=1e-6, abs=1e-9)
    folded = mech.fin_pair_force_folded
    assert force == pytest.approx(folded + (1 - folded) * np.sin(angles) ** 2)
    sim = DuckSim(dataclasses.replace(cfg, fin_mode="locked_open"), backend="numpy")
    qpos = sim.rest_qpos()
    matrices = hydro.added_mass_matrices(sim.tables, qpos)
    rows = sim.tables.plate_row
    assert matrices[rows] == pytest.approx(mech.fin_pair_added_mass_open
                                           * sim.tables.added_mass[rows], rel=1e-12)
    others = np.setdiff1d(np.arange(sim.tables.num_bodies), rows)
    assert np.array_equal(matrices[others], sim.tables.added_mass[others])


@pytest.mark.parametrize("seed", range(3))
def test_plate_forces_dissipate_at_their_points(plate, seed):
    """Second law, locally: at each drag point of a plate the normal force opposes the
    normal velocity, F_n·v_n ≤ 0 (its circulatory part may still do work on the plate's
    rotation through the quarter-chord couple, as in flutter)."""
    _, tables, _ = plate
    rng = np.random.default_rng(seed)
    twists = rng.normal(size=(tables.num_bodies, 6))
    point_forces, _, _ = hydro.drag_point_forces(
        twists, tables, rng.uniform(0.5, 1.0, len(tables.plate_row)))
    vel = (tables.point_map @ twists[tables.point_body, :, None])[..., 0]
    points = tables.plate_points
    assert (point_forces[points, 1] * vel[points, 1] <= 0).all()
    assert (point_forces[points, 1] != 0).any()
