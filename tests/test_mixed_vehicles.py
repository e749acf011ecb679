"""A native vector env of vehicles that each have their own MuJoCo model and tables
(``configs=``): coefficients, stop softness, servo constants and masses per sub-env.

Law checked: determinism across implementations. The batch steps each vehicle with its
own model, tables and travel limit, so sub-env i must equal a single env of
``config=configs[i]`` bit for bit, on both backends and on the kernel's threads; and what
one batch cannot share (another structure, step, water or rest pose) is refused by name.
"""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
from conftest import batched_equals_single_envs

import duck_env
from duck_env import DuckConfig
from duck_env.simulation.batch import BatchDuckSim


def _vehicles() -> list[DuckConfig]:
    """Three vehicles that differ where the parameter channel cannot reach: the servo's
    constants and rotor inertia, the stops' softness, the fin law and an unsteady option."""
    base = DuckConfig.v2()
    mechanism, stops = base.mechanism, base.stops
    return [
        base,
        dataclasses.replace(base, mechanism=dataclasses.replace(
            mechanism, torque_limit=0.9 * mechanism.torque_limit,
            no_load_speed=1.1 * mechanism.no_load_speed,
            servo_armature=2 * mechanism.servo_armature, fin_wagner_lag=True)),
        dataclasses.replace(base, stops=dataclasses.replace(
            stops, bar_timeconst=0.005, buffer_timeconst=0.005, shaft_timeconst=0.005),
            mechanism=dataclasses.replace(mechanism, fin_lift_slope=None,
                                          fin_stall_law="cap")),
    ]


@pytest.mark.parametrize("backend", ["c", "numpy"])
def test_each_sub_env_is_the_single_env_of_its_own_vehicle(backend):
    """Observations, rewards, flags and electrical power (its no-load speed is each
    servo's own) of three different vehicles in one batch equal three single envs bit for
    bit, through resets; and the vehicles do differ (their states part)."""
    batched_equals_single_envs(_vehicles(), seed=3, action_seed=2, backend=backend)
    venv = gym.make_vec(duck_env.ENV_ID, num_envs=3, vectorization_mode="vector_entry_point",
                        configs=_vehicles(), backend=backend)
    venv.reset(seed=0)
    for _ in range(25):
        obs, *_ = venv.step(np.full((3, 2), 0.7, np.float32))
    assert not np.array_equal(obs[0], obs[1]) and not np.array_equal(obs[0], obs[2])
    venv.close()


def test_equal_configs_compile_once_and_a_mixed_batch_keeps_its_first_vehicle_shared():
    """Equal configs share one compiled vehicle (the stepper holds each model once)."""
    a, b, c = _vehicles()
    batch = BatchDuckSim(num_sims=4, configs=[a, b, a, c])
    assert len(batch.stepper.vehicles) == 3
    assert batch.vehicles[0] is batch.vehicles[2] and batch.vehicle is batch.vehicles[0]
    assert batch.stepper.models[1] is batch.vehicles[1].model


@pytest.mark.parametrize(("change", "message"), [
    (lambda c: dataclasses.replace(c, timestep=0.000625), "config.timestep"),
    (lambda c: dataclasses.replace(c, rho=1025.0), "config.rho"),
    (lambda c: dataclasses.replace(c, stops=dataclasses.replace(c.stops, buffer_angle=0.2)),
     "rest pose"),
    (lambda c: dataclasses.replace(c, mechanism=dataclasses.replace(
        c.mechanism, fin_model="isolated_strips", fin_lift_slope=0.0, fin_stall_law="cap")),
     "laid out"),
])
def test_vehicles_that_cannot_share_a_batch_are_refused_by_name(change, message):
    base = DuckConfig.v2()
    with pytest.raises(ValueError, match=message):
        gym.make_vec(duck_env.ENV_ID, num_envs=2, vectorization_mode="vector_entry_point",
                     configs=[base, change(base)])


def test_configs_is_checked_as_config_is():
    """``configs`` needs num_envs vehicles, no ``config`` beside it, and each entry is
    checked as ``config`` is (a dict of fields is a vehicle too)."""
    def make(**kwargs):
        return gym.make_vec(duck_env.ENV_ID, vectorization_mode="vector_entry_point", **kwargs)

    with pytest.raises(ValueError, match="num_envs=3"):
        make(num_envs=3, configs=[DuckConfig()])
    with pytest.raises(ValueError, match="no config beside it"):
        make(num_envs=1, configs=[DuckConfig()], config=DuckConfig())
    with pytest.raises(ValueError, match="torque_limit"):
        make(num_envs=1, configs=[{"mechanism": {"torque_limit": -1.0}}])
    venv = make(num_envs=2, configs=[{"mechanism": {"torque_limit": 2.0}}, DuckConfig.v2()])
    assert venv.unwrapped.batch.vehicles[0].config.mechanism.torque_limit == 2.0
    venv.close()


def test_each_sub_envs_servo_reaches_the_drive_and_sb3s_adapter():
    """``get_attr("config")`` gives each sub-env's vehicle, through SB3's adapter too, so
    the paper's drive compensates each servo's own back-EMF; asked about fewer rows than
    it drives, it refuses rather than broadcast one servo's constants over the others."""
    from agents import SinusoidalPolicy
    from agents.training.native_vec_env import DuckSwimSB3VecEnv

    configs = _vehicles()
    sb3 = DuckSwimSB3VecEnv(3, duck_env.ENV_ID, configs=configs)
    assert [c.mechanism.torque_limit for c in sb3.get_attr("config")] == \
        [c.mechanism.torque_limit for c in configs]
    policy = SinusoidalPolicy(sb3, amplitude_deg=60, period_s=1.0)
    assert np.array_equal(np.ravel(policy.torque_limit),
                          [c.mechanism.torque_limit for c in configs])
    observations = sb3.reset()
    assert policy.predict(observations)[0].shape == (3, 2)
    with pytest.raises(ValueError, match="3 vehicles"):
        policy.predict(observations[0])
    sb3.close()
