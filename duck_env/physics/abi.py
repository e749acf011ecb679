"""The C ABI of the kernel (``duck_env/physics/csrc/duck_kernel.c``), in one module.

The ctypes mirrors of its structs (:class:`KernelTables` of ``duck_tables``,
:class:`KernelOutputs` of ``duck_outputs``, the latter built from the one field list of
the records, :class:`duck_env.physics.records.StepOutputs`), their packing from a model's
hydro tables and records (:func:`pack_tables`, :func:`pack_outputs`), the entry points'
argument types (:func:`declare`) and the check at load that the loaded kernel agrees
(:func:`check`: sizes, fields in order at the same offsets, parameter columns, status
codes). A new table field: its C struct member, its mirror entry and its packing, the
last two here.
"""

from __future__ import annotations

import ctypes
import dataclasses

import mujoco
import numpy as np

from duck_env.physics.hydro import WAKE_STATES, HydroTables
from duck_env.physics.records import (
    DIVERGED,
    DIVERGENCE_SPEED,
    ERROR_SIZE,
    MUJOCO_ERROR,
    NUM_STOPS,
    RECORD_DTYPES,
    StepOutputs,
    stop_slots,
)
from duck_env.physics.servo import TravelLimit
from duck_env.vehicle import parameters
from duck_env.vehicle.model import ModelIndex
from duck_env.vehicle.parameters import NUM_PARAMETERS

INT_P = ctypes.POINTER(ctypes.c_int)
DOUBLE_P = ctypes.POINTER(ctypes.c_double)


class KernelUnavailable(RuntimeError):
    """The compiled kernel cannot be built or loaded on this machine."""


class KernelTables(ctypes.Structure):
    """Mirror of ``duck_tables`` in duck_kernel.c."""

    _fields_ = [
        ("nbody", ctypes.c_int), ("npoint", ctypes.c_int), ("nbuoy", ctypes.c_int),
        ("nv", ctypes.c_int),
        ("body_id", INT_P), ("root_id", INT_P), ("dof_mask", DOUBLE_P),
        ("point_body", INT_P), ("point_pos", DOUBLE_P), ("point_k", DOUBLE_P),
        ("point_lift", DOUBLE_P),
        ("buoy_body", INT_P), ("buoy_pos", DOUBLE_P), ("buoy_force", DOUBLE_P),
        ("added_mass", DOUBLE_P), ("m_address", INT_P),
        ("npower", ctypes.c_int), ("power_actuator", INT_P), ("power_dof", INT_P),
        ("tendon_slot", INT_P), ("nslot", ctypes.c_int),
        ("nthrust", ctypes.c_int), ("thrust_row", INT_P), ("thrust_side", INT_P),
        ("hull_row", ctypes.c_int), ("hull_body", ctypes.c_int),
        ("max_speed", ctypes.c_double),
        ("nplate", ctypes.c_int), ("nstrip", ctypes.c_int),
        ("plate_row", INT_P), ("plate_qpos", INT_P), ("plate_dof", INT_P),
        ("point_plate", INT_P), ("plate_strip_pos", DOUBLE_P), ("plate_strip_mass", DOUBLE_P),
        ("plate_chord", ctypes.c_double), ("plate_rotational", ctypes.c_int),
        ("plate_wagner", ctypes.c_int), ("plate_kc", ctypes.c_int),
        ("plate_post_stall", ctypes.c_int), ("plate_stall_sin", ctypes.c_double),
        ("plate_stall_cos", ctypes.c_double),
        ("plate_mass_folded", ctypes.c_double),
        ("plate_mass_open", ctypes.c_double), ("plate_force_folded", ctypes.c_double),
        ("joint_slot", INT_P),
        ("power_qpos", INT_P), ("travel_deceleration", ctypes.c_double),
        ("travel_time", ctypes.c_double),
        ("travel_gain", ctypes.c_double), ("travel_torque_limit", ctypes.c_double),
        ("travel_back_emf", ctypes.c_double), ("travel_low", ctypes.c_double),
        ("travel_high", ctypes.c_double),
        ("nparam", ctypes.c_int), ("params", DOUBLE_P),
        ("nangle", ctypes.c_int), ("angle_qpos", INT_P),
        ("nmass", ctypes.c_int), ("mass_row", INT_P), ("mass_inertia", DOUBLE_P),
        ("mass_kg", DOUBLE_P), ("mass_com", DOUBLE_P), ("gravity", DOUBLE_P),
    ]


_INT, _DOUBLE = ctypes.c_int, ctypes.c_double


class KernelOnboard(ctypes.Structure):
    """Mirror of ``duck_onboard`` in duck_kernel.c: one batch's onboard sensors (packed
    by :class:`duck_env.sensing.onboard.OnboardSensors` from its own arrays)."""

    _fields_ = [
        *((name, _INT) for name in ("nvehicle", "nvalue", "nelem", "fix", "nnormal", "block",
                                     "drifts", "slow", "ahrs_noisy", "ahrs_held", "length",
                                     "nframe")),
        ("surface", _DOUBLE), ("dt", _DOUBLE), ("ahrs_white", DOUBLE_P), ("ahrs_walk", DOUBLE_P),
        ("ahrs_resolution", _DOUBLE), ("ahrs_rate", _DOUBLE),
        ("values", DOUBLE_P), ("positions", INT_P), ("time", DOUBLE_P),
        ("white", DOUBLE_P), ("decay", DOUBLE_P), ("drift_step", DOUBLE_P),
        ("quantized", INT_P), ("resolution", DOUBLE_P), ("low", DOUBLE_P), ("high", DOUBLE_P),
        ("rate", DOUBLE_P), ("held", INT_P),
        *((name, DOUBLE_P) for name in ("bias", "drift", "reading", "phase", "samples",
                                         "depth_scale", "per_volt", "normals")),
        ("next", INT_P), ("tilt", DOUBLE_P), ("heading", DOUBLE_P), ("ahrs_reading", DOUBLE_P),
        ("ahrs_phase", DOUBLE_P), ("ahrs_samples", DOUBLE_P), ("shaft_rate", DOUBLE_P),
        ("previous_shaft", DOUBLE_P), ("frames", DOUBLE_P), ("head", INT_P),
    ]


def pointer_type(dtype: type) -> type:
    """The ctypes pointer type of a record array of ``dtype``."""
    return {np.float64: DOUBLE_P, np.int32: INT_P, np.uint8: ctypes.POINTER(ctypes.c_ubyte),
            }[dtype]


class KernelOutputs(ctypes.Structure):
    """Mirror of ``duck_outputs`` in duck_kernel.c."""

    # built from the one field list (duck_env.physics.records.StepOutputs); checked against the
    # C struct field by field at load
    _fields_ = [(field.name, pointer_type(RECORD_DTYPES.get(field.name, np.float64)))
                for field in dataclasses.fields(StepOutputs)]


def pointer(array: np.ndarray, kind=DOUBLE_P):
    """ctypes pointer to a C-contiguous array (the array must outlive its use)."""
    if not array.flags.c_contiguous:
        raise ValueError("the kernel needs C-contiguous arrays")
    return array.ctypes.data_as(kind)


def pack_tables(model: mujoco.MjModel, index: ModelIndex, tables: HydroTables,
                travel: TravelLimit | None, parameter_rows: np.ndarray,
                angle_qpos: np.ndarray) -> tuple[KernelTables, dict[str, np.ndarray]]:
    """The kernel's ``duck_tables`` of a model, and the arrays its pointers point into
    (keep them alive as long as the struct is used). ``parameter_rows``: the parameter
    channel's rows;
    ``angle_qpos``: the qpos addresses of the angles the kernel checks. ``ValueError``
    for tables the kernel cannot step."""
    tendon_slot, joint_slot = stop_slots(model, index)
    arrays = {
        "body_id": tables.body_ids, "root_id": tables.root_ids,
        "point_body": tables.point_body, "buoy_body": tables.buoy_body,
        "power_actuator": index.actuators, "power_dof": index.shaft_dof,
        "power_qpos": index.shaft_qpos,
        "tendon_slot": tendon_slot, "joint_slot": joint_slot, "m_address": _m_address(model),
        "thrust_row": np.searchsorted(tables.body_ids, np.concatenate(
            [index.fin_a_bodies, index.fin_b_bodies])),
        "thrust_side": np.array([0, 1, 0, 1]),
        "plate_row": tables.plate_row, "plate_qpos": tables.plate_qpos,
        "plate_dof": tables.plate_dof, "point_plate": tables.point_plate,
        "mass_row": tables.mass_row,
    }
    for name, value in arrays.items():
        arrays[name] = np.ascontiguousarray(value, dtype=np.int32)
    for name, value in (("dof_mask", tables.dof_mask), ("point_pos", tables.point_pos),
                        ("point_k", tables.point_k), ("point_lift", tables.point_lift),
                        ("buoy_pos", tables.buoy_pos), ("buoy_force", tables.buoy_force),
                        ("added_mass", tables.added_mass),
                        ("mass_inertia", tables.mass_inertia),
                        ("mass_kg", tables.mass_kg), ("mass_com", tables.mass_com),
                        ("gravity", tables.gravity),
                        ("plate_strip_pos", tables.plate_strip_pos),
                        ("plate_strip_mass", tables.plate_strip_mass)):
        arrays[name] = np.ascontiguousarray(value, dtype=np.float64)
    int_p = ctypes.POINTER(ctypes.c_int)
    struct = KernelTables(
        nbody=tables.num_bodies, npoint=len(tables.point_body), nbuoy=len(tables.buoy_body),
        nv=model.nv, npower=2, nslot=NUM_STOPS, nthrust=4,
        hull_row=int(np.searchsorted(tables.body_ids, index.hull_body)),
        hull_body=int(index.hull_body), max_speed=DIVERGENCE_SPEED,
        nplate=len(tables.plate_row), nstrip=len(tables.plate_strip_mass),
        plate_chord=tables.plate_chord, plate_rotational=int(tables.plate_rotational),
        plate_wagner=int(tables.plate_wagner), plate_kc=int(tables.plate_kc),
        plate_post_stall=int(tables.plate_post_stall), plate_stall_sin=tables.plate_stall_sin,
        plate_stall_cos=tables.plate_stall_cos,
        plate_mass_folded=tables.plate_mass_folded,
        plate_mass_open=tables.plate_mass_open, plate_force_folded=tables.plate_force_folded,
        **_travel_fields(travel), nparam=NUM_PARAMETERS,
        params=pointer(parameter_rows), nangle=len(angle_qpos),
        angle_qpos=pointer(angle_qpos, int_p), nmass=len(tables.mass_row),
        **{name: pointer(a, int_p if a.dtype == np.int32 else DOUBLE_P)
           for name, a in arrays.items()},
    )
    if tables.plate_model != (len(tables.plate_row) > 0):  # C switches on nplate
        raise ValueError("plate model tables without plates (or plates without the model)")
    if (tables.point_lift[tables.point_plate < 0] != 0).any() and tables.plate_model:
        raise ValueError("the kernel's plate model has lift on fins only")
    pairs = tables.dof_mask[:, :, None] * tables.dof_mask[:, None, :] > 0
    if (np.tril(np.any(pairs, axis=0)) & (arrays["m_address"] < 0)).any():
        raise ValueError("two DoFs moving one hydro body share no entry of MuJoCo's "
                         "sparse inertia; the kernel cannot add their added mass")
    return struct, arrays


def pack_outputs(out: StepOutputs) -> KernelOutputs:
    """The kernel's ``duck_outputs``: pointers into the records ``out`` (which must outlive
    it)."""
    return KernelOutputs(**{
        f.name: pointer(getattr(out, f.name), pointer_type(
            RECORD_DTYPES.get(f.name, np.float64)))
        for f in dataclasses.fields(out)
    })


def _travel_fields(travel: TravelLimit | None) -> dict[str, float]:
    """The kernel's ``travel_*`` table fields (deceleration 0: no limit)."""
    if travel is None:
        return {"travel_deceleration": 0.0, "travel_torque_limit": 1.0}
    return {"travel_deceleration": travel.deceleration, "travel_time": travel.time,
            "travel_gain": travel.gain,
            "travel_torque_limit": travel.torque_limit, "travel_back_emf": travel.back_emf,
            "travel_low": travel.low, "travel_high": travel.high}


def _m_address(model: mujoco.MjModel) -> np.ndarray:
    """(nv, nv) index into ``data.M`` (MuJoCo's CSR lower triangle) of each entry, or -1."""
    address = np.full((model.nv, model.nv), -1, dtype=np.int32)
    for row in range(model.nv):
        start = model.M_rowadr[row]
        for entry in range(start, start + model.M_rownnz[row]):
            address[row, model.M_colind[entry]] = entry
    return address


def check(lib: ctypes.CDLL) -> None:
    """``KernelUnavailable`` unless the loaded kernel's ABI is this module's: the structs'
    sizes, their fields in order at the same offsets (:func:`check_layout`), the parameter
    columns (:func:`check_parameters`), ``ERROR_SIZE``, ``WAKE_STATES`` and the status
    codes."""
    for name, struct in (("tables", KernelTables), ("outputs", KernelOutputs),
                         ("onboard", KernelOnboard)):
        size = getattr(lib, f"duck_sizeof_{name}")()
        if size != ctypes.sizeof(struct):
            raise KernelUnavailable(f"duck_{name} is {size} bytes in C but "
                                    f"{ctypes.sizeof(struct)} in abi.py; rebuild")
    check_layout(lib)
    check_parameters(lib)
    if lib.duck_error_size() != ERROR_SIZE:
        raise KernelUnavailable("ERROR_SIZE differs between duck_kernel.c and records.py")
    if lib.duck_wake_states() != WAKE_STATES:
        raise KernelUnavailable("WAKE_STATES differs between duck_kernel.c and hydro.py")
    if (lib.duck_status(0), lib.duck_status(1)) != (DIVERGED, MUJOCO_ERROR):
        raise KernelUnavailable("the status codes differ between duck_kernel.c and records.py")


def declare(lib: ctypes.CDLL) -> None:
    """The argument and result types of the kernel's entry points."""
    lib.duck_keep_mujoco_timers.argtypes = [ctypes.c_int]
    lib.duck_advance.restype = ctypes.c_int
    lib.duck_advance.argtypes = [
        ctypes.POINTER(ctypes.POINTER(KernelTables)), ctypes.POINTER(ctypes.c_void_p),
        ctypes.POINTER(ctypes.c_void_p), INT_P,
        ctypes.c_int, ctypes.c_int, ctypes.c_int, ctypes.c_int, DOUBLE_P,
        ctypes.POINTER(KernelOutputs),
    ]
    lib.duck_onboard_step.restype = ctypes.c_int
    lib.duck_onboard_step.argtypes = [ctypes.POINTER(KernelOnboard), INT_P, ctypes.c_int,
                                      DOUBLE_P]


def check_layout(lib: ctypes.CDLL) -> None:
    """``KernelUnavailable`` unless each ctypes mirror has the C struct's fields in the
    same order at the same offsets (a size check alone misses a swap of two fields)."""
    lib.duck_field.restype = ctypes.c_int
    lib.duck_field.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.POINTER(ctypes.c_char_p),
                               ctypes.POINTER(ctypes.c_long)]
    for which, struct in enumerate((KernelTables, KernelOutputs, KernelOnboard)):
        name, offset = ctypes.c_char_p(), ctypes.c_long()
        count = lib.duck_field(which, -1, ctypes.byref(name), ctypes.byref(offset))
        mirror = [(field, getattr(struct, field).offset) for field, _ in struct._fields_]
        in_c = []
        for i in range(count):
            lib.duck_field(which, i, ctypes.byref(name), ctypes.byref(offset))
            in_c.append((name.value.decode(), offset.value))
        if in_c != mirror:
            pairs = zip(in_c, mirror, strict=False)  # the shorter list ends the pairs
            first = next((i for i, (a, b) in enumerate(pairs) if a != b),
                         min(len(in_c), len(mirror)))
            raise KernelUnavailable(
                f"{struct.__name__} in abi.py does not match its C struct from field "
                f"{first} (C: {in_c[first:first + 1]}, Python: {mirror[first:first + 1]})")


def check_parameters(lib: ctypes.CDLL) -> None:
    """``KernelUnavailable`` unless the kernel's parameter columns are
    :data:`duck_env.vehicle.parameters.NAMES`, in order."""
    lib.duck_parameter.restype = ctypes.c_int
    lib.duck_parameter.argtypes = [ctypes.c_int, ctypes.POINTER(ctypes.c_char_p)]
    name = ctypes.c_char_p()
    count = lib.duck_parameter(-1, ctypes.byref(name))
    in_c = []
    for i in range(count):
        lib.duck_parameter(i, ctypes.byref(name))
        in_c.append(name.value.decode())
    if tuple(in_c) != parameters.NAMES:
        raise KernelUnavailable(f"the kernel's parameter columns {in_c} are not "
                                f"duck_env.vehicle.parameters.NAMES {list(parameters.NAMES)}")
