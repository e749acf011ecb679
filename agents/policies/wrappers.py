"""Optional observation wrapper for training: a fixed clock (no learnable parameters).

DuckSwim-v0's observation has no time. A feedback policy can still oscillate (the shaft
angle and rate are observed, so torque = f(φ, φ̇) can close a limit cycle), which is what
the default PPO run learns. ``ClockObservation`` is the alternative if learning stalls:
it appends ``sin(2π t / T)`` and ``cos(2π t / T)`` of the simulated time, so the policy
can lock its stroke to an external metronome of period ``T`` (chosen by the user, not
learned). ``agents.load_policy`` rebuilds the same two features from its own clock, so a
model trained with the wrapper runs on the bare env.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium import spaces


def clock_features(time: np.ndarray, period_s: float) -> np.ndarray:
    """``[sin, cos](2π t / T)``, shape (..., 2)."""
    arg = 2.0 * math.pi * np.asarray(time, dtype=float)[..., None] / period_s
    return np.concatenate([np.sin(arg), np.cos(arg)], axis=-1)


class ClockObservation(gym.ObservationWrapper):
    """Append ``sin/cos(2π t / period_s)`` of the env's simulated time to the observation."""

    def __init__(self, env: gym.Env, period_s: float):
        super().__init__(env)
        if not (math.isfinite(period_s) and period_s > 0):
            raise ValueError(f"clock period_s must be finite and > 0, got {period_s!r}")
        self.period_s = float(period_s)
        base = env.observation_space
        self.observation_space = spaces.Box(
            np.concatenate([base.low, -np.ones(2)]),
            np.concatenate([base.high, np.ones(2)]),
            dtype=base.dtype,
        )

    def observation(self, observation: np.ndarray) -> np.ndarray:
        time = self.env.unwrapped.data.time
        return np.concatenate([observation, clock_features(time, self.period_s)]).astype(
            self.observation_space.dtype
        )
