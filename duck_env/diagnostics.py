"""Forces people want to look at, read off the last substep (never fed back into physics).

The array functions are the NumPy reference (the compiled kernel computes the same in C,
see :mod:`duck_env.stepping`) and accept a leading batch axis; the ``DuckSim`` wrappers
read the stepper's records of the last substep, for scripts and tests. The envs' ``info``
is :mod:`duck_env.envs.readout`'s.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from duck_env.hydro import HydroState, HydroTables
from duck_env.model import ModelIndex

if TYPE_CHECKING:
    from duck_env.sim import DuckSim


def _rows(tables: HydroTables, bodies: np.ndarray) -> np.ndarray:
    """Positions of MuJoCo ``bodies`` in the hydro tables."""
    return np.searchsorted(tables.body_ids, bodies)


def fin_thrust(
    tables: HydroTables, index: ModelIndex, xmat: np.ndarray, qacc: np.ndarray,
    state: HydroState,
) -> np.ndarray:
    """Hydrodynamic force (..., 2) (N) on each fin pair (left, right) along the hull axis.

    Morison drag plus the added-mass reaction of the substep that ``state`` and ``qacc``
    (..., nv) belong to; buoyancy excluded. ``xmat`` (..., nbody, 9) of MuJoCo data.
    """
    wrench = state.drag + state.added_mass(qacc, tables)
    lead = qacc.shape[:-1]
    hull_x = xmat[..., index.hull_body, :].reshape(lead + (3, 3))[..., :, 0]
    bodies = np.concatenate([index.fin_a_bodies, index.fin_b_bodies])  # aL, aR, bL, bR
    rot = xmat[..., bodies, :].reshape(lead + (4, 3, 3))
    force_world = (rot @ wrench[..., _rows(tables, bodies), 3:, None])[..., 0]
    thrust = (force_world @ hull_x[..., :, None])[..., 0]
    return thrust.reshape(lead + (2, 2)).sum(axis=-2)


def hull_axial_drag(tables: HydroTables, index: ModelIndex, state: HydroState) -> np.ndarray:
    """Morison drag (N) on the hull along its own axis; negative when resisting motion."""
    return state.drag[..., _rows(tables, np.array([index.hull_body]))[0], 3]


def fin_forces(sim: DuckSim) -> np.ndarray:
    """:func:`fin_thrust` of a ``DuckSim``'s last substep (zeros before the first)."""
    return sim.stepper.outputs.fin_force[0].copy()


def hull_drag(sim: DuckSim) -> float:
    """:func:`hull_axial_drag` of a ``DuckSim``'s last substep (0 before the first)."""
    return float(sim.stepper.outputs.hull_drag[0])


def stop_forces(sim: DuckSim) -> tuple[np.ndarray, np.ndarray]:
    """Constraint torques (N·m) of the limit bars and buffer blocks after the last substep,
    each (left, right); see :func:`duck_env.records.stop_torques`."""
    stop = sim.stepper.outputs.stop[0]
    return stop[0:2].copy(), stop[2:4].copy()
