"""Forces people want to look at, read off the last substep (never fed back into physics)."""

from __future__ import annotations

import mujoco
import numpy as np

from duck_env.sim import DuckSim


def _rows(sim: DuckSim, bodies: np.ndarray) -> np.ndarray:
    """Positions of MuJoCo ``bodies`` in the hydro tables."""
    return np.searchsorted(sim.tables.body_ids, bodies)


def fin_forces(sim: DuckSim) -> np.ndarray:
    """Hydrodynamic force (N) on each fin pair (left, right) along the hull's forward axis.

    Morison drag plus added-mass reaction of the last substep; buoyancy excluded.
    """
    hydro_state, data, ix = sim.last_hydro, sim.data, sim.index
    if hydro_state is None:
        return np.zeros(2)
    wrench = hydro_state.drag + hydro_state.added_mass(data.qacc, sim.tables)
    hull_x = data.xmat[ix.hull_body].reshape(3, 3)[:, 0]
    bodies = np.concatenate([ix.fin_a_bodies, ix.fin_b_bodies])  # (a_left, a_right, b_l, b_r)
    rot = data.xmat[bodies].reshape(-1, 3, 3)
    force_world = (rot @ wrench[_rows(sim, bodies), 3:, None])[..., 0]
    return (force_world @ hull_x).reshape(2, 2).sum(axis=0)


def hull_drag(sim: DuckSim) -> float:
    """Morison drag (N) on the hull along its own axis; negative when resisting motion."""
    if sim.last_hydro is None:
        return 0.0
    return float(sim.last_hydro.drag[_rows(sim, np.array([sim.index.hull_body]))[0], 3])


def stop_forces(sim: DuckSim) -> tuple[np.ndarray, np.ndarray]:
    """Constraint torques (N·m) of the limit bars and buffer blocks, each (left, right).

    Each is the force of a limit on the tendon (θa + θb)/2, i.e. the torque about the
    pair's mean angle; half of it acts on each fin hinge.
    """
    data, ix = sim.data, sim.index
    n = data.nefc
    is_limit = data.efc_type[:n] == mujoco.mjtConstraint.mjCNSTR_LIMIT_TENDON
    # slot of each tendon: bar left, bar right, buffer left, buffer right
    slot = np.full(sim.model.ntendon, 4)
    slot[np.concatenate([ix.bar_tendons, ix.buffer_tendons])] = np.arange(4)
    totals = np.bincount(slot[data.efc_id[:n][is_limit]],
                         weights=np.abs(data.efc_force[:n][is_limit]), minlength=5)
    return totals[0:2], totals[2:4]


def step_diagnostics(sim: DuckSim) -> dict[str, np.ndarray | float]:
    """The per-step ``info`` entries of :class:`~duck_env.envs.duck_swim.DuckSwimEnv`."""
    data, ix = sim.data, sim.index
    bar, buffer = stop_forces(sim)
    return {
        "shaft_angle": data.qpos[ix.shaft_qpos].copy(),
        "fin_angle": data.qpos[ix.fin_a_qpos].copy(),
        "fin_force": fin_forces(sim),
        "hull_drag": hull_drag(sim),
        "stop_force": bar + buffer,
        "stop_force_bar": bar,
        "stop_force_buffer": buffer,
    }
