"""Record a run at every physics substep, so the stops' impact spikes are resolved.

A :class:`SubstepRecorder` is a callable ``recorder(sim)``: pass it to
``DuckSwimEnv.substep_callbacks`` or call it after each ``DuckSim.step()``. Forces come
from :mod:`duck_env.simulation.readers` (the records the stepper computes them into).

Timing: after ``DuckSim.step()`` the state (``qpos``, ``qvel``) is at the end of the
substep, while forces and accelerations are those that acted during it; both are
stored against the end time ``data.time``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np

from duck_env.simulation.readers import fin_forces, hull_drag, stop_forces
from duck_env.simulation.sim import DuckSim


@dataclass(frozen=True)
class Trace:
    """Per-substep time series of one run; ``(n, 2)`` arrays are (left, right)."""

    time: np.ndarray  # (n,) s, end of each substep
    x: np.ndarray  # (n,) m, hull position along world x (forward)
    y: np.ndarray  # (n,) m, hull position along world y (left)
    z: np.ndarray  # (n,) m, hull position along world z (up)
    x_velocity: np.ndarray  # (n,) m/s, hull velocity along world x
    x_acceleration: np.ndarray  # (n,) m/s², hull acceleration along world x in the substep
    shaft_angle: np.ndarray  # (n, 2) rad, φ (+ = foot aft)
    shaft_velocity: np.ndarray  # (n, 2) rad/s
    shaft_reference: np.ndarray  # (n, 2) rad, the commanded φ(t) (NaN if none)
    fin_angle: np.ndarray  # (n, 2) rad, opening angle θ (0 folded flat, π/2 open)
    fin_force: np.ndarray  # (n, 2) N, hydrodynamic force on each fin pair along hull x
    hull_drag: np.ndarray  # (n,) N, hull drag along its axis (< 0 resists forward motion)
    hull_inertia: np.ndarray  # (n,) N, hull added-mass reaction along its axis
    bar_torque: np.ndarray  # (n, 2) N·m, limit-bar constraint torque
    buffer_torque: np.ndarray  # (n, 2) N·m, buffer-block constraint torque
    drive_torque: np.ndarray  # (n, 2) N·m, torque the drive put on each shaft
    power: np.ndarray  # (n, 2) W, shaft mechanical power drive_torque · φ̇

    @property
    def timestep(self) -> float:
        """Substep length (s)."""
        return float(self.time[1] - self.time[0]) if len(self.time) > 1 else float("nan")

    @property
    def stop_torque(self) -> np.ndarray:
        """Limit bar plus buffer block torque (N·m), (n, 2)."""
        return self.bar_torque + self.buffer_torque

    @property
    def hull_morison(self) -> np.ndarray:
        """Hull's whole Morison force along its axis (N), drag plus inertia (paper eq. 5)."""
        return self.hull_drag + self.hull_inertia

    def as_dict(self) -> dict[str, np.ndarray]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def actuator_torque(sim: DuckSim) -> np.ndarray:
    """Servo torque (N·m) on each shaft: the env's torque interface."""
    return sim.data.actuator_force[sim.index.actuators].copy()


def hull_added_mass_force(sim: DuckSim) -> float:
    """Added-mass reaction (N) on the hull along its own axis in the last substep.

    Morison's inertia term −C_a ρ V a (paper eq. 5) of the hull; with
    :func:`~duck_env.simulation.readers.hull_drag` it makes the hull's whole Morison force.
    """
    hydro_state = sim.last_hydro
    if hydro_state is None:
        return 0.0
    wrench = hydro_state.added_mass(sim.data.qacc, sim.tables)
    row = int(np.searchsorted(sim.tables.body_ids, sim.index.hull_body))  # hydro-table row
    return float(wrench[row, 3])


def _free_joint_address(sim: DuckSim) -> tuple[int, int]:
    """(qpos, dof) address of the hull's free joint."""
    joint = sim.model.body_jntadr[sim.index.hull_body]
    return int(sim.model.jnt_qposadr[joint]), int(sim.model.jnt_dofadr[joint])


class SubstepRecorder:
    """Collects one :class:`Trace` sample each time it is called with the sim.

    Args:
        drive_torque: returns the shaft torques (N·m) of the last substep; the
            actuators' by default, :meth:`PrescribedShaftDrive.drive_torque` on the rig.
        reference: φ_ref(t) (rad, shape (2,)) to store beside the measured angle.
    """

    def __init__(
        self,
        drive_torque: Callable[[DuckSim], np.ndarray] = actuator_torque,
        reference: Callable[[float], np.ndarray] | None = None,
    ):
        self._drive_torque = drive_torque
        self._reference = reference
        self._rows: dict[str, list] = {f.name: [] for f in fields(Trace)}

    def __len__(self) -> int:
        return len(self._rows["time"])

    def __call__(self, sim: DuckSim) -> None:
        data, ix = sim.data, sim.index
        rows = self._rows
        t = float(data.time)
        rows["time"].append(t)
        # The free joint's linear qpos/qvel/qacc are world-frame, at the hull origin (= its
        # centre of mass), so the position needs no kinematics.
        if ix.hull_free:
            qpos_adr, dof_adr = _free_joint_address(sim)
            rows["x"].append(data.qpos[qpos_adr])
            rows["y"].append(data.qpos[qpos_adr + 1])
            rows["z"].append(data.qpos[qpos_adr + 2])
            rows["x_velocity"].append(data.qvel[dof_adr])
            rows["x_acceleration"].append(data.qacc[dof_adr])
        else:
            rows["x"].append(data.xpos[ix.hull_body, 0])
            rows["y"].append(data.xpos[ix.hull_body, 1])
            rows["z"].append(data.xpos[ix.hull_body, 2])
            rows["x_velocity"].append(0.0)
            rows["x_acceleration"].append(0.0)
        shaft_velocity = data.qvel[ix.shaft_dof].copy()
        rows["shaft_angle"].append(data.qpos[ix.shaft_qpos].copy())
        rows["shaft_velocity"].append(shaft_velocity)
        rows["shaft_reference"].append(
            np.full(2, np.nan) if self._reference is None else self._reference(t)
        )
        rows["fin_angle"].append(data.qpos[ix.fin_a_qpos].copy())
        rows["fin_force"].append(fin_forces(sim))
        rows["hull_drag"].append(hull_drag(sim))
        rows["hull_inertia"].append(hull_added_mass_force(sim))
        bar, buffer = stop_forces(sim)
        rows["bar_torque"].append(bar)
        rows["buffer_torque"].append(buffer)
        torque = np.asarray(self._drive_torque(sim), dtype=float)
        rows["drive_torque"].append(torque)
        rows["power"].append(torque * shaft_velocity)

    def trace(self) -> Trace:
        """The samples so far as arrays."""
        return Trace(**{name: np.array(values, dtype=float) for name, values in self._rows.items()})
