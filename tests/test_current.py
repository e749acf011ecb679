"""Ambient current and the per-simulation parameter channel, tested against their laws.

A steady uniform current U: the water's forces depend on the motion relative to it only
(no Froude-Krylov force without a pressure gradient), so the flow past a vehicle in a
current is still-water flow in the frame moving with U (Galilean invariance).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from duck_env import DuckConfig, DuckSim
from duck_env.physics import hydro
from duck_env.simulation.batch import BatchDuckSim
from duck_env.vehicle.parameters import SimParameters, default_rows

BACKENDS = ("c", "numpy")
U = 0.1  # m/s along world x, about half the paper's drive's speed


def _loads(sim: DuckSim, parameters: np.ndarray | None = None):
    """The NumPy reference's water loads (qfrc, inertia) at ``sim``'s current state."""
    data = sim.data
    mujoco.mj_forward(sim.model, data)
    bodies, roots = sim._bodies, sim._roots
    qfrc, inertia, _ = hydro.hydrodynamic_loads(
        sim.tables, sim.model.opt.timestep, data.xpos[bodies],
        data.xmat[bodies].reshape(-1, 3, 3), data.subtree_com[roots], data.cdof,
        data.cdof_dot, data.qvel, data.qpos, parameters)
    return qfrc, inertia


def test_a_vehicle_moving_with_the_current_feels_only_buoyancy():
    """Law: relative velocity zero ⇒ no drag, no circulation, no added-mass force: a
    vehicle (at any orientation) translating with the current gets exactly the loads it
    gets at rest in still water (buoyancy only)."""
    sim = DuckSim()
    rng = np.random.default_rng(0)
    current = np.array([0.2, -0.1, 0.05])
    row = SimParameters(current=tuple(current)).row()
    quat = rng.normal(size=4)
    qpos = sim.rest_qpos()
    qpos[3:7] = quat / np.linalg.norm(quat)
    sim.data.qpos[:] = qpos
    sim.data.qvel[:] = 0.0
    at_rest, _ = _loads(sim)
    sim.data.qvel[:3] = current  # the free joint's linear velocity is in world axes
    moving, _ = _loads(sim, row)
    np.testing.assert_allclose(moving, at_rest, atol=1e-13)
    # and the same motion in still water is resisted
    still, _ = _loads(sim)
    assert np.abs(still - at_rest).max() > 1e-3


@pytest.mark.parametrize("backend", BACKENDS)
def test_passive_vehicle_released_in_a_current_follows_the_quadratic_drag_law(backend):
    """Law: a rigid, neutrally buoyant body released at rest in a current U approaches it
    as m du/dt = −K u² for the relative speed u = U − v, i.e. u(t) = U / (1 + t/τ) with
    τ = m / (K U): m the vehicle's mass plus added mass along x (its joint-space inertia),
    K the drag constant of the rest pose (−F/V², measured at V = U and checked quadratic
    at 2U). Fins locked shut (a rigid vehicle); within 3 % of u over 30 s (the vehicle
    pitches a few degrees, which the law does not have). NumPy over the first 3 s."""
    config = DuckConfig(current=(U, 0.0, 0.0), fin_mode="locked_closed")
    still = DuckSim(DuckConfig(fin_mode="locked_closed"), backend="numpy")
    mass = still.full_inertia()[0, 0]

    def drag_x(speed: float) -> float:
        still.reset()
        still.data.qvel[0] = speed
        return _loads(still)[0][0] - _loads_at_rest[0]

    still.reset()
    _loads_at_rest = _loads(still)[0]
    k = -drag_x(U) / U**2
    assert -drag_x(2 * U) / (2 * U) ** 2 == pytest.approx(k, rel=1e-9)  # quadratic in speed
    tau = mass / (k * U)
    sim = DuckSim(config, backend=backend)
    seconds = 30.0 if backend == "c" else 3.0
    times, speeds = [], []
    for _ in range(int(round(seconds / 0.5))):
        sim.advance(400)  # 0.5 s
        times.append(sim.data.time)
        speeds.append(sim.data.qvel[0])
    relative = U - np.array(speeds)
    law = U / (1.0 + np.array(times) / tau)
    np.testing.assert_allclose(relative, law, rtol=0.03)
    assert np.all(np.diff(speeds) > 0)  # it keeps approaching the current


@pytest.mark.parametrize("backend", BACKENDS)
def test_motion_in_a_current_is_still_water_motion_from_the_matching_velocity(backend):
    """Law (Galilean invariance): a vehicle driven by the paper's sinusoidal torque in a
    current U, from rest, moves relative to the water exactly as the same vehicle in still
    water started at −U: same joint angles, orientation and relative velocity, positions
    shifted by U t (to 1e-9 after 2 s, rounding of the two formulations apart)."""
    current = np.array([0.08, 0.05, -0.02])
    in_current = DuckSim(DuckConfig(current=tuple(current)), backend=backend)
    still = DuckSim(DuckConfig(), backend=backend)
    qvel = np.zeros(still.model.nv)
    qvel[:3] = -current
    still.reset(still.rest_qpos(), qvel)
    for step in range(100):  # 2 s of 20-ms control steps
        command = math.sin(2 * math.pi * step * 0.02)
        for sim in (in_current, still):
            sim.data.ctrl[:] = command
            sim.advance(16)
    a, b = in_current.data, still.data
    np.testing.assert_allclose(a.qpos[3:], b.qpos[3:], atol=1e-9)
    np.testing.assert_allclose(a.qpos[:3] - current * a.time, b.qpos[:3], atol=1e-9)
    np.testing.assert_allclose(a.qvel[:3] - current, b.qvel[:3], atol=1e-9)
    np.testing.assert_allclose(a.qvel[3:], b.qvel[3:], atol=1e-8)
    assert abs(a.qpos[0] - current[0] * a.time) > 0.01  # it swam: the test is not trivial


@pytest.mark.parametrize("backend", BACKENDS)
def test_each_vehicle_of_a_batch_has_its_own_current_and_water(backend):
    """Channel contract: rows of the parameter channel are per vehicle, so vehicle i of a
    batch follows a single vehicle with row i's water bit for bit (same backend)."""
    rows = np.array([
        SimParameters().row(),
        SimParameters(current=(0.05, 0.02, 0.0)).row(),
        SimParameters(density_ratio=1.02, drag_scale=1.2, added_mass_scale=0.9,
                      supply_voltage=0.9).row(),
    ])
    batch = BatchDuckSim(DuckConfig(), 3, backend=backend)
    batch.stepper.parameters[:] = rows
    singles = [DuckSim(DuckConfig(), backend=backend) for _ in range(3)]
    for single, row in zip(singles, rows, strict=True):
        single.stepper.parameters[0] = row
    ctrl = np.full((3, 2), 0.7)
    for _ in range(20):
        batch.advance(None, 16, ctrl)
        for single in singles:
            single.data.ctrl[:] = 0.7
            single.advance(16)
    for i, single in enumerate(singles):
        assert np.array_equal(batch.outputs.qpos[i], single.stepper.outputs.qpos[0])
    assert not np.array_equal(batch.outputs.qpos[0], batch.outputs.qpos[1])
    assert not np.array_equal(batch.outputs.qpos[0], batch.outputs.qpos[2])


def test_loads_scale_with_density_drag_and_added_mass_coefficients():
    """Laws of the coefficients: buoyancy ∝ ρ (Archimedes); Morison drag ∝ ρ C_D; added
    mass ∝ ρ C_a (the joint-space inertia added to M). Each scale alone, at a state with
    speeds, changes its own term by exactly its factor."""
    sim = DuckSim()
    rng = np.random.default_rng(3)
    sim.data.qpos[:] = sim.rest_qpos()
    sim.data.qvel[:] = rng.uniform(-0.3, 0.3, sim.model.nv)
    mujoco.mj_forward(sim.model, sim.data)
    bodies = sim._bodies
    xmat = sim.data.xmat[bodies].reshape(-1, 3, 3)
    assert np.allclose(hydro.buoyancy_wrenches(xmat, sim.tables, 1.025),
                       1.025 * hydro.buoyancy_wrenches(xmat, sim.tables))
    twists = np.random.default_rng(4).uniform(-0.3, 0.3, (sim.tables.num_bodies, 6))
    _, wrench, damping = hydro.drag_point_forces(twists, sim.tables, 1.0, 1.5, 1.0)
    _, plain_wrench, plain_damping = hydro.drag_point_forces(twists, sim.tables)
    # v1's fins: the normal force is drag plus circulation, so only the hull and shafts
    # (no plate points) scale exactly with C_D; with lift scaled as well, everything does
    _, both, _ = hydro.drag_point_forces(twists, sim.tables, 1.0, 1.5, 1.5)
    np.testing.assert_allclose(both, 1.5 * plain_wrench, rtol=1e-12, atol=1e-15)
    hull_row = int(np.searchsorted(sim.tables.body_ids, sim.index.hull_body))
    np.testing.assert_allclose(wrench[hull_row], 1.5 * plain_wrench[hull_row], rtol=1e-12)
    np.testing.assert_allclose(damping[hull_row], 1.5 * plain_damping[hull_row], rtol=1e-12)
    sim.data.qvel[:] = 0.0
    _, inertia = _loads(sim)
    _, scaled = _loads(sim, SimParameters(added_mass_scale=0.7).row())
    np.testing.assert_allclose(scaled, 0.7 * inertia, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_sagging_supply_scales_stall_torque_and_no_load_speed(backend):
    """Law of a DC motor: stall torque and no-load speed are ∝ supply voltage, the current
    limit is not. On the bollard rig, at full command: the servo's torque at rest is
    0.8 τ_s at 80 % voltage, and the applied command (info ``servo_command``) is 0.8."""
    config = DuckConfig(hull_fixed=True)
    sim = DuckSim(config, backend=backend)
    sim.stepper.parameters[0] = SimParameters(supply_voltage=0.8).row()
    sim.data.ctrl[:] = 1.0
    sim.advance(1)
    out = sim.stepper.outputs
    stall = config.mechanism.torque_limit
    np.testing.assert_allclose(out.command[0], 0.8)
    # the substep's torque is that of the shaft at rest, where it started: 0.8 τ_s
    np.testing.assert_allclose(out.actuator_force[0], 0.8 * stall, rtol=1e-12)
    # at 0.8 ω0 the servo gives nothing: that is its no-load speed at 80 % voltage
    qvel = np.zeros(sim.model.nv)
    qvel[sim.index.shaft_dof] = 0.8 * config.mechanism.no_load_speed
    sim.reset(sim.rest_qpos(), qvel)
    sim.data.ctrl[:] = 1.0
    sim.advance(1)
    np.testing.assert_allclose(out.actuator_force[0], 0.0, atol=1e-12)


def _drive(sim: DuckSim, substeps: int) -> None:
    """Reset ``sim`` and drive both shafts with the paper's torque sinusoid (t0 = 1 s)."""
    sim.reset()
    for i in range(substeps):
        sim.data.ctrl[:] = math.sin(2 * math.pi * i * sim.config.timestep)
        sim.step()


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("current", [0.0, 0.05])
def test_a_fin_mass_scale_is_a_vehicle_with_heavier_fins(backend, current):
    """Law: ``fin_mass_scale`` k on the shared model moves the vehicle exactly as a model
    whose fins have k times their mass and rotational inertia (the same shapes, so the same
    water forces): over 1 s of the paper's drive (torque sinusoid at t0 = 1 s), in still
    water and in a current (a rigid body's inertia sees the absolute motion, the water's
    forces the relative one), the two agree to 1e-8 (m, rad) in every coordinate and 1e-5
    in every speed (m/s, rad/s; the fins' hinge speeds reach a few rad/s), while the fins'
    mass changes them by more than a thousand times that. k = 1 leaves
    the vehicle bit for bit as it was."""
    config = DuckConfig()
    k = 1.5
    water = SimParameters(current=(current, 0.0, 0.0))
    scaled = DuckSim(config, backend=backend)
    scaled.stepper.parameters[0] = SimParameters(current=water.current, fin_mass_scale=k).row()
    heavier, nominal = DuckSim(config, backend=backend), DuckSim(config, backend=backend)
    fins = np.concatenate([heavier.index.fin_a_bodies, heavier.index.fin_b_bodies])
    heavier.model.body_mass[fins] *= k  # constants (invweight) not recomputed: as `scaled`
    heavier.model.body_inertia[fins] *= k
    for sim in (heavier, nominal):
        sim.stepper.parameters[0] = water.row()
    for sim in (scaled, heavier, nominal):
        _drive(sim, int(round(1.0 / config.timestep)))
    np.testing.assert_allclose(scaled.data.qpos, heavier.data.qpos, rtol=0, atol=1e-8)
    np.testing.assert_allclose(scaled.data.qvel, heavier.data.qvel, rtol=0, atol=1e-5)
    assert np.abs(nominal.data.qpos - heavier.data.qpos).max() > 1e-5
    assert np.abs(nominal.data.qvel - heavier.data.qvel).max() > 1e-2
    unchanged, reference = DuckSim(config, backend=backend), DuckSim(config, backend=backend)
    unchanged.stepper.parameters[0] = SimParameters(current=water.current,
                                                    fin_mass_scale=1.0).row()
    reference.stepper.parameters[0] = water.row()
    for sim in (unchanged, reference):
        _drive(sim, 50)
    assert np.array_equal(unchanged.data.qpos, reference.data.qpos)


def test_parameter_rows_are_validated_with_the_field_and_range():
    """Bad input: each channel field names itself and its allowed range."""
    with pytest.raises(ValueError, match=r"density_ratio=0.0 is outside the allowed range"):
        SimParameters(density_ratio=0.0)
    with pytest.raises(ValueError, match=r"supply_voltage=1.2 is outside"):
        SimParameters(supply_voltage=1.2)
    with pytest.raises(ValueError, match=r"fin_mass_scale=0.0 is outside the allowed range"):
        SimParameters(fin_mass_scale=0.0)
    with pytest.raises(ValueError, match=r"current must be 3 real numbers"):
        SimParameters(current=(0.1, 0.0))
    with pytest.raises(ValueError, match=r"current=.*each component must be finite"):
        DuckConfig(current=(math.nan, 0.0, 0.0))
    assert np.array_equal(default_rows(2, (0.1, 0.0, 0.0))[:, 0], [0.1, 0.1])
    assert SimParameters.from_row(SimParameters(drag_scale=1.3).row()) == \
        SimParameters(drag_scale=1.3)
