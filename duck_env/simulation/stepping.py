"""Substep loops over the ``MjData`` of one model: the compiled kernel or the NumPy path.

Per simulation and substep both run ``mj_step1`` → water loads → ``mj_factorM`` →
``mj_step2`` → divergence check, and leave the same per-simulation records in a
:class:`StepOutputs` (:mod:`duck_env.physics.records`): the hydrodynamic state of the last
substep, the summed shaft power and substep count of the call, the status (diverged,
MuJoCo error), and a snapshot of the fields the envs read (so a batch of envs reads
contiguous arrays instead of N ``MjData``).

* :class:`NumpyStepper` runs :func:`duck_env.physics.hydro.hydrodynamic_loads`, the reference
  physics, once per substep for all active simulations;
* :class:`CompiledStepper` runs the same arithmetic in C (``duck_env/physics/csrc``), whole
  calls of several substeps and N simulations at a time, on ``num_threads`` threads.

They agree to rounding (tested); each is deterministic and independent of batch size and
thread count, so N simulations reproduce N single ones bit for bit on either.
"""

from __future__ import annotations

import copy
import ctypes

import mujoco
import numpy as np

from duck_env.physics import abi, kernel
from duck_env.physics.forces import fin_thrust, hull_axial_drag
from duck_env.physics.hydro import HydroState, HydroTables, hydrodynamic_loads
from duck_env.physics.records import (
    DIVERGED,
    ERROR_SIZE,
    MUJOCO_ERROR,
    StepOutputs,
    state_sane,
    stop_slots,
    stop_torques,
)
from duck_env.physics.servo import TravelLimit, travel_limited_command
from duck_env.vehicle.model import ModelIndex
from duck_env.vehicle.parameters import SUPPLY_VOLTAGE, default_rows


def reset_data(
    model: mujoco.MjModel, data: mujoco.MjData, qpos: np.ndarray, qvel: np.ndarray | None
) -> None:
    """Reset ``data`` to ``qpos`` and ``qvel`` (default 0) and recompute its kinematics."""
    mujoco.mj_resetData(model, data)
    data.qpos[:] = qpos
    data.qvel[:] = 0.0 if qvel is None else qvel
    mujoco.mj_forward(model, data)


class Stepper:
    """Advances simulations ``datas`` (``MjData`` of ``model``) and records ``outputs``.

    Args: ``model``, its ``index`` and hydro ``tables``, the ``datas`` (row i of the
    outputs is ``datas[i]``), ``num_threads`` (used by the compiled kernel), the servo
    drive's ``travel`` limit (``None``: off) and the initial rows of the parameter
    channel ``parameters`` (N, P) (default: nominal, still water; see
    :mod:`duck_env.vehicle.parameters`). ``vehicles`` (N triples of model, tables, travel
    limit), if given, gives each simulation a vehicle of its own: models of one structure
    (:func:`duck_env.simulation.batch.check_same_structure`), whose coefficients, stop
    softness and servo constants may differ; ``model``, ``tables`` and ``travel`` are then
    the first one's (the outputs' sizes). Each substep the drive's command, the
    caller's ``ctrl`` capped by the travel limit, is in ``data.ctrl``; between calls
    ``data.ctrl`` holds the caller's. A stepper is not thread-safe: call it from one
    Python thread at a time.
    """

    backend = ""

    def __init__(self, model: mujoco.MjModel, index: ModelIndex, tables: HydroTables,
                 datas: list[mujoco.MjData], num_threads: int = 1,
                 outputs: StepOutputs | None = None, travel: TravelLimit | None = None,
                 parameters: np.ndarray | None = None,
                 vehicles: list[tuple[mujoco.MjModel, HydroTables, TravelLimit | None]]
                 | None = None):
        self.model, self.index, self.tables, self.datas = model, index, tables, datas
        self.num_threads = int(num_threads)
        self.travel = travel
        if vehicles is None:
            vehicles = [(model, tables, travel)] * len(datas)
        if len(vehicles) != len(datas):
            raise ValueError(f"vehicles has {len(vehicles)} entries for {len(datas)} datas")
        # the distinct vehicles (by model), and each simulation's
        self.vehicles: list[tuple[mujoco.MjModel, HydroTables, TravelLimit | None]] = []
        self.vehicle_ids = np.empty(len(datas), dtype=np.int32)
        for i, vehicle in enumerate(vehicles):
            k = next((k for k, known in enumerate(self.vehicles) if known[0] is vehicle[0]),
                     None)
            if k is None:
                self.vehicles.append(tuple(vehicle))
                k = len(self.vehicles) - 1
            self.vehicle_ids[i] = k
        self.models = [self.vehicles[k][0] for k in self.vehicle_ids]
        self.sim_tables = [self.vehicles[k][1] for k in self.vehicle_ids]
        self.travels = [self.vehicles[k][2] for k in self.vehicle_ids]
        # the per-simulation parameter channel (duck_env.vehicle.parameters), read every substep;
        # write rows in place (the kernel holds its address)
        self.parameters = default_rows(len(datas))
        if parameters is not None:
            self.parameters[:] = parameters
        if outputs is None:
            outputs = StepOutputs.allocate(model, tables, len(datas))
        self.outputs = outputs
        # the hinge angles the divergence check bounds (shafts and fins)
        self.angle_qpos = np.concatenate([index.shaft_qpos, index.fin_a_qpos,
                                          index.fin_b_qpos]).astype(np.int32)
        # each simulation's clock at its reset: a substep has run since while its clock
        # differs (every completed substep advances it), which :attr:`fresh` reads
        self._reset_time = self.outputs.time.copy()
        self._sensing = False  # sensors on in the substeps of the current call
        self._none_flagged = bytes(len(datas))  # status of a batch none of which is flagged

    def advance(self, ids: np.ndarray | None, nsub: int, ctrl: np.ndarray | None = None,
                hydrodynamics: bool = True) -> None:
        """Step simulations ``ids`` (``None``: all) by ``nsub`` substeps, skipping diverged
        ones, and snapshot them; ``ctrl`` (N, nu), if given, sets their controls first.

        Raises ``mujoco.FatalError`` if MuJoCo raised in any of them (they are flagged).
        """
        if ids is not None:
            ids = self._checked_ids(ids)
        if ctrl is not None:
            ctrl = np.ascontiguousarray(ctrl, dtype=np.float64)
            if ctrl.shape != (len(self.datas), self.model.nu):
                raise ValueError(f"ctrl must have shape {(len(self.datas), self.model.nu)}, "
                                 f"got {ctrl.shape}")
        diverged = self.outputs.status
        # (a bytes comparison: a single env calls this every step, and .any() costs more)
        flagged = diverged.copy() if diverged.tobytes() != self._none_flagged else None
        self._advance(ids, int(nsub), ctrl, hydrodynamics)
        if diverged.tobytes() != self._none_flagged:
            self._raise_new_errors(np.arange(len(self.datas)) if ids is None else ids, flagged)

    @property
    def fresh(self) -> np.ndarray:
        """Bool per simulation: a substep has run since its reset (or :meth:`mark_stale`)
        and it has not diverged, so its hydrodynamic records are meaningful."""
        out = self.outputs
        return (out.time != self._reset_time) & (out.status == 0)

    def mark_stale(self, i: int) -> None:
        """Simulation ``i``'s records describe no substep yet (its state was set by hand)."""
        self._reset_time[i] = self.outputs.time[i]

    def reset(self, i: int, qpos: np.ndarray, qvel: np.ndarray | None) -> None:
        """Reset simulation ``i`` to ``qpos`` and ``qvel`` (default 0), clear its flags and
        record the reset state."""
        reset_data(self.models[i], self.datas[i], qpos, qvel)
        self.outputs.status[i] = 0
        self.outputs.wake[i] = 0.0  # a vehicle set down anew has no wake
        self.advance(np.array([i]), 0)
        self.mark_stale(i)

    def _advance(self, ids: np.ndarray | None, nsub: int, ctrl: np.ndarray | None,
                 hydrodynamics: bool) -> None:
        """The backend's part of :meth:`advance`, on checked ``ids`` and ``ctrl``."""
        raise NotImplementedError

    def _raise_new_errors(self, ids: np.ndarray, flagged: np.ndarray | None) -> None:
        """Raise ``mujoco.FatalError`` if MuJoCo raised in simulations ``ids`` in this call
        (``flagged``: the flags before it)."""
        diverged = self.outputs.status
        new = diverged[ids] == MUJOCO_ERROR
        if flagged is not None:
            new &= flagged[ids] == 0
        failed = ids[new]
        if len(failed):
            message = bytes(self.outputs.error[failed[0]]).split(b"\0")[0].decode(
                errors="replace")
            raise mujoco.FatalError(
                f"MuJoCo raised in simulation(s) {failed.tolist()} (reset them to continue); "
                f"simulation {failed[0]}: {message}")

    def _checked_ids(self, ids) -> np.ndarray | None:
        """``ids`` as int32, or ``IndexError`` naming the allowed range (C would crash)."""
        if ids is None:
            return None
        given = np.asarray(ids)
        if given.size and not np.issubdtype(given.dtype, np.integer):
            raise TypeError(f"simulation ids must be integers, got {given.dtype}")
        ids = np.ascontiguousarray(given, dtype=np.int32).reshape(-1)
        if ids.size and (ids.min() < 0 or ids.max() >= len(self.datas)):
            raise IndexError(f"simulation ids must be in [0, {len(self.datas) - 1}], got "
                             f"{ids[(ids < 0) | (ids >= len(self.datas))][:5].tolist()}")
        ordered = np.sort(ids)
        if (ordered[1:] == ordered[:-1]).any():  # two threads would step one MjData
            raise ValueError(f"simulation ids must be distinct, got {ids.tolist()}")
        return ids


class NumpyStepper(Stepper):
    """The reference path: one vectorized :func:`hydrodynamic_loads` per substep."""

    backend = "numpy"

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        model, tables = self.model, self.tables
        nv = model.nv
        # Flat dense index of each stored entry of MuJoCo's CSR inertia matrix data.M.
        self._m_index = np.repeat(np.arange(nv), model.M_rownnz) * nv + model.M_colind
        self._bodies, self._roots = as_slice(tables.body_ids), as_slice(tables.root_ids)
        self.stop_slots = stop_slots(model, self.index)

    def _advance(self, ids, nsub, ctrl, hydrodynamics):
        out, datas_all = self.outputs, self.datas
        actuators = self.index.actuators
        ids = range(len(datas_all)) if ids is None else ids.tolist()
        if ctrl is not None:
            for i in ids:
                datas_all[i].ctrl[:] = ctrl[i]
        commands = {i: datas_all[i].ctrl.copy() for i in ids}  # restored after the call
        out.completed[ids] = 0
        out.power_sum[ids] = 0.0
        out.command_torque_sum[ids] = 0.0
        for i in ids:
            out.command[i] = commands[i][actuators]
        try:
            self._substeps(ids, nsub, hydrodynamics, commands)
        finally:  # as the kernel: data.ctrl holds the caller's command between calls
            for i in ids:
                datas_all[i].ctrl[:] = commands[i]

    def _substeps(self, ids: list[int], nsub: int, hydrodynamics: bool,
                  commands: dict[int, np.ndarray]) -> None:
        active = [i for i in ids if not self.outputs.status[i]]
        # sensors on (an onboard env): only the last substep's readings are recorded, so
        # the others skip them, as the kernel does (one thread here: the flag may toggle)
        sensor_off = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        sensing = not self.model.opt.disableflags & sensor_off
        self._sensing = sensing
        try:
            if sensing and nsub > 1:
                self._set_sensors(False)
            self._substep_loop(ids, active, nsub, hydrodynamics, commands, sensing)
        finally:
            if sensing:
                self._set_sensors(True)

    def _set_sensors(self, on: bool) -> None:
        """Sensors on or off in every vehicle's model."""
        sensor_off = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        for model, _, _ in self.vehicles:
            if on:
                model.opt.disableflags &= ~sensor_off
            else:
                model.opt.disableflags |= sensor_off

    def _substep_loop(self, ids: list[int], active: list[int], nsub: int,
                      hydrodynamics: bool, commands: dict[int, np.ndarray],
                      sensing: bool) -> None:
        out, datas_all = self.outputs, self.datas
        actuators, shaft_dof = self.index.actuators, self.index.shaft_dof
        state = None
        for substep in range(nsub):
            if sensing and substep == nsub - 1:
                self._set_sensors(True)
            sane = {i: (datas_all[i].qpos.copy(), datas_all[i].qvel.copy(), datas_all[i].time)
                    for i in active}
            for i in active:
                self._limit_travel(i, commands[i])
            active = [i for i in active if self._guarded(i, mujoco.mj_step1)]
            if not active:
                break
            datas = [datas_all[i] for i in active]
            if hydrodynamics:
                state = self._apply_loads(active)
            survivors = []
            for k, (i, data) in enumerate(zip(active, datas, strict=True)):
                if not (self._guarded(i, mujoco.mj_factorM) if hydrodynamics else True):
                    continue
                if not self._guarded(i, mujoco.mj_step2):
                    continue
                if state_sane(data.qpos, data.qvel, self.angle_qpos):
                    survivors.append(k)
                    continue
                out.status[i] = DIVERGED
                if state is not None:
                    self._store(state, [k], [i])  # the state of its last substep
                self._freeze(i, *sane[i])
            if len(survivors) < len(active):
                state = None if state is None else _rows(state, survivors)
                active = [active[k] for k in survivors]
            for i in active:
                data = datas_all[i]
                out.completed[i] += 1
                out.power_sum[i] += data.actuator_force[actuators] * data.qvel[shaft_dof]
                out.command_torque_sum[i] += data.ctrl[actuators] * data.actuator_force[actuators]
                out.command[i] = data.ctrl[actuators]
        if state is not None and active:
            self._store(state, slice(None), active)
        for i in ids:
            if out.status[i] != MUJOCO_ERROR:
                moved = out.completed[i] > 0 and not out.status[i]
                self._snapshot(i, hydrodynamics and moved, moved)

    def _freeze(self, i: int, qpos: np.ndarray, qvel: np.ndarray, time: float) -> None:
        """As the kernel: put diverged simulation ``i`` back in the state its failing
        substep started from (``mj_forward`` without water loads), so its records stay
        finite."""
        data, model = self.datas[i], self.models[i]
        data.qpos[:], data.qvel[:], data.time = qpos, qvel, time
        data.qfrc_applied[:] = 0.0
        options, sensor_off = model.opt, int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        skipped = self._sensing and options.disableflags & sensor_off
        if skipped:  # the frozen state's readings, as the kernel records them
            options.disableflags &= ~sensor_off
        mujoco.mj_forward(model, data)
        if skipped:
            options.disableflags |= sensor_off

    def _limit_travel(self, i: int, command: np.ndarray) -> None:
        """Put the drive's command for simulation ``i``'s coming substep into its ctrl."""
        ix, data = self.index, self.datas[i]
        data.ctrl[:] = command
        supply, travel = self.parameters[i, SUPPLY_VOLTAGE], self.travels[i]
        if travel is not None:
            data.ctrl[ix.actuators] = travel_limited_command(
                command[ix.actuators], data.qpos[ix.shaft_qpos], data.qvel[ix.shaft_dof],
                travel, supply)
        elif supply != 1.0:
            data.ctrl[ix.actuators] = command[ix.actuators] * supply

    def _guarded(self, i: int, function) -> bool:
        """``function(model, datas[i])``; False, with simulation ``i`` flagged and the
        message kept, if MuJoCo raised (as the kernel does)."""
        try:
            function(self.models[i], self.datas[i])
        except mujoco.FatalError as error:
            self.outputs.status[i] = MUJOCO_ERROR
            message = str(error).encode()[: ERROR_SIZE - 1]
            self.outputs.error[i] = 0
            self.outputs.error[i, : len(message)] = np.frombuffer(message, dtype=np.uint8)
            return False
        return True

    def _apply_loads(self, active: list[int]) -> HydroState:
        """The water loads of simulations ``active``, one vectorized pass per vehicle among
        them; their hydrodynamic state, in ``active``'s order."""
        if len(self.vehicles) == 1:  # one vehicle for all (no grouping per substep)
            return self._vehicle_loads(0, active)
        groups: dict[int, list[int]] = {}
        for position, i in enumerate(active):
            groups.setdefault(int(self.vehicle_ids[i]), []).append(position)
        if len(groups) == 1:
            return self._vehicle_loads(next(iter(groups)), active)
        parts = {k: self._vehicle_loads(k, [active[p] for p in rows])
                 for k, rows in groups.items()}
        merged = {}
        for name in ("jacobians", "drag", "buoyancy", "added_mass_bias", "added_mass_scale"):
            first = getattr(next(iter(parts.values())), name)
            merged[name] = np.empty((len(active), *first.shape[1:]))
            for k, rows in groups.items():
                merged[name][rows] = getattr(parts[k], name)
        return HydroState(**merged)

    def _vehicle_loads(self, vehicle: int, active: list[int]) -> HydroState:
        """The water loads of simulations ``active``, all of vehicle ``vehicle``."""
        model, tables = self.vehicles[vehicle][:2]
        bodies, roots = self._bodies, self._roots
        datas = [self.datas[i] for i in active]
        unsteady = tables.plate_wagner or tables.plate_kc
        wake = self.outputs.wake[active] if unsteady else None  # (a copy)
        qfrc, inertia, state = hydrodynamic_loads(
            tables, model.opt.timestep,
            _stacked([d.xpos[bodies] for d in datas]),
            _stacked([d.xmat[bodies] for d in datas]).reshape(len(datas), -1, 3, 3),
            _stacked([d.subtree_com[roots] for d in datas]),
            _stacked([d.cdof for d in datas]), _stacked([d.cdof_dot for d in datas]),
            _stacked([d.qvel for d in datas]), _stacked([d.qpos for d in datas]),
            self.parameters[active], wake,
        )
        if unsteady:
            self.outputs.wake[active] = wake
        m_add = inertia.reshape(len(datas), -1)[:, self._m_index]
        for k, data in enumerate(datas):
            data.qfrc_applied[:] = qfrc[k]
            data.M[:] += m_add[k]  # refactorized by the caller
        return state

    def _store(self, state: HydroState, rows, ids) -> None:
        """Record rows ``rows`` of a batched ``state`` as those of simulations ``ids``."""
        out = self.outputs
        out.jacobian[ids], out.drag[ids] = state.jacobians[rows], state.drag[rows]
        out.buoyancy[ids] = state.buoyancy[rows]
        out.added_mass_bias[ids] = state.added_mass_bias[rows]
        out.added_mass_scale[ids] = state.added_mass_scale[rows]

    def _snapshot(self, i: int, fresh: bool, moved: bool) -> None:
        """Record simulation ``i``; as the kernel's ``snapshot``, refresh the body poses
        of a simulation that moved once the forces are read off (mj_step2 leaves those
        the last substep started from)."""
        out, data, model, tables = self.outputs, self.datas[i], self.models[i], self.sim_tables[i]
        out.time[i] = data.time
        out.qpos[i], out.qvel[i], out.qacc[i] = data.qpos, data.qvel, data.qacc
        out.stop[i] = stop_torques(model, self.index, data, self.stop_slots)
        out.actuator_force[i] = data.actuator_force
        out.sensordata[i] = data.sensordata
        out.fin_force[i], out.hull_drag[i] = 0.0, 0.0
        if fresh:
            state = out.hydro_state(i)
            out.fin_force[i] = fin_thrust(tables, self.index, data.xmat, data.qacc, state)
            out.hull_drag[i] = hull_axial_drag(tables, self.index, state)
        if moved:
            mujoco.mj_kinematics(model, data)
        out.xpos[i], out.xmat[i] = data.xpos, data.xmat


class CompiledStepper(Stepper):
    """The C kernel of :mod:`duck_env.physics.kernel` (its tables and records packed by
    :mod:`duck_env.physics.abi`); same records, one call per ``advance``."""

    backend = "c"

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._lib = kernel.load_library()
        n = len(self.datas)
        # each vehicle's tables once (their parameter pointer: the one shared channel)
        self._packed = [abi.pack_tables(model, self.index, tables, travel, self.parameters,
                                        self.angle_qpos)
                        for model, tables, travel in self.vehicles]
        self._outputs = abi.pack_outputs(self.outputs)
        self._tables_of = (ctypes.POINTER(abi.KernelTables) * n)(
            *[ctypes.pointer(self._packed[k][0]) for k in self.vehicle_ids])
        self._models_of = (ctypes.c_void_p * n)(*[m._address for m in self.models])
        self._outputs_ref = ctypes.byref(self._outputs)
        self._datas = (ctypes.c_void_p * n)(*[d._address for d in self.datas])
        self._all = np.arange(n, dtype=np.int32)
        self._all_p = abi.pointer(self._all, ctypes.POINTER(ctypes.c_int))

    def _advance(self, ids, nsub, ctrl, hydrodynamics):
        if ids is None:
            ids, ids_p = self._all, self._all_p
        else:
            ids_p = abi.pointer(ids, ctypes.POINTER(ctypes.c_int))
        self._lib.duck_advance(
            self._tables_of, self._models_of, self._datas, ids_p, len(ids), nsub,
            self.num_threads, 1 if hydrodynamics else 0,
            None if ctrl is None else abi.pointer(ctrl), self._outputs_ref,
        )

    def __deepcopy__(self, memo: dict) -> CompiledStepper:
        # ctypes pointers do not copy: rebuild over the copied model, data and records
        # (through memo, so an owner's references to them get the same copies)
        vehicles = copy.deepcopy([self.vehicles[k] for k in self.vehicle_ids], memo)
        copied = type(self)(*(copy.deepcopy(x, memo) for x in (
            self.model, self.index, self.tables, self.datas)), self.num_threads,
            outputs=copy.deepcopy(self.outputs, memo), travel=self.travel,
            parameters=self.parameters, vehicles=vehicles)
        copied._reset_time[:] = self._reset_time
        memo[id(self)] = copied
        return copied


def _stacked(arrays: list[np.ndarray]) -> np.ndarray:
    """``np.stack(arrays)``, as a view when there is only one."""
    return arrays[0][None] if len(arrays) == 1 else np.stack(arrays)


def _rows(state: HydroState, keep: np.ndarray) -> HydroState:
    """The rows ``keep`` of a batched ``state``."""
    return HydroState(jacobians=state.jacobians[keep], drag=state.drag[keep],
                      buoyancy=state.buoyancy[keep], added_mass_bias=state.added_mass_bias[keep],
                      added_mass_scale=state.added_mass_scale[keep])


def make_stepper(model: mujoco.MjModel, index: ModelIndex, tables: HydroTables,
                 datas: list[mujoco.MjData], num_threads: int = 1,
                 backend: str | None = None, travel: TravelLimit | None = None,
                 parameters: np.ndarray | None = None,
                 vehicles: list[tuple[mujoco.MjModel, HydroTables, TravelLimit | None]]
                 | None = None) -> Stepper:
    """The stepper of ``backend`` (``auto``/``c``/``numpy``; default ``DUCK_ENV_BACKEND``)."""
    kind = CompiledStepper if kernel.resolve_backend(backend) == "c" else NumpyStepper
    return kind(model, index, tables, datas, num_threads, travel=travel, parameters=parameters,
                vehicles=vehicles)


def as_slice(ids: np.ndarray) -> slice | np.ndarray:
    """``ids`` as a slice when they are consecutive (indexing then returns a view)."""
    if len(ids) and np.array_equal(ids, np.arange(ids[0], ids[0] + len(ids))):
        return slice(int(ids[0]), int(ids[0]) + len(ids))
    if len(ids) and (ids == ids[0]).all():
        return slice(int(ids[0]), int(ids[0]) + 1)  # broadcasts against the bodies
    return ids
