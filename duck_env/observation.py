"""The DuckSwim observation vector, for one simulation or a batch (leading axes ``...``)."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from duck_env.model import ModelIndex
from duck_env.records import DIVERGENCE_SPEED

# Name -> (start, stop) in the observation without the hull position; with it, add 3.
LAYOUT = {
    "hull_quat": (0, 4), "hull_velocity": (4, 7), "hull_angular_velocity": (7, 10),
    "shaft_angle": (10, 12), "shaft_velocity": (12, 14), "fin_angle": (14, 16),
    "fin_velocity": (16, 18),
}
SIZE = 18


def observation_structure(include_position: bool) -> dict[str, slice]:
    """Slices of each named quantity in the observation (cf. Gymnasium v5 envs)."""
    offset = 3 if include_position else 0
    out = {name: slice(offset + a, offset + b) for name, (a, b) in LAYOUT.items()}
    if include_position:
        out = {"hull_position": slice(0, 3), **out}
    return out


def observation(
    index: ModelIndex, qpos: np.ndarray, qvel: np.ndarray, xpos: np.ndarray, xmat: np.ndarray,
    include_position: bool,
) -> np.ndarray:
    """Observation (..., 18 or 21) from ``qpos`` (..., nq), ``qvel`` (..., nv) and the
    bodies' ``xpos`` (..., nbody, 3) and ``xmat`` (..., nbody, 9) of MuJoCo data."""
    lead = qpos.shape[:-1]
    offset = 3 if include_position else 0
    # filled in place, part by part: a single env calls this every 20 ms, and one
    # concatenate of seven gathered parts costs more than the assignments
    obs = np.empty(lead + (SIZE + offset,))
    if include_position:
        obs[..., 0:3] = xpos[..., index.hull_body, :]
    if index.hull_free:
        rot = xmat[..., index.hull_body, :].reshape(lead + (3, 3))
        obs[..., offset:offset + 4] = qpos[..., 3:7]
        # free-joint linear velocity is in world axes, angular velocity in the body frame;
        # Rᵀv as a ufunc sum: a batched matmul would call BLAS, whose threads then spin
        # against the kernel's for the two cores
        obs[..., offset + 4:offset + 7] = (qvel[..., 0:3, None] * rot).sum(axis=-2)
        obs[..., offset + 7:offset + 10] = qvel[..., 3:6]
    else:
        obs[..., offset] = 1.0
        obs[..., offset + 1:offset + 10] = 0.0
    pick = index.selectors
    obs[..., offset + 10:offset + 12] = qpos[..., pick["shaft_qpos"]]
    obs[..., offset + 12:offset + 14] = qvel[..., pick["shaft_dof"]]
    obs[..., offset + 14:offset + 16] = qpos[..., pick["fin_a_qpos"]]
    obs[..., offset + 16:offset + 18] = qvel[..., pick["fin_a_dof"]]
    return obs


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
