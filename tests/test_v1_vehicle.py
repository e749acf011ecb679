"""DuckSwim-v1 is a vehicle that could be built: the issue's requirements, each as a test.

* the servo is a real one's torque-speed line, clamped at ± stall torque (both backends);
* the stops and parts hold under the harshest drives: fins within [buffer − 3°, bar + 3°],
  shafts within ± (range + 3°), no fin point inside the hull, at every physics substep;
  the servo drive's soft travel limit brings the shafts to their stops at rest (no knocks);
* the fins open on the power stroke and fold on the recovery with the paper's drive (torque
  drive and prescribed rig, t0 = 1 s and 2 s), also with every fin added-mass coefficient
  scaled by 0.7 and 1.3;
* the paper's drive swims level (depth change < 5 % of the distance);
* reset noise is a few percent of the paper's drive's mean speed at most.
"""

from __future__ import annotations

import dataclasses
from functools import cache

import gymnasium as gym
import numpy as np
import pytest
from conftest import ENV_ID

from agents.evaluation.limits import LimitRecorder, Limits, run_limits
from agents.paper.experiment import run_metrics, run_prescribed, run_torque
from duck_env import DuckConfig, DuckSim
from duck_env.physics.servo import TravelLimit, travel_limited_command

TOLERANCE_DEG = 3.0  # how far past a stop the issue allows, at any substep


# --- the servo -----------------------------------------------------------------------

@pytest.mark.parametrize("backend", ["numpy", "c"])
def test_servo_follows_its_torque_speed_line_clamped_at_stall(backend):
    """DC motor behind a gear with a current-limited drive: τ = τ_s (u − ω/ω0), clamped to
    ±τ_s whatever the shaft does (a back-driven shaft would otherwise get up to 2τ_s)."""
    cfg = DuckConfig(hull_fixed=True)
    mech = cfg.mechanism
    sim = DuckSim(cfg, backend=backend)
    ix = sim.index
    for u in (-1.0, -0.4, 0.0, 0.7, 1.0):
        for omega in (-20.0, -mech.no_load_speed, -4.0, 0.0, 5.0, mech.no_load_speed, 20.0):
            qvel = np.zeros(sim.model.nv)
            qvel[ix.shaft_dof] = [omega, -omega]
            sim.reset(None, qvel)
            sim.data.ctrl[:] = [u, -u]
            sim.advance(1)
            expected = np.clip(mech.torque_limit * (u - omega / mech.no_load_speed),
                               -mech.torque_limit, mech.torque_limit)
            got = sim.stepper.outputs.actuator_force[0, ix.actuators]
            assert got == pytest.approx([expected, -expected], rel=1e-12, abs=1e-12), (u, omega)


def _without_travel_limit(cfg: DuckConfig) -> DuckConfig:
    return dataclasses.replace(cfg, mechanism=dataclasses.replace(
        cfg.mechanism, travel_limit_deceleration=None))


def test_shaft_end_stop_holds_the_stalled_servo():
    """Statics (v1 info): a servo pushing at u = 1 against its end stop, at rest, is held by
    the stop: info["shaft_stop_torque"] ≈ τ_s (within 5 %: the shaft's own weight and
    buoyancy moments), and the shaft rests within 0.5° of its range. (The drive's soft
    travel limit is off here: with it on, the drive stops pushing at the stop.)"""
    cfg = _without_travel_limit(DuckConfig(hull_fixed=True))
    env = gym.make(ENV_ID, config=cfg, reset_noise_scale=0.0)
    env.reset(seed=0)
    for _ in range(100):  # 2 s
        _, _, _, _, info = env.step(np.ones(2, np.float32))
    mech = DuckConfig().mechanism
    assert info["shaft_stop_torque"] == pytest.approx([mech.torque_limit] * 2, rel=0.05)
    assert np.degrees(np.abs(info["shaft_angle"]) - mech.shaft_range) == pytest.approx(
        [0.0, 0.0], abs=0.5)
    assert np.abs(info["shaft_speed"]).max() < 1e-3


# --- the drive's soft travel limit -------------------------------------------------------

def test_travel_limit_passes_commands_far_from_the_stops():
    """The soft travel limit only acts near the stops: for |φ| ≤ 60° (the paper's stroke)
    and |ω| ≤ ω0 every command passes bit for bit, and the paper's drive swims the same
    30 s with and without the limit, bit for bit."""
    mech = DuckConfig().mechanism
    limit = TravelLimit.of(mech)
    rng = np.random.default_rng(0)
    u = rng.uniform(-1, 1, (1000, 2))
    angle = rng.uniform(-np.radians(60), np.radians(60), (1000, 2))
    speed = rng.uniform(-mech.no_load_speed, mech.no_load_speed, (1000, 2))
    assert np.array_equal(travel_limited_command(u, angle, speed, limit), u)
    with_limit = run_torque(1.0, config=DuckConfig())
    without = run_torque(1.0, config=_without_travel_limit(DuckConfig()))
    assert np.array_equal(with_limit.x, without.x)


@pytest.mark.parametrize("backend", ["numpy", "c"])
def test_travel_limit_brings_the_shaft_to_rest_at_its_stop(backend):
    """Impact: a stop stops a shaft that reaches it at speed ω within its time constant,
    with a torque ∝ ω. Driven at full command from rest into its end stop (1 s, hull held),
    the shaft reaches ~10 rad/s; without the travel limit it knocks into the stop at > 5 τ_s,
    with it the drive brakes first (back-EMF and reverse torque) and the stop never carries
    more than τ_s, the shaft ending within 0.1° of its range and at rest."""
    peaks = {}
    for name, cfg in (("limit", DuckConfig(hull_fixed=True)),
                      ("none", _without_travel_limit(DuckConfig(hull_fixed=True)))):
        env = gym.make(ENV_ID, config=cfg, reset_noise_scale=0.0, backend=backend)
        env.reset(seed=0)
        recorder = LimitRecorder()
        env.unwrapped.substep_callbacks.append(recorder)
        for _ in range(50):
            _, _, _, _, info = env.step(np.ones(2, np.float32))
        peaks[name] = recorder.limits(env.unwrapped.sim, 0.0)
    tau_s = DuckConfig().mechanism.torque_limit
    assert peaks["none"].max_shaft_speed > 0.8 * DuckConfig().mechanism.no_load_speed
    assert peaks["none"].max_shaft_stop_torque > 5 * tau_s
    assert peaks["limit"].max_shaft_stop_torque < tau_s
    assert abs(peaks["limit"].shaft_past_stop_deg) < 0.1
    assert np.abs(info["shaft_speed"]).max() < 1e-3


# --- stops and parts under harsh drives --------------------------------------------------

@cache
def _harsh_run(drive: str) -> Limits:
    """30 s of a harsh ``drive`` on DuckSwim-v1; extremes over every physics substep."""
    return run_limits(gym.make(ENV_ID, reset_noise_scale=0.0), drive)


@pytest.mark.parametrize("policy", ["bang_bang", "bang_bang_antiphase", "random"])
def test_stops_and_parts_hold_under_harsh_drives(policy):
    """Rigid stops and solid parts: under ±1 bang-bang switching every 0.1 s (feet in and
    out of phase) and uniform random actions, 30 s each, at every physics substep the fins
    stay within [buffer − 3°, bar + 3°] (so the two fins of a pair never pass through
    each other), the shafts within ± (range + 3°), and no fin point enters the hull."""
    limits = _harsh_run(policy)
    assert limits.fin_below_buffer_deg <= TOLERANCE_DEG
    assert limits.fin_past_bar_deg <= TOLERANCE_DEG
    assert limits.min_fin_angle_deg > 0.0  # a pair's fins never cross
    assert limits.shaft_past_stop_deg <= TOLERANCE_DEG
    assert limits.fin_penetration_mm < 0.0
    # no knocks: the drive's travel limit brings a shaft to its stop at rest, so the stop
    # never carries more than the stall torque (without it: 14-21 N·m, 6-9 τ_s)
    assert limits.max_shaft_stop_torque < DuckConfig().mechanism.torque_limit


@pytest.mark.parametrize("policy", ["bang_bang", "random"])
def test_harsh_drives_stay_inside_the_servo_envelope(policy):
    """Servo envelope at every substep: |τ| ≤ τ_s, and the mechanical power τω never
    exceeds the torque-speed line's peak τ_s·ω0/4 (reached at ω0/2)."""
    cfg = DuckConfig()
    limits = _harsh_run(policy)
    assert limits.max_torque <= cfg.mechanism.torque_limit * (1 + 1e-12)
    assert limits.max_power <= limits.peak_power_limit * (1 + 1e-9)
    assert limits.max_torque > 0.99 * cfg.mechanism.torque_limit  # the drive does saturate


# --- folding with the paper's drive -------------------------------------------------------

def _scaled_added_mass(scale: float) -> DuckConfig:
    cfg = DuckConfig()
    mech = cfg.mechanism
    return dataclasses.replace(cfg, mechanism=dataclasses.replace(
        mech, fin_added_mass_coefficient=scale * mech.fin_added_mass_coefficient))


@cache
def _paper_run(drive: str, period: float, scale: float = 1.0):
    cfg = _scaled_added_mass(scale)
    trace = (run_prescribed if drive == "prescribed" else run_torque)(period, config=cfg)
    return run_metrics(trace, period, cfg)


@pytest.mark.parametrize("period", [1.0, 2.0])
@pytest.mark.parametrize("drive", ["torque", "prescribed"])
def test_fins_open_on_the_power_stroke_and_fold_on_the_recovery(drive, period):
    """The paper's mechanism (Fig. 4): with φ = 60° sin(2πt/t0), the fins are open (≥ 80°)
    for ≥ 50 % of the power strokes' time and folded (≤ 20°) for ≥ 80 % of the recoveries'
    (after the first cycle)."""
    m = _paper_run(drive, period)
    assert m.power_open_fraction >= 0.5
    assert m.recovery_folded_fraction >= 0.8


@pytest.mark.parametrize("scale", [0.7, 1.3])
@pytest.mark.parametrize("period", [1.0, 2.0])
@pytest.mark.parametrize("drive", ["torque", "prescribed"])
def test_folding_does_not_hang_on_the_added_mass_coefficient(drive, period, scale):
    """Robustness: with every fin added-mass coefficient ×0.7 or ×1.3 the fins are still
    open ≥ 40 % of the power strokes and folded ≥ 70 % of the recoveries."""
    m = _paper_run(drive, period, scale)
    assert m.power_open_fraction >= 0.4
    assert m.recovery_folded_fraction >= 0.7


@pytest.mark.parametrize("period", [1.0, 2.0])
@pytest.mark.parametrize("drive", ["torque", "prescribed"])
def test_papers_drive_swims_level_and_straight(drive, period):
    """Trim: a neutrally buoyant hull with its centre of buoyancy above its centre of mass
    and symmetric feet swims level: over 30 s the depth changes by < 5 % of the distance
    and the hull does not drift sideways (< 1 % of the distance)."""
    m = _paper_run(drive, period)
    assert m.distance > 1.0
    assert abs(m.depth_change) < 0.05 * m.distance
    assert m.lateral_drift < 0.01 * m.distance


def test_torque_drive_tracks_the_papers_motion():
    """The servo is fast enough for the paper's t0 = 1 s drive (peak 6.6 rad/s): the
    baseline tracks φ(t) within 5° RMS."""
    assert _paper_run("torque", 1.0).tracking_rms_deg < 5.0
    assert _paper_run("torque", 2.0).tracking_rms_deg < 5.0


# --- reset noise ----------------------------------------------------------------------------

def test_reset_noise_is_small_against_the_vehicles_speed():
    """Starting state: v1's reset noise gives initial speeds of at most a few percent (< 3 %)
    of the paper's slower drive's mean speed, so a noisy start does not coast the hull off
    course; the draws stay inside ± reset_noise_scale."""
    env = gym.make(ENV_ID)
    scale = env.unwrapped.reset_noise_scale
    speeds = []
    for seed in range(20):
        env.reset(seed=seed)
        qvel = env.unwrapped.data.qvel
        assert np.abs(qvel).max() <= scale
        speeds.append(np.linalg.norm(qvel[:3]))
    slowest_drive_speed = _paper_run("torque", 2.0).mean_speed
    assert max(speeds) < 0.03 * slowest_drive_speed
