"""Check a drive against what the vehicle can do: stops, parts and the servo's envelope.

:class:`LimitRecorder` is a substep callback (``env.unwrapped.substep_callbacks``) that
keeps, over every physics substep, the extremes a real vehicle bounds: fin angles against
the limit bar and the buffer block, shaft angles against their end stops, how deep any
fin point gets into the hull, the servo's output torque, speed and mechanical power.
:func:`run_limits` drives an env with a policy or a named harsh drive and returns them;
``tests/test_v1_vehicle.py`` and ``scripts/check_vehicle.py`` both call it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from agents.evaluation.rollouts import rollout
from duck_env.physics.records import stop_slots, stop_torques
from duck_env.simulation.sim import DuckSim
from duck_env.vehicle.clearance import max_fin_penetration

HARSH_DRIVES = ("bang_bang", "bang_bang_antiphase", "random")
SWITCH_PERIOD = 0.1  # s: the bang-bang drives flip sign this often
CONTACT_TORQUE = 1e-6  # N·m; below this a stop is not touched


@dataclass(frozen=True)
class Limits:
    """Extremes over every physics substep of a run (angles in degrees past the stop:
    > 0 means beyond it; penetration in mm: > 0 means inside the hull)."""

    fin_below_buffer_deg: float  # largest fin angle below the buffer block
    fin_past_bar_deg: float  # largest fin angle past the limit bar
    min_fin_angle_deg: float  # smallest fin angle (< 0: the pair's fins crossed)
    shaft_past_stop_deg: float  # largest |shaft angle| past the end stop
    fin_penetration_mm: float  # deepest fin point relative to the hull surface
    shaft_stop_share: float  # share of substeps with a shaft on its end stop
    max_shaft_stop_torque: float  # N·m, largest torque of a shaft's end stop
    max_shaft_speed: float  # rad/s
    max_torque: float  # N·m, largest |servo output torque|
    max_power: float  # W, largest servo mechanical power τ·ω at a substep
    peak_power_limit: float  # W, the torque-speed line's peak τ_s·ω0/4
    mean_power: float  # W, both servos, time mean of τ·ω
    distance: float  # m, hull x displacement of the run

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


class LimitRecorder:
    """Substep callback collecting the extremes of :class:`Limits` (see the module)."""

    def __init__(self) -> None:
        self.fin_min, self.fin_max, self.shaft = math.inf, -math.inf, 0.0
        self.penetration, self.speed, self.torque = -math.inf, 0.0, 0.0
        self.power, self.energy, self.time = -math.inf, 0.0, 0.0
        self.shaft_stop, self.shaft_contact, self.substeps = 0.0, 0, 0
        self._slots = None  # the model's stop slots, found on the first call

    def __call__(self, sim: DuckSim) -> None:
        data, ix = sim.data, sim.index
        fins = np.concatenate([data.qpos[ix.fin_a_qpos], data.qpos[ix.fin_b_qpos]])
        self.fin_min = min(self.fin_min, float(fins.min()))
        self.fin_max = max(self.fin_max, float(fins.max()))
        self.shaft = max(self.shaft, float(np.abs(data.qpos[ix.shaft_qpos]).max()))
        self.penetration = max(self.penetration, max_fin_penetration(sim))
        # the torque MuJoCo computed for this substep and the speed it computed it at
        torque = data.actuator_force[ix.actuators]
        power = torque * data.actuator_velocity[ix.actuators]
        self.torque = max(self.torque, float(np.abs(torque).max()))
        self.power = max(self.power, float(power.max()))
        self.speed = max(self.speed, float(np.abs(data.qvel[ix.shaft_dof]).max()))
        self.energy += float(power.sum()) * sim.model.opt.timestep
        self.time += sim.model.opt.timestep
        if self._slots is None:
            self._slots = stop_slots(sim.model, ix)
        shaft_stop = stop_torques(sim.model, ix, data, self._slots)[4:6]
        self.shaft_stop = max(self.shaft_stop, float(shaft_stop.max()))
        self.shaft_contact += int((shaft_stop > CONTACT_TORQUE).any())
        self.substeps += 1

    def limits(self, sim: DuckSim, distance: float) -> Limits:
        stops, mech = sim.config.stops, sim.config.mechanism
        return Limits(
            fin_below_buffer_deg=math.degrees(stops.buffer_angle - self.fin_min),
            fin_past_bar_deg=math.degrees(self.fin_max - stops.open_angle),
            min_fin_angle_deg=math.degrees(self.fin_min),
            shaft_past_stop_deg=math.degrees(self.shaft - mech.shaft_range),
            fin_penetration_mm=1e3 * self.penetration,
            shaft_stop_share=self.shaft_contact / max(self.substeps, 1),
            max_shaft_stop_torque=self.shaft_stop,
            max_shaft_speed=self.speed,
            max_torque=self.torque,
            max_power=self.power,
            peak_power_limit=mech.torque_limit * mech.no_load_speed / 4,
            mean_power=self.energy / max(self.time, 1e-12),
            distance=distance,
        )


class HarshDrive:
    """A named harsh drive with SB3's ``predict``: ``bang_bang`` (both feet ±1, flipping
    every 0.1 s), ``bang_bang_antiphase`` (the feet opposite) or ``random`` (uniform). Its
    ``state`` counts the episode's steps (the clock is steps × ``dt``); ``switch_period``
    (s) is the bang-bang drives' time between flips."""

    def __init__(self, name: str, dt: float, seed: int = 0,
                 switch_period: float = SWITCH_PERIOD):
        if name not in HARSH_DRIVES:
            raise ValueError(f"drive={name!r} is not one of {HARSH_DRIVES}")
        if not switch_period > 0:
            raise ValueError(f"switch_period must be > 0 s, got {switch_period!r}")
        self.name, self.dt, self.switch_period = name, float(dt), float(switch_period)
        self._rng = np.random.default_rng(seed)

    def predict(self, observation: np.ndarray, state: int | None = None,
                episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, int]:
        steps = 0 if state is None or (episode_start is not None and episode_start.any()) \
            else state
        if self.name == "random":
            return self._rng.uniform(-1.0, 1.0, 2), steps + 1
        sign = 1.0 if int(steps * self.dt / self.switch_period + 1e-9) % 2 == 0 else -1.0
        return np.array([sign, sign if self.name == "bang_bang" else -sign]), steps + 1


def run_limits(env: gym.Env, drive: str | Any, seed: int = 0) -> Limits:
    """One episode of ``drive`` on ``env`` (a DuckSwim-v1 env), its :class:`Limits`.

    ``drive`` is a harsh drive's name (:data:`HARSH_DRIVES`) or a policy with SB3's
    ``predict(obs, state, episode_start, deterministic)`` (a trained model, the baseline).
    Raises ``RuntimeError`` if the simulation diverged.
    """
    base = env.unwrapped
    policy = HarshDrive(drive, base.dt, seed) if isinstance(drive, str) else drive
    recorder = LimitRecorder()
    base.substep_callbacks.append(recorder)
    try:
        summary, _ = rollout(env, policy, seed=seed)
    finally:
        base.substep_callbacks.remove(recorder)
    if summary.diverged:
        raise RuntimeError(f"the run of {drive!r} diverged at t = {summary.duration:.3f} s")
    return recorder.limits(base.sim, summary.distance)
