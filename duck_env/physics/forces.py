"""Fin thrust and hull drag from the hydro state: the NumPy reference of two kernel
records (``fin_force``, ``hull_drag``; the compiled kernel computes the same in C, see
:mod:`duck_env.simulation.stepping`). Never fed back into the physics; the functions
accept a leading batch axis. Reading them off a simulation:
:mod:`duck_env.simulation.readers`.
"""

from __future__ import annotations

import numpy as np

from duck_env.physics.hydro import HydroState, HydroTables
from duck_env.vehicle.model import ModelIndex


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
