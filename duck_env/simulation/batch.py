"""Many vehicles of one model, stepped together by one :mod:`duck_env.simulation.stepping` stepper.

With the compiled kernel a call advances every simulation by a whole control step in C
(on ``num_threads`` threads); on the NumPy path the water loads of all simulations are
one vectorized :func:`~duck_env.physics.hydro.hydrodynamic_loads` per substep. Either way each
simulation follows exactly the arithmetic of a single :class:`~duck_env.simulation.sim.DuckSim` on
the same backend, and the per-simulation records land in contiguous arrays
(:class:`~duck_env.physics.records.StepOutputs`) that the vector env reads without touching
the N ``MjData``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import mujoco
import numpy as np

from duck_env.physics.hydro import HydroState
from duck_env.physics.records import StepOutputs, stop_slots
from duck_env.simulation.compiled import CompiledVehicle, compile_vehicle
from duck_env.simulation.stepping import make_stepper
from duck_env.vehicle.config import DuckConfig
from duck_env.vehicle.parameters import default_rows

# the fields every vehicle of a batch shares: the step (one clock), the water (one density
# and current the channel scales) and how the fins are held (the rest pose)
SHARED_FIELDS = ("timestep", "rho", "gravity", "current", "fin_mode", "hull_fixed")


def check_same_structure(vehicles: Sequence[CompiledVehicle]) -> None:
    """``ValueError`` naming the first difference unless ``vehicles`` can share one batch:
    the same bodies, joints, actuators, sensors and water elements in the same places (so
    every per-simulation record has one shape), the same rest pose, and the same
    :data:`SHARED_FIELDS`. They may differ in every coefficient, stop softness, servo
    constant, mass and unsteady option."""
    first = vehicles[0]
    sizes = ("nq", "nv", "nu", "nbody", "njnt", "ntendon", "neq", "nsensordata")
    for k, other in enumerate(vehicles[1:], start=1):
        for field in SHARED_FIELDS:
            if getattr(other.config, field) != getattr(first.config, field):
                raise ValueError(f"vehicle {k}'s config.{field}={getattr(other.config, field)!r}"
                                 f" differs from vehicle 0's {getattr(first.config, field)!r}:"
                                 f" a batch shares {SHARED_FIELDS}")
        for size in sizes:
            if getattr(other.model, size) != getattr(first.model, size):
                raise ValueError(f"vehicle {k}'s model has {size}={getattr(other.model, size)},"
                                 f" vehicle 0's {getattr(first.model, size)}: one batch needs "
                                 f"one structure")
        same = (np.array_equal(other.model.M_rownnz, first.model.M_rownnz)
                and np.array_equal(other.model.M_colind, first.model.M_colind)
                and all(np.array_equal(getattr(other.index, f.name), getattr(first.index, f.name))
                        for f in dataclasses.fields(first.index))
                and other.tables.point_body.shape == first.tables.point_body.shape
                and np.array_equal(other.tables.body_ids, first.tables.body_ids)
                and other.tables.buoy_body.shape == first.tables.buoy_body.shape
                and other.tables.plate_row.shape == first.tables.plate_row.shape
                and other.tables.mass_row.shape == first.tables.mass_row.shape
                and all(np.array_equal(a, b) for a, b in zip(
                    stop_slots(other.model, other.index), stop_slots(first.model, first.index),
                    strict=True)))
        if not same:
            raise ValueError(f"vehicle {k}'s model, stops or water elements are laid out unlike "
                             f"vehicle 0's (another fin model, a stop on or off?): one batch "
                             f"needs one structure")
        if not np.array_equal(other.rest_qpos, first.rest_qpos):
            raise ValueError(f"vehicle {k}'s rest pose differs from vehicle 0's (another "
                             f"buffer angle?): a batch shares one rest pose")
        if other.hydrodynamics != first.hydrodynamics:
            raise ValueError(f"vehicle {k} has hydrodynamics={other.hydrodynamics}, vehicle 0 "
                             f"{first.hydrodynamics}")


class BatchDuckSim:
    """``num_sims`` vehicles of one config (or of one structure each its own), stepped
    together.

    Attributes: ``vehicle`` (the :class:`~duck_env.simulation.compiled.CompiledVehicle`
    they share), ``model`` (its model, constraint weights calibrated as for ``DuckSim``),
    ``datas`` (one ``MjData`` each), ``outputs`` (the stepper's per-simulation records,
    refreshed for the simulations of each :meth:`advance` and :meth:`reset`),
    ``hydro_fresh`` (bool per simulation: a substep has run since its reset and it has not
    diverged, so its hydrodynamic state in ``outputs`` is meaningful).

    Args: ``config``, ``num_sims``, ``num_threads`` (threads of the compiled kernel),
    ``backend`` (see :mod:`duck_env.physics.kernel`) and ``vehicle`` (a compiled vehicle
    to share instead of compiling ``config``); or ``configs``, one vehicle per simulation
    (``num_sims`` of them; equal configs are compiled once), which must share one
    structure (:func:`check_same_structure`; ``ValueError`` naming the difference).
    ``vehicle``, ``config`` and ``model`` are then the first simulation's, and
    ``vehicles`` holds every simulation's.
    """

    def __init__(self, config: DuckConfig | None = None, num_sims: int = 1, *,
                 num_threads: int = 1, backend: str | None = None,
                 vehicle: CompiledVehicle | None = None,
                 configs: Sequence[DuckConfig] | None = None):
        if not (isinstance(num_sims, (int, np.integer)) and num_sims >= 1):
            raise ValueError(f"num_sims must be an integer >= 1, got {num_sims!r}")
        if not (isinstance(num_threads, (int, np.integer)) and num_threads >= 1):
            raise ValueError(f"num_threads must be an integer >= 1, got {num_threads!r}")
        if vehicle is not None and config is not None:
            raise ValueError("vehicle= is the compiled config: give no config beside it")
        if configs is not None:
            if vehicle is not None or config is not None:
                raise ValueError("configs= gives every vehicle: no config or vehicle beside it")
            if len(configs) != num_sims:
                raise ValueError(f"configs has {len(configs)} vehicles, num_sims={num_sims}")
            compiled: dict[DuckConfig, CompiledVehicle] = {}
            for c in configs:
                if not isinstance(c, DuckConfig):
                    raise ValueError(f"configs must hold DuckConfigs, got {type(c).__name__}")
                if c not in compiled:
                    compiled[c] = compile_vehicle(c)
            self.vehicles = [compiled[c] for c in configs]
            check_same_structure(list(compiled.values()))
            vehicle = self.vehicles[0]
        self.vehicle = vehicle if vehicle is not None else compile_vehicle(config)
        if configs is None:
            self.vehicles = [self.vehicle] * int(num_sims)
        self.config, self.model = self.vehicle.config, self.vehicle.model
        self.index, self.tables = self.vehicle.index, self.vehicle.tables
        self.num_sims = int(num_sims)
        self.datas = [mujoco.MjData(v.model) for v in self.vehicles]
        mixed = None if configs is None else [(v.model, v.tables, v.travel)
                                               for v in self.vehicles]
        self.stepper = make_stepper(self.model, self.index, self.tables, self.datas,
                                    int(num_threads), backend, travel=self.vehicle.travel,
                                    parameters=default_rows(self.num_sims, self.config.current),
                                    vehicles=mixed)
        self.outputs: StepOutputs = self.stepper.outputs
        for i in range(self.num_sims):
            self.reset(i)

    @property
    def backend(self) -> str:
        """``"c"`` or ``"numpy"``."""
        return self.stepper.backend

    @property
    def hydro_fresh(self) -> np.ndarray:
        """Bool per simulation: a substep has run since its reset and it has not
        diverged, so its hydrodynamic state in ``outputs`` is meaningful."""
        return self.stepper.fresh

    @property
    def diverged(self) -> np.ndarray:
        """Bool per simulation: it diverged and is no longer stepped until :meth:`reset`."""
        return self.outputs.status.astype(bool)

    def rest_qpos(self) -> np.ndarray:
        """See :meth:`DuckSim.rest_qpos`."""
        return self.vehicle.rest_qpos.copy()

    def reset(self, i: int, qpos: np.ndarray | None = None, qvel: np.ndarray | None = None):
        """Reset simulation ``i`` as :meth:`DuckSim.reset` does."""
        self.stepper.reset(i, self.rest_qpos() if qpos is None else qpos, qvel)

    def advance(self, ids: np.ndarray | None, substeps: int,
                ctrl: np.ndarray | None = None) -> None:
        """Advance simulations ``ids`` (default all) by ``substeps`` physics steps, with
        controls ``ctrl`` (num_sims, nu) if given. A simulation that diverges is flagged in
        ``outputs.status`` and skipped from then on, instead of raising."""
        self.stepper.advance(ids, substeps, ctrl)

    def hydro_state(self, ids: np.ndarray) -> HydroState:
        """Hydrodynamic state (copies) of the last substep of simulations ``ids``."""
        return self.outputs.hydro_state(ids)
