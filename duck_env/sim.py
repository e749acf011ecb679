"""One physics substep of the vehicle: kinematics -> hydrodynamics -> integration.

This is the only code that steps the simulation; the env, scripts and tests call it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from duck_env import hydro
from duck_env.config import DuckConfig
from duck_env.elements import build_hydro_tables
from duck_env.model import build_model

# A generalized velocity this large (m/s or rad/s) means the integration has blown up.
DIVERGENCE_SPEED = 1e3


def hydrodynamic_loads(
    tables: hydro.HydroTables,
    timestep: float,
    xpos: np.ndarray,
    xmat: np.ndarray,
    ref: np.ndarray,
    cdof: np.ndarray,
    cdof_dot: np.ndarray,
    qvel: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, HydroState]:
    """Water loads of one substep, for one simulation or a batch (leading axes ``...``).

    Args: the hydro bodies' origins ``xpos`` (..., B, 3) and orientations ``xmat``
    (..., B, 3, 3), the point MuJoCo's ``cdof``/``cvel`` refer to ``ref`` (..., B, 3),
    ``cdof`` and ``cdof_dot`` (..., nv, 6) and ``qvel`` (..., nv), all as left by
    ``mj_step1``. Returns the explicit generalized force (..., nv) — drag, buoyancy and
    the velocity-product added-mass terms — the matrix (..., nv, nv) to add to the
    joint-space inertia — added mass plus ``h·D``, the drag's damping linearized
    implicitly as MuJoCo's own implicit damping — and the per-body state for diagnostics.
    """
    transforms = hydro.body_transforms(xpos, xmat, ref)
    jac = hydro.body_jacobians(transforms, cdof, tables.dof_mask)
    twists = (qvel[..., None, None, :] @ jac)[..., 0, :]
    bias_com = tables.dof_mask @ (cdof_dot * qvel[..., :, None])
    bias_accel = (bias_com[..., None, :] @ transforms)[..., 0, :]
    _, drag, damping = hydro.drag_point_forces(twists, tables)
    buoyancy = hydro.buoyancy_wrenches(xmat, tables)
    am_bias = hydro.added_mass_bias(twists, bias_accel, tables)
    qfrc = hydro.generalized_force(jac, drag + buoyancy + am_bias)
    inertia = hydro.generalized_inertia(jac, tables.added_mass + timestep * damping)
    state = HydroState(jacobians=jac, drag=drag, buoyancy=buoyancy, added_mass_bias=am_bias)
    return qfrc, inertia, state


def reset_data(
    model: mujoco.MjModel, data: mujoco.MjData, qpos: np.ndarray, qvel: np.ndarray | None
) -> None:
    """Reset ``data`` to ``qpos`` and ``qvel`` (default 0) and recompute its kinematics."""
    mujoco.mj_resetData(model, data)
    data.qpos[:] = qpos
    data.qvel[:] = 0.0 if qvel is None else qvel
    mujoco.mj_forward(model, data)


def velocities_sane(qvel: np.ndarray) -> bool:
    """True while every generalized speed is finite and below ``DIVERGENCE_SPEED``."""
    # A NaN fails the comparison too; finite bounded speeds keep qpos finite.
    return bool(np.abs(qvel).max(initial=0.0) < DIVERGENCE_SPEED)


def _as_slice(ids: np.ndarray) -> slice | np.ndarray:
    """``ids`` as a slice when they are consecutive (indexing then returns a view)."""
    if len(ids) and np.array_equal(ids, np.arange(ids[0], ids[0] + len(ids))):
        return slice(int(ids[0]), int(ids[0]) + len(ids))
    if len(ids) and (ids == ids[0]).all():
        return slice(int(ids[0]), int(ids[0]) + 1)  # broadcasts against the bodies
    return ids


class SimulationDiverged(RuntimeError):
    """The state became non-finite or absurdly fast; the simulation cannot continue."""


@dataclass
class HydroState:
    """Hydrodynamic quantities of the last substep, per hydro body, in body axes.

    Wrenches are ``[torque about body origin (N·m), force (N)]``.
    """

    jacobians: np.ndarray  # (B, nv, 6)
    drag: np.ndarray  # (B, 6)
    buoyancy: np.ndarray  # (B, 6)
    added_mass_bias: np.ndarray  # (B, 6) velocity-product part of the added-mass wrench

    def added_mass(self, qacc: np.ndarray, tables: hydro.HydroTables) -> np.ndarray:
        """Added-mass reaction wrenches (B, 6) for the accelerations ``qacc`` of that step."""
        return hydro.added_mass_wrenches(self.jacobians, qacc, self.added_mass_bias, tables)


class DuckSim:
    """MuJoCo model and data of one vehicle, stepped with Morison hydrodynamics.

    Args:
        config: the vehicle; defaults to :class:`DuckConfig()`.
        hydrodynamics: ``False`` skips all water forces (plain ``mj_step``), for
            benchmarks and comparisons.
        spec_hook: optional edit of the ``MjSpec`` before compiling (see
            :func:`duck_env.model.build_model`).
    """

    def __init__(
        self,
        config: DuckConfig | None = None,
        *,
        hydrodynamics: bool = True,
        spec_hook: Callable[[mujoco.MjSpec], None] | None = None,
    ):
        self.config = config if config is not None else DuckConfig()
        self.model, self.index = build_model(self.config, spec_hook)
        self.data = mujoco.MjData(self.model)
        self.tables = build_hydro_tables(self.config, self.model, self.index)
        self.hydrodynamics = hydrodynamics
        # Flat dense index of each stored entry of MuJoCo's CSR inertia matrix data.M.
        nv = self.model.nv
        self._m_index = np.repeat(np.arange(nv), self.model.M_rownnz) * nv + self.model.M_colind
        # Views instead of copies where the hydro bodies (and their roots) are contiguous.
        self._bodies = _as_slice(self.tables.body_ids)
        self._roots = _as_slice(self.tables.root_ids)
        self.last_hydro: HydroState | None = None
        if hydrodynamics:
            self._calibrate_constraint_weights()
        self.reset()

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
        return rigid + hydro.generalized_inertia(self._jacobians(), self.tables.added_mass)

    def _calibrate_constraint_weights(self) -> None:
        """Size the constraints' softness by the inertia the water gives them.

        MuJoCo scales each constraint's impedance by ``dof_invweight0`` /
        ``tendon_invweight0``, computed at compile time from the rigid inertia alone. The
        added mass makes a fin ~8x heavier, so the gears and stops would be ~7x softer
        than their ``solref``/``solimp`` say. Recompute them, as MuJoCo's ``mj_setConst``
        does, from rigid plus added inertia at the rest pose.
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
        reset_data(self.model, self.data, self.rest_qpos() if qpos is None else qpos, qvel)
        self.last_hydro = None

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
        model, data = self.model, self.data
        mujoco.mj_step1(model, data)
        if self.hydrodynamics:
            self._apply_hydrodynamics()
        mujoco.mj_step2(model, data)
        if not self.state_is_sane():
            finite = np.isfinite(data.qvel)
            fastest = np.abs(data.qvel[finite]).max(initial=0.0)
            raise SimulationDiverged(
                f"simulation diverged at t = {data.time:.4f} s ({np.count_nonzero(~finite)} "
                f"non-finite velocities; largest finite |qvel| = {fastest:.3g})"
            )

    def _apply_hydrodynamics(self) -> None:
        model, data = self.model, self.data
        qfrc, inertia, self.last_hydro = hydrodynamic_loads(
            self.tables, model.opt.timestep, data.xpos[self._bodies],
            data.xmat[self._bodies].reshape(-1, 3, 3), data.subtree_com[self._roots],
            data.cdof, data.cdof_dot, data.qvel,
        )
        data.qfrc_applied[:] = qfrc
        data.M[:] += inertia.ravel()[self._m_index]
        mujoco.mj_factorM(model, data)

    def state_is_sane(self) -> bool:
        """True while the state is finite and no generalized speed exceeds ``DIVERGENCE_SPEED``."""
        return velocities_sane(self.data.qvel)
