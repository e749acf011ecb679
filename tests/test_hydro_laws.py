"""Hydrodynamics against analytic laws: added mass, quadratic drag, dissipation, momentum."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from conftest import (
    body_jacobians,
    drag_free_config,
    full_inertia,
    hull_axial_added_mass,
    negligible_mechanism_config,
    open_pair_factor,
)

from duck_env import DuckConfig, DuckSim
from duck_env.physics import hydro

# --- added mass -----------------------------------------------------------------------


@pytest.mark.parametrize(("axis", "force"), [(0, 1.0), (1, 1.0), (2, -2.0)])
def test_added_mass_translation(axis, force):
    """Newton's 2nd law with added mass: a = F / (m + m_a) along each hull axis, with
    m_a = k1·ρV axially and C_a·ρV (= C_a·ρπD²/4·L) in cross-flow; implicit added mass,
    so not the naive a = F/m. The gear equality and the buffer stop are active."""
    cfg = negligible_mechanism_config()
    sim = DuckSim(cfg)
    sim.data.xfrc_applied[sim.index.hull_body, axis] = force
    sim.step()
    coefficient = (
        cfg.hull.added_mass_coefficient_axial if axis == 0
        else cfg.hull.added_mass_coefficient_cross
    )
    added = coefficient * cfg.rho * cfg.hull.volume
    expected = force / (cfg.total_mass + added)
    assert sim.data.qacc[axis] == pytest.approx(expected, rel=1e-3)
    # The added mass really slows it down (not an explicit force that lags a step).
    naive = force / cfg.total_mass
    assert abs(sim.data.qacc[axis]) < abs(naive) * (1 - 0.5 * added / (cfg.total_mass + added))
    others = [i for i in range(3) if i != axis]
    assert np.abs(sim.data.qacc[others]).max() < 1e-3 * abs(expected)


def test_added_inertia_pitch():
    """Euler's law with strip-theory added inertia: θ̈ = τ / (I_yy + C_a·ρV·L²/12), with
    the solid-cylinder I_yy = m_h(3r² + L²)/12."""
    cfg = negligible_mechanism_config()
    sim = DuckSim(cfg)
    torque = 0.01
    sim.data.xfrc_applied[sim.index.hull_body, 4] = torque
    sim.step()
    hull = cfg.hull
    r, length = hull.diameter / 2, hull.length
    rigid = cfg.hull_mass * (3 * r**2 + length**2) / 12
    added = hull.added_mass_coefficient_cross * cfg.rho * hull.volume * length**2 / 12
    assert sim.data.qacc[4] == pytest.approx(torque / (rigid + added), rel=1e-3)
    assert sim.data.qacc[4] < 0.6 * torque / rigid  # added inertia ≈ rigid inertia here


def _fin_rig_added_inertia(cfg: DuckConfig) -> float:
    """Added inertia of one shaft with its two fins locked open, about the shaft hinge:
    strips C_a·ρπc²/4 per span at radius r (∫ r² dr), times the open pair's factor, and
    the rod ρπd²/4 over its length."""
    mech, rho = cfg.mechanism, cfg.rho
    outer, inner = mech.fin_root + mech.fin_span, mech.fin_root
    fins = (
        2 * open_pair_factor(cfg) * mech.fin_added_mass_coefficient * rho * math.pi
        * mech.fin_chord**2 / 4
        * (outer**3 - inner**3) / 3
    )
    shaft = rho * math.pi * mech.shaft_diameter**2 / 4 * mech.shaft_length**3 / 3
    return fins + shaft


def test_fin_added_inertia_in_generalized_mass():
    """Strip theory: the generalized added mass of a shaft DoF (fins open) equals
    2·C_a·ρπc²/4·(R³ − r0³)/3 + ρπd²/4·L³/3 (Jacobians from MuJoCo's mj_jac)."""
    cfg = DuckConfig(hull_fixed=True, fin_mode="locked_open", gravity=0.0)
    sim = DuckSim(cfg)
    added = full_inertia(sim, added_mass=True) - full_inertia(sim, added_mass=False)
    shaft = sim.index.shaft_dof
    assert added[shaft, shaft] == pytest.approx([_fin_rig_added_inertia(cfg)] * 2, rel=1e-9)
    assert added[shaft[0], shaft[1]] == pytest.approx(0.0, abs=1e-12)  # fixed hull


def test_fin_added_inertia_on_bollard_rig():
    """Euler's law on the bollard rig: with the fins locked open, τ/φ̈ grows by the
    added inertia of fins + shaft when water is switched on (τ/φ̈_on − τ/φ̈_off = I_a).
    5% tolerance: the lock and gear are soft (solimp 0.99) constraints."""
    cfg = DuckConfig(hull_fixed=True, fin_mode="locked_open", gravity=0.0)
    u = 0.05
    torque = u * cfg.mechanism.torque_limit
    inertia = {}
    for water in (True, False):
        sim = DuckSim(cfg, hydrodynamics=water)
        sim.data.ctrl[:] = u
        sim.step()
        inertia[water] = torque / sim.data.qacc[sim.index.shaft_dof]
    measured = inertia[True] - inertia[False]
    assert measured == pytest.approx([_fin_rig_added_inertia(cfg)] * 2, rel=0.05)


# --- quadratic drag ------------------------------------------------------------------


def _hull_axial_drag_constant(cfg: DuckConfig) -> float:
    return 0.5 * cfg.rho * cfg.hull.drag_coefficient_axial * math.pi * cfg.hull.diameter**2 / 4


def test_quadratic_drag_coasting():
    """Morison drag F = −k v|v|, k = ½ρC_D·πD²/4: coasting obeys
    (m + m_a) dv/dt = −k v², i.e. 1/v = 1/v0 + k t/(m + m_a)."""
    cfg = negligible_mechanism_config()
    sim = DuckSim(cfg)
    v0 = 0.3
    qvel = np.zeros(sim.model.nv)
    qvel[0] = v0
    sim.reset(qvel=qvel)
    mass = cfg.total_mass + hull_axial_added_mass(cfg)
    k = _hull_axial_drag_constant(cfg)
    errors = []
    for _ in range(int(round(3.0 / cfg.timestep))):
        sim.step()
        expected = 1.0 / (1.0 / v0 + k * sim.data.time / mass)
        errors.append(sim.data.qvel[0] / expected - 1.0)
    assert sim.data.time == pytest.approx(3.0)
    assert np.max(np.abs(errors)) < 0.01
    assert sim.data.qvel[0] < 0.9 * v0  # it did slow down (by ~14%)
    assert abs(sim.data.qpos[1]) < 1e-6 and abs(sim.data.qpos[2]) < 1e-4


def test_constant_force_terminal_speed():
    """Quadratic drag under a constant force F from rest: v(t) = U tanh(t√(kF)/(m+m_a)),
    terminal speed U = √(F/k)."""
    cfg = negligible_mechanism_config()
    sim = DuckSim(cfg)
    force = 2.0
    sim.data.xfrc_applied[sim.index.hull_body, 0] = force
    mass = cfg.total_mass + hull_axial_added_mass(cfg)
    k = _hull_axial_drag_constant(cfg)
    speed = math.sqrt(force / k)
    errors = []
    for _ in range(int(round(3.0 / cfg.timestep))):
        sim.step()
        expected = speed * math.tanh(sim.data.time * math.sqrt(k * force) / mass)
        errors.append(sim.data.qvel[0] / expected - 1.0)
    assert np.max(np.abs(errors)) < 0.01
    assert sim.data.qvel[0] > 0.5 * speed  # well into the nonlinear regime


@pytest.mark.parametrize("seed", range(4))
def test_drag_dissipates(seed):
    """Second law of thermodynamics for Morison drag: its power on any motion is
    P = Q·q̇ = Σ F_p·v_p = −Σ k|v|³ ≤ 0 (strictly < 0 when moving). Per-axis Morison
    strips (v0's fins); the plate model's own law is in tests/test_plate.py."""
    sim = DuckSim(DuckConfig.v0())
    rng = np.random.default_rng(seed)
    qpos = sim.rest_qpos()
    quat = rng.normal(size=4)
    qpos[3:7] = quat / np.linalg.norm(quat)
    qpos[sim.index.shaft_qpos] = rng.uniform(-1.5, 1.5, 2)
    fin = rng.uniform(0.2, 1.5, 2)
    qpos[sim.index.fin_a_qpos] = fin
    qpos[sim.index.fin_b_qpos] = fin
    sim.reset(qpos=qpos, qvel=rng.normal(scale=2.0, size=sim.model.nv))
    mujoco.mj_forward(sim.model, sim.data)
    jac = body_jacobians(sim)
    twists = np.einsum("bni,n->bi", jac, sim.data.qvel)
    point_forces, wrenches, _ = hydro.drag_point_forces(twists, sim.tables)
    generalized = hydro.generalized_force(jac, wrenches)
    power = float(generalized @ sim.data.qvel)
    # Point velocities in body axes, computed independently: v_p = v + ω × p.
    tables = sim.tables
    omega = twists[tables.point_body, :3]
    vel = twists[tables.point_body, 3:] + np.cross(omega, tables.point_pos)
    expected = -float(np.sum(tables.point_k * np.abs(vel) ** 3))
    assert np.sum(point_forces * vel) == pytest.approx(expected, rel=1e-10)
    assert power == pytest.approx(expected, rel=1e-10)
    assert power < 0.0


# --- momentum of an ideal-fluid swimmer ------------------------------------------------


def _drive_shafts(sim: DuckSim, period: float, seconds: float, every: int = 4):
    """Track φ_ref = 60° sin(2πt/T) with the baseline's PD law; record x, v_x, P_x."""
    data, ix = sim.data, sim.index
    amp, omega = math.radians(60.0), 2 * math.pi / period
    limit = sim.config.mechanism.torque_limit
    xs, vxs, momentum = [], [], []
    for i in range(int(round(seconds / sim.config.timestep))):
        ref = amp * math.sin(omega * data.time)
        rate = amp * omega * math.cos(omega * data.time)
        torque = 4.0 * (ref - data.qpos[ix.shaft_qpos]) + 0.2 * (rate - data.qvel[ix.shaft_dof])
        data.ctrl[:] = np.clip(torque / limit, -1, 1)
        sim.step()
        xs.append(data.qpos[0])
        vxs.append(data.qvel[0])
        if i % every == 0:
            momentum.append((full_inertia(sim, added_mass=True) @ data.qvel)[0])
    return np.array(xs), np.array(vxs), np.array(momentum)


def test_ideal_fluid_reciprocal_stroke_no_net_motion():
    """Momentum conservation in an ideal fluid (no drag, no gravity): the total x
    momentum of body + added mass, [(M + M_a) q̇]_x, stays 0; with the fins locked the
    stroke is a 1-DoF (reciprocal) shape change, so the hull returns to where it was
    after each whole cycle (scallop-theorem analogue of potential flow)."""
    sim = DuckSim(drag_free_config(fin_mode="locked_open"))
    period = 1.0
    xs, vxs, momentum = _drive_shafts(sim, period, 2 * period)
    one_cycle = int(round(period / sim.config.timestep))
    excursion = np.ptp(xs[one_cycle - 1:])
    assert excursion > 5e-3  # the hull does recoil (~1.6 cm) within a stroke
    drift = xs[-1] - xs[one_cycle - 1]
    assert abs(drift) < 0.02 * excursion  # measured 0.4% (first-order in h)
    assert abs(vxs[one_cycle:].mean()) < 0.01 * np.abs(vxs).max()
    scale = sim.config.total_mass * np.abs(vxs).max()
    assert np.abs(momentum).max() < 0.03 * scale  # measured 1.4% at h = 5 ms, O(h)


def test_ideal_fluid_passive_fins_drift_is_small():
    """Momentum conservation in an ideal fluid with passive fins: the net x momentum
    stays near 0 and the mean hull velocity over the drive is a small fraction of its
    recoil speed. (Passive fins make a 2-DoF shape loop, which may swim a little in
    potential flow, so the bound on the mean speed is loose; the momentum bound is the
    law.)"""
    sim = DuckSim(drag_free_config())
    xs, vxs, momentum = _drive_shafts(sim, 1.0, 2.0)
    peak = np.abs(vxs).max()
    assert peak > 0.02
    assert abs(vxs.mean()) < 0.05 * peak  # measured 0.7% (v0: 2.1%)
    assert np.abs(momentum).max() < 0.1 * sim.config.total_mass * peak  # measured 1.6% (v0: 7.3%)
