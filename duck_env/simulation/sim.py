"""One vehicle: its compiled model and data, stepped with Morison hydrodynamics.

The substeps themselves (kinematics -> water loads -> integration) run in
:mod:`duck_env.simulation.stepping`, compiled or in NumPy; the env, scripts and tests call this.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from duck_env.physics import hydro
from duck_env.physics.elements import build_hydro_tables
from duck_env.physics.hydro import HydroState
from duck_env.physics.records import DIVERGENCE_SPEED, state_sane, velocities_sane
from duck_env.physics.servo import TravelLimit
from duck_env.simulation.stepping import as_slice, make_stepper, reset_data
from duck_env.vehicle.config import DuckConfig
from duck_env.vehicle.model import build_model
from duck_env.vehicle.parameters import default_rows

__all__ = ["DIVERGENCE_SPEED", "DuckSim", "SimulationDiverged", "reset_data", "velocities_sane"]


class SimulationDiverged(RuntimeError):
    """The state became non-finite or absurdly fast; the simulation cannot continue."""


class DuckSim:
    """MuJoCo model and data of one vehicle, stepped with Morison hydrodynamics.

    Args:
        config: the vehicle; defaults to :class:`DuckConfig()`.
        hydrodynamics: ``False`` skips all water forces (plain ``mj_step``), for
            benchmarks and comparisons.
        spec_hook: optional edit of the ``MjSpec`` before compiling (see
            :func:`duck_env.vehicle.model.build_model`).
        backend: ``"auto"``, ``"c"`` or ``"numpy"`` (see :mod:`duck_env.physics.kernel`);
            default: the ``DUCK_ENV_BACKEND`` environment variable, else ``auto``.
    """

    def __init__(
        self,
        config: DuckConfig | None = None,
        *,
        hydrodynamics: bool = True,
        spec_hook: Callable[[mujoco.MjSpec], None] | None = None,
        backend: str | None = None,
    ):
        self.config = config if config is not None else DuckConfig()
        self.model, self.index = build_model(self.config, spec_hook)
        self.data = mujoco.MjData(self.model)
        self.tables = build_hydro_tables(self.config, self.model, self.index)
        self.hydrodynamics = hydrodynamics
        # Views instead of copies where the hydro bodies (and their roots) are contiguous.
        self._bodies = as_slice(self.tables.body_ids)
        self._roots = as_slice(self.tables.root_ids)
        if hydrodynamics:
            self._calibrate_constraint_weights()
        self.stepper = make_stepper(self.model, self.index, self.tables, [self.data],
                                    backend=backend, travel=TravelLimit.of(self.config.mechanism),
                                    parameters=default_rows(1, self.config.current))
        self.reset()

    @property
    def backend(self) -> str:
        """``"c"`` (compiled kernel) or ``"numpy"``: what steps this simulation."""
        return self.stepper.backend

    @property
    def last_hydro(self) -> HydroState | None:
        """Hydrodynamic state of the last substep (a copy); ``None`` before the first
        substep after a reset, after a divergence, or without hydrodynamics."""
        if not (self.stepper.fresh[0] and self.hydrodynamics):
            return None
        return self.stepper.outputs.hydro_state(0)

    def _jacobians(self) -> np.ndarray:
        """Body Jacobians (B, nv, 6) of the hydro bodies from the kinematics in ``data``."""
        data = self.data
        transforms = hydro.body_transforms(
            data.xpos[self._bodies], data.xmat[self._bodies].reshape(-1, 3, 3),
            data.subtree_com[self._roots],
        )
        return hydro.body_jacobians(transforms, data.cdof, self.tables.dof_mask)

    def full_inertia(self) -> np.ndarray:
        """Dense joint-space inertia (nv, nv) at the current state: rigid plus added mass."""
        model, data = self.model, self.data
        mujoco.mj_forward(model, data)
        rigid = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, rigid)
        added = hydro.added_mass_matrices(self.tables, data.qpos)
        return rigid + hydro.generalized_inertia(self._jacobians(), added)

    def _calibrate_constraint_weights(self) -> None:
        """Size the constraints' softness by the inertia the water gives them.

        MuJoCo scales each constraint's impedance by ``dof_invweight0`` /
        ``tendon_invweight0``, computed at compile time from the rigid inertia alone. The
        added mass makes a fin several times heavier, so the gears and stops would be that
        much softer than their ``solref``/``solimp`` say. Recompute them, as MuJoCo's
        ``mj_setConst`` does, from rigid plus added inertia at the rest pose (the fins at
        the buffer; open, their pairs' added mass is larger still, which the stiff
        ``solimp`` of the stops and gears makes matter little).
        """
        model, data = self.model, self.data
        data.qpos[:] = self.rest_qpos()
        data.qvel[:] = 0.0
        inverse = np.linalg.inv(self.full_inertia())
        inverse_diag = np.diag(inverse)
        weights = inverse_diag.copy()
        for joint in range(model.njnt):
            dof = model.jnt_dofadr[joint]
            if model.jnt_type[joint] == mujoco.mjtJoint.mjJNT_FREE:
                weights[dof:dof + 3] = inverse_diag[dof:dof + 3].mean()
                weights[dof + 3:dof + 6] = inverse_diag[dof + 3:dof + 6].mean()
        model.dof_invweight0[:] = weights
        for tendon in range(model.ntendon):
            jac = np.zeros(model.nv)
            start = model.tendon_adr[tendon]
            for wrap in range(start, start + model.tendon_num[tendon]):
                jac[model.jnt_dofadr[model.wrap_objid[wrap]]] += model.wrap_prm[wrap]
            model.tendon_invweight0[tendon] = jac @ inverse @ jac

    def reset(self, qpos: np.ndarray | None = None, qvel: np.ndarray | None = None) -> None:
        """Reset to the rest pose (fins at the buffer block) or to the given state."""
        self.stepper.reset(0, self.rest_qpos() if qpos is None else qpos, qvel)

    def rest_qpos(self) -> np.ndarray:
        """Generalized position at rest: hull at the origin, shafts vertical, fins folded."""
        qpos = self.model.qpos0.copy()
        angle = self.config.stops.buffer_angle
        if self.config.fin_mode == "locked_open":
            angle = self.config.stops.open_angle
        qpos[self.index.fin_a_qpos] = angle
        qpos[self.index.fin_b_qpos] = angle
        return qpos

    def step(self) -> None:
        """Advance one physics time step (``config.timestep`` s).

        Raises:
            SimulationDiverged: if the state is no longer finite and bounded.
        """
        self.advance(1)
        if self.stepper.outputs.status[0]:
            raise self._divergence()

    def advance(
        self, substeps: int, callbacks: Sequence[Callable[[DuckSim], None]] = ()
    ) -> tuple[int, np.ndarray, bool]:
        """Advance up to ``substeps`` physics steps in one call to the stepper, or one at a
        time with each of ``callbacks(sim)`` after every substep.

        Returns ``(completed, mean shaft power (2,) W over them, diverged)``; stops at a
        divergence instead of raising (a diverged simulation stays put until reset). Either
        way ``stepper.outputs`` then holds the call's totals (``completed``, ``power_sum``,
        ``command_torque_sum``).
        """
        out = self.stepper.outputs
        if callbacks:
            completed, power_sum, command_torque_sum = 0, np.zeros(2), np.zeros(2)
            for _ in range(substeps):
                self.stepper.advance(None, 1, hydrodynamics=self.hydrodynamics)
                if out.status[0]:
                    break
                completed += 1
                power_sum += out.power_sum[0]
                command_torque_sum += out.command_torque_sum[0]
                for callback in callbacks:
                    callback(self)
            out.completed[0], out.power_sum[0] = completed, power_sum
            out.command_torque_sum[0] = command_torque_sum
        else:
            self.stepper.advance(None, substeps, hydrodynamics=self.hydrodynamics)
            completed, power_sum = int(out.completed[0]), out.power_sum[0].copy()
        # a diverged simulation's last loads may not be finite: stepper.fresh drops them
        return completed, power_sum / max(completed, 1), bool(out.status[0])

    def _divergence(self) -> SimulationDiverged:
        # the stepper froze the simulation in the state the failing substep started from
        data = self.data
        return SimulationDiverged(
            f"simulation diverged in the substep from t = {data.time:.4f} s: it left the "
            f"state non-finite or a speed >= {DIVERGENCE_SPEED:g} (largest |qvel| before it: "
            f"{np.abs(data.qvel).max(initial=0.0):.3g}); reset to continue"
        )

    def state_is_sane(self) -> bool:
        """True while the state is finite, no generalized speed exceeds ``DIVERGENCE_SPEED``
        and no shaft or fin angle is past ±``MAX_ANGLE`` (a stop gave way)."""
        return state_sane(self.data.qpos, self.data.qvel, self.stepper.angle_qpos)
