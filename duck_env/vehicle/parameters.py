"""The per-simulation parameter channel: what may differ between the vehicles of one model.

The compiled model (geometry, masses, element tables) is shared by every simulation of a
stepper; what one vehicle may have of its own, per episode, sits in one row of
``Stepper.parameters`` (N, :data:`NUM_PARAMETERS`), which the compiled kernel and the
NumPy path both read at every substep. This module owns the row's layout; the kernel
names its columns too (``DUCK_PARAMETERS`` in ``duck_kernel.c``) and is refused at load
if the two lists differ.

Columns (SI units):

* ``current_x/y/z``: the water's velocity (m/s, world frame), steady and uniform. The
  Morison forces act on the velocity relative to the water; a steady uniform current has
  no pressure gradient, so it exerts no Froude-Krylov force.
* ``density_ratio``: water density over ``DuckConfig.rho``; it scales drag, circulation,
  added mass and buoyancy (not the vehicle's mass, so ≠ 1 makes it float or sink).
* ``drag_scale``: factor on every drag coefficient (C_D).
* ``added_mass_scale``: factor on every added-mass coefficient (C_a), fins' strip masses
  included.
* ``supply_voltage``: the servo supply's voltage over its rating (≤ 1: a battery that
  sags). A DC motor's stall torque and no-load speed both scale with it; its current
  limit (the ±τ_s clamp) does not.
* ``fin_mass_scale``: factor k on each fin's mass and rotational inertia (a denser or
  lighter plate of the same shape; its volume, so its buoyancy, unchanged). The shared
  model keeps the nominal fins; the difference, (k − 1) times each fin's spatial
  inertia, enters as an extra rigid-body term: in the joint-space inertia, with its
  velocity-product (Coriolis) wrench on the absolute motion and its weight
  (:func:`duck_env.physics.hydro.extra_fin_mass_loads`). It moves the vehicle as a model with
  k-times heavier fins would, except that the stops' and gears' softness stays the one
  MuJoCo derived for the nominal fins (``dof_invweight0``); like the water columns it
  takes effect through the water loads, so not with ``hydrodynamics=False``.

The defaults (no current, 1, 1, 1, 1, 1) leave the physics bit for bit as without the
channel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

NAMES = ("current_x", "current_y", "current_z", "density_ratio", "drag_scale",
         "added_mass_scale", "supply_voltage", "fin_mass_scale")
NUM_PARAMETERS = len(NAMES)
CURRENT = slice(0, 3)
DENSITY_RATIO, DRAG_SCALE, ADDED_MASS_SCALE, SUPPLY_VOLTAGE, FIN_MASS_SCALE = 3, 4, 5, 6, 7
MAX_CURRENT = 2.0  # m/s per component: ten times what this vehicle swims


@dataclass(frozen=True)
class SimParameters:
    """One vehicle's row of the channel (see the module docstring for each field).

    Raises ``ValueError`` naming the field and its allowed range.
    """

    current: tuple[float, float, float] = (0.0, 0.0, 0.0)
    density_ratio: float = 1.0
    drag_scale: float = 1.0
    added_mass_scale: float = 1.0
    supply_voltage: float = 1.0
    fin_mass_scale: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "current", check_current(self.current, "current"))
        for name, high in (("density_ratio", 2.0), ("drag_scale", 10.0),
                           ("added_mass_scale", 10.0), ("supply_voltage", 1.0),
                           ("fin_mass_scale", 10.0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
                raise ValueError(f"{name} must be a real number, got {value!r}")
            if not (0.0 < float(value) <= high):
                raise ValueError(f"{name}={value!r} is outside the allowed range (0, {high}]")
            object.__setattr__(self, name, float(value))

    def row(self) -> np.ndarray:
        """The channel row (:data:`NUM_PARAMETERS`,)."""
        return np.array([*self.current, self.density_ratio, self.drag_scale,
                         self.added_mass_scale, self.supply_voltage, self.fin_mass_scale])

    @classmethod
    def from_row(cls, row: np.ndarray) -> SimParameters:
        """The parameters of a channel row."""
        row = np.asarray(row, dtype=np.float64)
        return cls(tuple(row[CURRENT].tolist()), *row[3:].tolist())


def check_current(value, label: str) -> tuple[float, float, float]:
    """``value`` as a 3-tuple of floats (m/s), or ``ValueError`` naming ``label``: each
    component must be finite and within ±:data:`MAX_CURRENT`."""
    try:
        components = tuple(float(v) for v in value)
        wrong_type = any(isinstance(v, (bool, str)) for v in value)
    except (TypeError, ValueError):
        components, wrong_type = (), True
    if wrong_type or len(components) != 3:
        raise ValueError(f"{label} must be 3 real numbers (m/s, world x, y, z), got {value!r}")
    if not all(math.isfinite(v) and abs(v) <= MAX_CURRENT for v in components):
        raise ValueError(f"{label}={value!r}: each component must be finite and in "
                         f"[-{MAX_CURRENT}, {MAX_CURRENT}] m/s")
    return components  # type: ignore[return-value]


def with_horizontal_current(current: tuple[float, float, float], speed: float,
                            heading: float) -> tuple[float, float, float]:
    """``current`` (m/s) plus one of ``speed`` (m/s) flowing towards ``heading`` (rad, from
    world x towards y) in the horizontal plane."""
    return (current[0] + speed * math.cos(heading), current[1] + speed * math.sin(heading),
            current[2])


def default_rows(num_sims: int, current=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Channel rows (num_sims, :data:`NUM_PARAMETERS`) of nominal vehicles in ``current``."""
    return np.tile(SimParameters(current=current).row(), (num_sims, 1))
