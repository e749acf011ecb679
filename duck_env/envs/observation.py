"""The DuckSwim observation vector: its layout and bounds (the envs read it off their
records through :class:`duck_env.envs.readout.Readout`)."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from duck_env.physics.records import DIVERGENCE_SPEED

# Name -> (start, stop) in the observation without the hull position; with it, add 3.
LAYOUT = {
    "hull_quat": (0, 4), "hull_velocity": (4, 7), "hull_angular_velocity": (7, 10),
    "shaft_angle": (10, 12), "shaft_velocity": (12, 14), "fin_angle": (14, 16),
    "fin_velocity": (16, 18),
}
SIZE = 18
# Name -> what it is, with its unit (as the env docstrings' observation tables say)
UNITS = {
    "hull_position": "hull position, world frame (m)",
    "hull_quat": "hull orientation quaternion (w, x, y, z), world frame (-)",
    "hull_velocity": "hull linear velocity in the hull frame: forward, left, up (m/s)",
    "hull_angular_velocity": "hull angular velocity in the hull frame (rad/s)",
    "shaft_angle": "shaft angle φ, left and right; + = foot aft (rad)",
    "shaft_velocity": "shaft rate, left and right (rad/s)",
    "fin_angle": "fin opening angle θ, left and right; 0 = folded flat, π/2 = open (rad)",
    "fin_velocity": "fin opening rate, left and right (rad/s)",
}


def observation_structure(include_position: bool) -> dict[str, slice]:
    """Slices of each named quantity in the observation (cf. Gymnasium v5 envs)."""
    offset = 3 if include_position else 0
    out = {name: slice(offset + a, offset + b) for name, (a, b) in LAYOUT.items()}
    if include_position:
        out = {"hull_position": slice(0, 3), **out}
    return out


def observation_space(include_position: bool, episode_seconds: float) -> spaces.Box:
    """The observation ``Box`` with finite bounds.

    The divergence check ends an episode before any |qvel| reaches ``DIVERGENCE_SPEED``,
    and a free-joint linear velocity in the hull frame is at most √3 times that.
    """
    speed = DIVERGENCE_SPEED
    high = np.concatenate([
        np.ones(4), np.full(3, 2 * speed), np.full(3, speed), np.full(2, np.pi),
        np.full(2, speed), np.full(2, np.pi), np.full(2, speed),
    ])
    if include_position:
        reach = 1.0 + 2 * speed * episode_seconds
        high = np.concatenate([np.full(3, reach), high])
    return spaces.Box(-high, high, dtype=np.float64)
