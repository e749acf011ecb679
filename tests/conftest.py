"""Shared fixtures and helpers of the duck_env test suite.

The helpers compute kinematics with MuJoCo's own ``mj_jac`` rather than with the
package's internals, so the physics tests check the library against an independent path.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering; before anything imports mujoco

import math  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from agents import SinusoidalPolicy  # noqa: E402
from duck_env import DuckConfig, DuckSim, HullConfig, MechanismConfig  # noqa: E402
from duck_env.physics import hydro  # noqa: E402

ENV_ID = "duck_env:duck_env/DuckSwim-v1"
ENV_ID_V0 = "duck_env:duck_env/DuckSwim-v0"
TINY = 1e-9  # a coefficient small enough to switch a force off while keeping the config valid


def negligible_mechanism_config(**overrides) -> DuckConfig:
    """A free hull in zero gravity whose shafts and fins are (nearly) massless and inert,
    so the vehicle behaves as the bare hull: the analytic single-body laws apply."""
    mech = MechanismConfig(
        shaft_mass=1e-4, shaft_diameter=1e-3, fin_added_mass_coefficient=TINY,
        fin_drag_coefficient=TINY, shaft_drag_coefficient=TINY,
    )
    kwargs = {"fin_mass": 1e-5, "gravity": 0.0, "mechanism": mech}
    kwargs.update(overrides)
    return DuckConfig(**kwargs)


def drag_free_config(**overrides) -> DuckConfig:
    """Zero gravity (so no buoyancy either) and every drag coefficient ~0: only inertia
    and added mass remain, an ideal-fluid (potential-flow-like) vehicle. Its fins are
    isolated strips without circulation: the plate model's quarter-chord circulation
    stands for the Kutta condition of a real, viscous flow, which potential flow lacks;
    its servo is an ideal torque source (a real one's back-EMF damps the shafts)."""
    hull = HullConfig(drag_coefficient_axial=TINY, drag_coefficient_cross=TINY)
    mech = MechanismConfig(fin_drag_coefficient=TINY, shaft_drag_coefficient=TINY,
                           fin_model="isolated_strips", fin_lift_slope=0.0,
                           no_load_speed=math.inf)
    kwargs = {"gravity": 0.0, "hull": hull, "mechanism": mech}
    kwargs.update(overrides)
    return DuckConfig(**kwargs)


def open_pair_factor(cfg: DuckConfig) -> float:
    """Factor on each fin's isolated added mass with the pair open (plate model; 1 for
    v0's isolated strips)."""
    mech = cfg.mechanism
    return mech.fin_pair_added_mass_open if mech.fin_model == "plate" else 1.0


def hull_axial_added_mass(cfg: DuckConfig) -> float:
    return cfg.hull.added_mass_coefficient_axial * cfg.rho * cfg.hull.volume


def body_jacobians(sim: DuckSim) -> np.ndarray:
    """Body-frame Jacobians (B, nv, 6) of the hydro bodies, ``[ω, v_origin]`` in body axes,
    from ``mujoco.mj_jac`` (needs kinematics of the current state, e.g. ``mj_forward``)."""
    model, data, tables = sim.model, sim.data, sim.tables
    out = np.zeros((len(tables.body_ids), model.nv, 6))
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    for i, body in enumerate(tables.body_ids):
        mujoco.mj_jac(model, data, jacp, jacr, data.xpos[body], int(body))
        rot = data.xmat[body].reshape(3, 3)
        out[i, :, :3] = (rot.T @ jacr).T
        out[i, :, 3:] = (rot.T @ jacp).T
    return out


def full_inertia(sim: DuckSim, *, added_mass: bool) -> np.ndarray:
    """Dense joint-space inertia at the current state: rigid (``mj_fullM`` after
    ``mj_forward``) plus, if asked, the generalized added mass ``Σ Yᵀ S Y``."""
    model, data = sim.model, sim.data
    mujoco.mj_forward(model, data)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    if added_mass:  # the fin pairs' factor f(θ) at this configuration (plate model)
        added = hydro.added_mass_matrices(sim.tables, data.qpos)
        mass += hydro.generalized_inertia(body_jacobians(sim), added)
    return mass


def quat_yaw(quat: np.ndarray) -> float:
    """Yaw (rad) of a (w, x, y, z) quaternion."""
    w, x, y, z = quat
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


@dataclass
class Rollout:
    """Per-control-step record of an env run with the sinusoidal baseline."""

    env: gym.Env
    policy: SinusoidalPolicy
    obs: list = field(default_factory=list)  # observation after each step
    infos: list = field(default_factory=list)
    rewards: list = field(default_factory=list)
    ref_angle: list = field(default_factory=list)  # shaft reference at the obs' time
    terminated: bool = False
    truncated: bool = False

    def info_array(self, key: str) -> np.ndarray:
        return np.array([info[key] for info in self.infos])

    def obs_array(self, name: str) -> np.ndarray:
        return np.array(self.obs)[:, self.env.unwrapped.observation_structure[name]]


def run_baseline(
    period_s: float, seconds: float, *, seed: int = 0, amplitude_deg: float = 60.0,
    **env_kwargs,
) -> Rollout:
    """Run the paper's sinusoidal drive for ``seconds`` (the episode length) and record it."""
    env_kwargs.setdefault("reset_noise_scale", 0.0)
    env = gym.make(ENV_ID, episode_seconds=seconds, **env_kwargs)
    policy = SinusoidalPolicy(env.unwrapped, amplitude_deg=amplitude_deg, period_s=period_s)
    out = Rollout(env=env, policy=policy)
    obs, _ = env.reset(seed=seed)
    state = None
    while True:
        action, state = policy.predict(obs, state)
        obs, reward, terminated, truncated, info = env.step(action)
        out.obs.append(obs.copy())
        out.infos.append(info)
        out.rewards.append(reward)
        # ``state`` is now the clock at the end of the step, i.e. the time of ``obs``.
        out.ref_angle.append(policy.reference(state[0])[0])
        if terminated or truncated:
            out.terminated, out.truncated = bool(terminated), bool(truncated)
            break
    env.close()
    return out


@pytest.fixture
def make_env():
    """Factory of ``DuckSwim-v0`` envs (via ``gymnasium.make``), all closed afterwards."""
    envs = []

    def factory(**kwargs):
        env = gym.make(ENV_ID, **kwargs)
        envs.append(env)
        return env

    yield factory
    for env in envs:
        env.close()


def coasting_energies(mechanism_changes: dict, seed: int, substeps: int = 800) -> np.ndarray:
    """Kinetic energies ½q̇ᵀ(M + M_a)q̇ (J) of the default vehicle with ``mechanism_changes``,
    its servos unpowered (an ideal source at zero command: they neither brake nor drive)
    and no gravity, coasting from random velocities (uniform ±1, ``seed``) for ``substeps``
    substeps: the record of a passivity test."""
    import dataclasses

    base = DuckConfig()
    mech = dataclasses.replace(base.mechanism, no_load_speed=math.inf, **mechanism_changes)
    sim = DuckSim(dataclasses.replace(base, mechanism=mech, gravity=0.0))
    sim.reset(sim.rest_qpos(), np.random.default_rng(seed).uniform(-1.0, 1.0, sim.model.nv))
    energies = []
    for _ in range(substeps):
        energies.append(0.5 * sim.data.qvel @ sim.full_inertia() @ sim.data.qvel)
        sim.step()
    return np.array(energies)


def ideal_fluid_vehicle(base: DuckConfig | None = None,
                        timestep: float | None = None) -> DuckConfig:
    """``base`` (default: the v1 vehicle) in an ideal fluid: no drag, no circulation (lift
    slope 0, so the plate model keeps the potential-flow Munk couple), no gravity (so no
    potential energy); its servo, joint friction, stops and gear as they are."""
    import dataclasses

    base = base or DuckConfig()
    hull = dataclasses.replace(base.hull, drag_coefficient_axial=TINY,
                               drag_coefficient_cross=TINY)
    mech = dataclasses.replace(base.mechanism, fin_drag_coefficient=TINY,
                               shaft_drag_coefficient=TINY, fin_lift_slope=0.0)
    return dataclasses.replace(base, hull=hull, mechanism=mech, gravity=0.0,
                               timestep=timestep or base.timestep)


def damper_work(sim: DuckSim, before: np.ndarray) -> tuple[float, float]:
    """The work (J) of the substep ``sim`` just took from the velocity ``before``, at its
    midpoint velocity: of the servos, and of the joints' viscous friction and every
    constraint (stops, gear)."""
    model, data, ix = sim.model, sim.data, sim.index
    h, v = model.opt.timestep, 0.5 * (before + data.qvel)
    servo = h * float(data.actuator_force @ v[ix.shaft_dof])
    passive = -h * float(model.dof_damping @ v**2)
    if data.nefc:
        jacobian = data.efc_J[:data.nefc * model.nv].reshape(data.nefc, model.nv)
        passive += h * float(data.efc_force[:data.nefc] @ (jacobian @ v))
    return servo, passive


def both_backends(config: DuckConfig, controls, substeps: int,
                  qvel: np.ndarray | None = None) -> tuple:
    """The kernel's and the NumPy reference's records (c, numpy) after ``substeps`` single
    substeps of ``config`` from the rest pose (at ``qvel``, default still), with the servo
    command ``controls(k)`` (1, 2) at substep k."""
    sims = [DuckSim(config, backend=b) for b in ("c", "numpy")]
    for sim in sims:
        sim.reset(sim.rest_qpos(), qvel)
    for k in range(substeps):
        ctrl = controls(k)
        for sim in sims:
            sim.stepper.advance(np.array([0]), 1, ctrl=ctrl)
    return tuple(sim.stepper.outputs for sim in sims)


def random_controls(seed: int):
    """``controls`` for :func:`both_backends`: uniform commands in [-1, 1], seeded."""
    rng = np.random.default_rng(seed)
    return lambda k: rng.uniform(-1, 1, (1, 2))


def batched_equals_single_envs(config: DuckConfig | Sequence[DuckConfig], seed: int,
                               action_seed: int, steps: int = 50,
                               episode_seconds: float = 0.4,
                               backend: str | None = None) -> np.ndarray:
    """Assert that three ``config`` vehicles (or one vehicle per sub-env, ``config`` a
    sequence of three: the vector env's ``configs``) in the native vector env equal three
    single envs (Gymnasium's SyncVectorEnv) bit for bit over ``steps`` random actions,
    through their resets (``episode_seconds`` episodes): observations, rewards, flags and
    the servos' electrical power; returns the batch's final wake records."""
    import duck_env

    configs = [config] * 3 if isinstance(config, DuckConfig) else list(config)
    common = {"episode_seconds": episode_seconds, "backend": backend}
    vehicles = {"config": config} if isinstance(config, DuckConfig) else {"configs": configs}
    native = gym.make_vec(duck_env.ENV_ID, num_envs=3,
                          vectorization_mode="vector_entry_point",
                          autoreset_mode=gym.vector.AutoresetMode.SAME_STEP,
                          **common, **vehicles)
    sync = gym.vector.SyncVectorEnv(
        [lambda c=c: gym.make(duck_env.ENV_ID, config=c, **common) for c in configs],
        autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    try:
        assert np.array_equal(native.reset(seed=seed)[0], sync.reset(seed=seed)[0])
        rng = np.random.default_rng(action_seed)
        for _ in range(steps):
            actions = rng.uniform(-1, 1, (3, 2)).astype(np.float32)
            batched, single = native.step(actions), sync.step(actions)
            for a, b in zip(batched[:4], single[:4], strict=True):
                assert np.array_equal(a, b)
            assert np.array_equal(batched[4]["electrical_power"],
                                  single[4]["electrical_power"])
        return native.unwrapped.batch.stepper.outputs.wake.copy()
    finally:
        native.close()
        sync.close()
