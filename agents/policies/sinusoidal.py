"""The paper's drive as a policy: φ_ref(t) = S0 sin(2π t / t0) on both shafts."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from agents.policies.env_access import batch_and_clock, env_attribute, env_attributes


class SinusoidalPolicy:
    """Track the paper's shaft reference with a PD law on the observed shaft state.

    φ_ref(t) = S0 sin(2π t / t0 + phase_i): the left shaft has phase 0 and the right
    shaft ``phase_deg``. The torque is ``kp (φ_ref - φ) + kd (φ̇_ref - φ̇)`` (N·m), with the
    reference taken half a control step ahead to offset the zero-order hold. The action is
    the servo command u that gives that torque on the servo's torque-speed line
    τ = τ_s (u − φ̇/ω0) (back-EMF compensation, as a servo's own drive does; nothing to
    add for an ideal torque source, ω0 = ∞), clipped to the action space.

    It follows stable-baselines3's ``predict`` signature and keeps each episode's clock
    (s since reset) in ``state``, so ``evaluate_policy`` runs it like a trained model on
    a single or a vector env.

    Args:
        env: a DuckSwim env (v1 or v0), a Gymnasium vector env or an SB3 ``VecEnv`` of them.
        amplitude_deg: S0 (degrees, the paper's unit); paper: 60.
        period_s: t0 (s); the paper runs 2 and 1.
        phase_deg: phase of the right shaft relative to the left (degrees).
        kp: proportional gain (N·m/rad).
        kd: derivative gain (N·m·s/rad).
    """

    def __init__(
        self,
        env: Any,
        amplitude_deg: float = 60.0,
        period_s: float = 2.0,
        phase_deg: float = 0.0,
        kp: float = 4.0,
        kd: float = 0.2,
    ):
        _require("amplitude_deg", amplitude_deg, 0.0, 180.0)
        _require("period_s", period_s, 0.0, math.inf)
        _require("phase_deg", phase_deg, -360.0, 360.0, closed=True)
        _require("kp", kp, 0.0, math.inf, closed=True)
        _require("kd", kd, 0.0, math.inf, closed=True)
        self.amplitude = math.radians(amplitude_deg)
        self.period = float(period_s)
        self.phases = np.array([0.0, math.radians(phase_deg)])
        self.kp, self.kd = float(kp), float(kd)
        self.dt = float(env_attribute(env, "dt"))
        # each sub-env's servo (a vector env of vehicles of their own: one per row)
        mechanisms = [config.mechanism for config in env_attributes(env, "config")]
        torque = np.array([m.torque_limit for m in mechanisms], dtype=np.float64)
        speed = np.array([m.no_load_speed for m in mechanisms], dtype=np.float64)
        same = (torque == torque[0]).all() and (speed == speed[0]).all()
        self.torque_limit = float(torque[0]) if same else torque[:, None]
        self.no_load_speed = float(speed[0]) if same else speed[:, None]
        structure = env_attribute(env, "observation_structure")
        self._angle = structure["shaft_angle"]
        self._speed = structure["shaft_velocity"]

    def reference(self, time: np.ndarray, amplitude: np.ndarray | float | None = None,
                  ) -> tuple[np.ndarray, np.ndarray]:
        """Shaft angle (rad) and rate (rad/s) references, shape (..., 2), at ``time`` (s);
        ``amplitude`` (rad, broadcast against (..., 2)) replaces S0 if given."""
        omega = 2.0 * math.pi / self.period
        arg = omega * np.asarray(time, dtype=float)[..., None] + self.phases
        amplitude = self.amplitude if amplitude is None else amplitude
        return amplitude * np.sin(arg), amplitude * omega * np.cos(arg)

    def predict(
        self,
        observation: np.ndarray,
        state: np.ndarray | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Actions for one observation (obs_dim,) or a batch (n, obs_dim), and the new clocks."""
        obs, batched, clock = batch_and_clock(observation, state, episode_start)
        if isinstance(self.torque_limit, np.ndarray) and len(obs) != len(self.torque_limit):
            raise ValueError(f"this policy drives {len(self.torque_limit)} vehicles with "
                             f"servos of their own, one observation row each; got "
                             f"{len(obs)} rows")
        angle_ref, rate_ref = self.reference(clock + 0.5 * self.dt, self.amplitudes(obs))
        torque = self.kp * (angle_ref - obs[:, self._angle]) + self.kd * (
            rate_ref - obs[:, self._speed]
        )
        command = torque / self.torque_limit + obs[:, self._speed] / self.no_load_speed
        action = np.clip(command, -1.0, 1.0).astype(np.float32)
        return (action if batched else action[0]), clock + self.dt


    def amplitudes(self, observations: np.ndarray) -> np.ndarray | float:
        """Stroke amplitude (rad) of each foot for observations (n, obs_dim): S0 for
        both; a steering law overrides it."""
        return self.amplitude


def _require(name: str, value: float, low: float, high: float, closed: bool = False) -> None:
    ok = math.isfinite(value) and (low <= value <= high if closed else low < value < high or (
        high == math.inf and value > low))
    if not ok:
        bracket = "[]" if closed else "()"
        raise ValueError(
            f"{name}={value!r} is outside the allowed range {bracket[0]}{low}, {high}{bracket[1]}"
        )
