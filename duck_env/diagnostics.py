"""Forces people want to look at, read off the last substep (never fed back into physics).

The array functions are the NumPy reference (the compiled kernel computes the same in C,
see :mod:`duck_env.stepping`) and accept a leading batch axis; the ``DuckSim`` wrappers
read the stepper's records of the last substep, for the single env, scripts and tests.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from duck_env.hydro import HydroState, HydroTables
from duck_env.model import ModelIndex

if TYPE_CHECKING:
    from duck_env.sim import DuckSim
    from duck_env.stepping import StepOutputs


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
    each (left, right); see :func:`duck_env.stepping.stop_torques`."""
    stop = sim.stepper.outputs.stop[0]
    return stop[0:2].copy(), stop[2:4].copy()


def recorded_diagnostics(
    outputs: StepOutputs, index: ModelIndex, rows: int | slice = slice(None), version: int = 1,
) -> dict[str, np.ndarray]:
    """The per-step ``info`` diagnostics of simulations ``rows`` (an int: one, unbatched),
    read off a stepper's records: shaft and fin angles (rad), shaft speed (rad/s), servo
    output torque (N·m) and the command its drive applied (after its travel limit), fin
    thrust and hull drag (N), stop torques (N·m): the fin pairs' (bar + buffer) and, in
    v1, the shafts' end stops.

    ``version`` 0 gives ``DuckSwim-v0``'s keys (``fin_force``, ``stop_force*``, no shaft
    torque or speed); 1 the v1 names (``fin_thrust``, ``stop_torque*``).
    """
    stop = outputs.stop[rows]
    bar, buffer = stop[..., 0:2].copy(), stop[..., 2:4].copy()
    qpos = outputs.qpos[rows]
    pick = index.selectors  # slices (views): each entry below is copied
    if version == 0:
        return {
            "shaft_angle": qpos[..., index.shaft_qpos],
            "fin_angle": qpos[..., index.fin_a_qpos],
            "fin_force": outputs.fin_force[rows].copy(),
            "hull_drag": np.array(outputs.hull_drag[rows]),
            "stop_force": bar + buffer,
            "stop_force_bar": bar,
            "stop_force_buffer": buffer,
        }
    return {
        "shaft_angle": qpos[..., pick["shaft_qpos"]].copy(),
        "shaft_speed": outputs.qvel[rows][..., pick["shaft_dof"]].copy(),
        "shaft_torque": outputs.actuator_force[rows][..., pick["actuators"]].copy(),
        "servo_command": outputs.command[rows].copy(),
        "fin_angle": qpos[..., pick["fin_a_qpos"]].copy(),
        "fin_thrust": outputs.fin_force[rows].copy(),
        "hull_drag": np.array(outputs.hull_drag[rows]),
        "stop_torque": bar + buffer,
        "stop_torque_bar": bar,
        "stop_torque_buffer": buffer,
        "shaft_stop_torque": stop[..., 4:6].copy(),
    }
