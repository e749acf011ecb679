"""Forces people want to look at, read off a ``DuckSim``'s records of the last substep
(for scripts, the recorder and tests; the envs' ``info`` is :mod:`duck_env.envs.readout`'s).
What they read is computed by the stepper (NumPy reference: :mod:`duck_env.physics.forces`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from duck_env.simulation.sim import DuckSim


def fin_forces(sim: DuckSim) -> np.ndarray:
    """:func:`~duck_env.physics.forces.fin_thrust` of a ``DuckSim``'s last substep (zeros
    before the first)."""
    return sim.stepper.outputs.fin_force[0].copy()


def hull_drag(sim: DuckSim) -> float:
    """:func:`~duck_env.physics.forces.hull_axial_drag` of a ``DuckSim``'s last substep (0
    before the first)."""
    return float(sim.stepper.outputs.hull_drag[0])


def stop_forces(sim: DuckSim) -> tuple[np.ndarray, np.ndarray]:
    """Constraint torques (N·m) of the limit bars and buffer blocks after the last substep,
    each (left, right); see :func:`duck_env.physics.records.stop_torques`."""
    stop = sim.stepper.outputs.stop[0]
    return stop[0:2].copy(), stop[2:4].copy()
