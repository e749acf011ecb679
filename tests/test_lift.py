"""v0's opt-in circulatory fin lift (isolated strips, ``fin_lift_slope`` at mid-chord).

The v1 plate model has its own laws in ``tests/test_plate.py``.
"""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest
from conftest import ENV_ID_V0

from agents import SinusoidalPolicy
from agents.evaluation.rollouts import rollout
from duck_env import DuckConfig, DuckSim
from duck_env.physics import hydro

SLOPE = 3.5  # 2π / (1 + 2/A) for the default 10 × 4 cm fin
V0 = DuckConfig.v0()


def _v0_with_lift(slope: float) -> DuckConfig:
    return dataclasses.replace(V0, mechanism=dataclasses.replace(V0.mechanism,
                                                                 fin_lift_slope=slope))


@pytest.mark.parametrize("alpha_deg", [5.0, 30.0, 60.0])
def test_fin_normal_force_is_drag_plus_thin_airfoil_lift(alpha_deg):
    """Quasi-steady plate law: a fin translating at U and incidence α feels the normal
    force -(½ρ a c s cos α sin α + ½ρ C_D c s sin²α) U² (lift ∝ sin 2α, drag cross-flow)."""
    cfg = _v0_with_lift(SLOPE)
    sim = DuckSim(cfg)
    tables, mech = sim.tables, cfg.mechanism
    fin = int(np.searchsorted(tables.body_ids, sim.index.fin_a_bodies[0]))
    speed, alpha = 0.7, math.radians(alpha_deg)
    twists = np.zeros((tables.num_bodies, 6))
    twists[fin, 3:5] = speed * math.cos(alpha), speed * math.sin(alpha)
    _, wrenches, _ = hydro.drag_point_forces(twists, tables)
    area = mech.fin_chord * mech.fin_span
    expected = -0.5 * cfg.rho * area * speed**2 * (
        SLOPE * math.cos(alpha) * math.sin(alpha) + mech.fin_drag_coefficient * math.sin(alpha)**2
    )
    assert wrenches[fin, 4] == pytest.approx(expected, rel=1e-12)
    assert wrenches[fin, 3] == pytest.approx(0.0, abs=1e-15)


def _folded_share_of_recovery(slope: float) -> float:
    env = gym.make(ENV_ID_V0, config=_v0_with_lift(slope), episode_seconds=8.0,
                   reset_noise_scale=0.0)
    _, trace = rollout(env, SinusoidalPolicy(env, period_s=1.0), seed=0, record=True)
    time, shaft = trace["time"], trace["shaft_angle"][:, 0]
    recovery = (time > 2.0) & (np.gradient(shaft, time) < 0)
    return float(np.mean(np.degrees(trace["fin_angle"][recovery, 0]) < 20.0))


def test_lift_keeps_trailing_fins_folded_on_recovery():
    """Thin-airfoil stability of a plate hinged at its leading edge: with circulatory
    lift the fins stay folded through most of the recovery stroke (paper, Fig. 4b);
    pure Morison (Munk couple, no lift) lets them swing open. Measured 0.92 vs 0.20."""
    with_lift, without = _folded_share_of_recovery(SLOPE), _folded_share_of_recovery(0.0)
    assert with_lift > 0.7
    assert without < 0.4
