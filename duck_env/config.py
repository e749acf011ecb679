"""Validated, frozen configuration of the duck-foot vehicle.

Every physical quantity is in SI units (m, kg, s, rad, N, N·m). The source paper
(TELKOMNIKA 11(8):4735-4741, 2013) publishes no dimensions, so the defaults describe a
plausible small vehicle; each field's docstring says where its default comes from.

Construct with keyword overrides, e.g. ``DuckConfig(rho=1025.0)`` or
``dataclasses.replace(cfg, hull=dataclasses.replace(cfg.hull, length=0.6))``.
Invalid values raise :class:`ValueError` naming the field and its allowed range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

FIN_MODES = ("passive", "locked_open", "locked_closed")


def _check_range(
    owner: str,
    name: str,
    value: float,
    low: float = -math.inf,
    high: float = math.inf,
    *,
    low_open: bool = False,
    high_open: bool = False,
    allow_inf: bool = False,
) -> None:
    """Raise ``ValueError`` unless ``low <= value <= high`` (open ends if requested)."""
    label = f"{owner}.{name}" if owner else name
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{label} must be a real number, got {value!r}")
    if math.isnan(value) or (math.isinf(value) and not allow_inf):
        raise ValueError(f"{label} must be finite, got {value!r}")
    lo_ok = value > low if low_open else value >= low
    hi_ok = value < high if high_open else value <= high
    if not (lo_ok and hi_ok):
        lb = "(" if low_open else "["
        hb = ")" if high_open or math.isinf(high) else "]"
        raise ValueError(f"{label}={value!r} is outside the allowed range {lb}{low}, {high}{hb}")


def _check_positive(owner: str, cfg: object, skip: tuple[str, ...] = ()) -> None:
    """Every float field of ``cfg`` except ``skip`` must be finite and > 0."""
    for f in fields(cfg):  # type: ignore[arg-type]
        value = getattr(cfg, f.name)
        if f.name not in skip and isinstance(value, (int, float)) and value is not None:
            _check_range(owner, f.name, value, 0.0, low_open=True)


@dataclass(frozen=True)
class HullConfig:
    """Slender cylindrical hull, axis along body x (forward)."""

    length: float = 0.50
    """Hull length (m). Issue spec: a small vehicle of 0.4-0.6 m."""
    diameter: float = 0.12
    """Hull diameter (m); L/D ~ 4, typical of small AUV prototypes."""
    mass: float | None = None
    """Hull mass (kg). ``None``: chosen so the whole vehicle is neutrally buoyant
    (weight = buoyancy, the paper's eq. 4)."""
    buoyancy_offset: float = 0.02
    """Height of the centre of buoyancy above the hull's centre of mass (m). Gives a
    righting moment m·g·offset·sin(tilt); 1-3 cm is usual for small AUVs."""
    drag_coefficient_axial: float = 0.2
    """C_D along the axis, on the frontal area πD²/4; 0.1-0.3 for a streamlined slender
    body including skin friction (Hoerner, Fluid-Dynamic Drag, 1965)."""
    drag_coefficient_cross: float = 1.0
    """C_D in cross-flow, on the projected area D·L; circular cylinder ≈ 1.0-1.2."""
    added_mass_coefficient_axial: float = 0.08
    """Axial added mass as a fraction of the displaced mass ρV; a prolate spheroid of
    L/D = 4 has k1 = 0.082 (Lamb, Hydrodynamics, §373)."""
    added_mass_coefficient_cross: float = 1.0
    """C_a in cross-flow per unit length, times ρπD²/4; circular cylinder C_a = 1
    (potential flow). Strip integration gives pitch and yaw added inertia too."""

    def __post_init__(self) -> None:
        _check_positive("hull", self, skip=("buoyancy_offset",))
        if self.mass is not None:
            _check_range("hull", "mass", self.mass, 0.0, low_open=True)
        _check_range("hull", "buoyancy_offset", self.buoyancy_offset, 0.0, self.diameter / 2)

    @property
    def volume(self) -> float:
        """Displaced volume (m³)."""
        return math.pi * self.diameter**2 / 4 * self.length


@dataclass(frozen=True)
class MechanismConfig:
    """One propulsion mechanism (the left and right ones are mirror images).

    A servo turns a swaying shaft about a lateral (y) hinge under the hull; two fins
    hinged along the shaft open passively on the power stroke and fold on recovery.
    """

    mount_x: float = -0.18
    """Shaft hinge position along the hull axis from the hull centre (m): near the stern."""
    mount_y: float = 0.09
    """Lateral distance of each shaft hinge from the hull's centre line (m)."""
    shaft_length: float = 0.16
    """Swaying shaft length below its hinge (m)."""
    shaft_diameter: float = 0.008
    """Shaft rod diameter (m)."""
    shaft_mass: float = 0.022
    """Shaft mass (kg): an 8 mm aluminium rod of 16 cm (ρ = 2700 kg/m³)."""
    shaft_drag_coefficient: float = 1.1
    """C_D of the shaft in cross-flow on D·L (circular cylinder, Re ~ 1e3-1e5)."""
    shaft_range: float = math.radians(100.0)
    """Hard end stop of the shaft, ± this angle (rad). The paper swings ±60°."""
    servo_armature: float = 5e-3
    """Servo rotor inertia reflected to the shaft, J_rotor·N² (kg·m²): a coreless rotor of
    ~1e-7 kg·m² behind a ~225:1 gear train (15,000 rpm motor, 0.15 s/60° output)."""
    shaft_damping: float = 0.005
    """Viscous friction of the servo gear train on the shaft (N·m·s/rad)."""
    torque_limit: float = 2.94
    """Servo stall torque (N·m): Savöx SW-1210SG waterproof servo, 30 kg·cm at 7.4 V.
    Action ±1 maps to ± this torque."""
    no_load_speed: float = math.inf
    """Servo no-load speed (rad/s). ``inf``: an ideal torque source. A finite value
    gives a DC-motor torque-speed line τ = τ_max·(u − ω/ω0); the SW-1210SG is rated
    0.15 s/60° (≈ 7 rad/s), too slow for the paper's t0 = 1 s drive, hence the default."""
    fin_chord: float = 0.04
    """Fin width from its hinge to its free edge (m): the scouting prototype's 4 cm."""
    fin_span: float = 0.10
    """Fin length along the shaft (m): the scouting prototype's 10 cm."""
    fin_root: float = 0.05
    """Distance from the shaft hinge down to the fins' upper edge (m)."""
    fin_thickness: float = 0.003
    """Fin plate thickness (m): 3 mm plastic; sets the fin's buoyancy volume."""
    fin_drag_coefficient: float = 1.2
    """C_D of a fin normal to the flow, on its own area; flat plate of aspect ratio
    1-3: 1.17-1.28 (Hoerner 1965)."""
    fin_added_mass_coefficient: float = 1.0
    """Multiplier on the 2-D strip added mass ρπc²/4 per unit span (and ρπc⁴/128
    rotational). 1.0 = potential-flow thin plate; interaction between the two fins of a
    pair is neglected."""
    fin_hinge_damping: float = 1e-4
    """Viscous friction of the fin hinges and gears (N·m·s/rad)."""
    fin_lift_slope: float = 0.0
    """Circulatory lift-curve slope of a fin (1/rad); opt-in. 0 (default): pure Morison,
    as in the paper. Thin-airfoil theory gives 2π; a plate of aspect ratio A about
    2π/(1 + 2/A) ≈ 3.5 for 10 × 4 cm. Each strip then feels the normal force
    -½ρ·a·c·s·|v_t|·v_n (v_t chordwise, v_n normal: ∝ sin 2α, zero broadside) at
    mid-chord; with the Munk couple of the added mass its centre of pressure is the
    quarter chord, which keeps a trailing fin folded (see tests/test_lift.py)."""

    def __post_init__(self) -> None:
        _check_positive("mechanism", self, skip=("mount_x", "no_load_speed", "fin_lift_slope"))
        _check_range("mechanism", "fin_lift_slope", self.fin_lift_slope, 0.0, 4 * math.pi)
        _check_range("mechanism", "mount_x", self.mount_x, -1.0, 1.0)
        _check_range("mechanism", "shaft_range", self.shaft_range, 0.0, math.pi, low_open=True)
        _check_range(
            "mechanism", "no_load_speed", self.no_load_speed, 0.0, low_open=True, allow_inf=True
        )
        _check_range(
            "mechanism",
            "fin_root",
            self.fin_root,
            0.0,
            self.shaft_length - self.fin_span,
        )


@dataclass(frozen=True)
class StopConfig:
    """The fins' two stops: the limit bar (fully open) and the buffer block (folded).

    Each stop is a MuJoCo joint limit; ``*_timeconst`` and ``*_dampratio`` are its
    ``solref`` (s, dimensionless). MuJoCo keeps a time constant ≥ 2 × timestep.
    """

    open_angle: float = math.pi / 2
    """Fin angle at the limit bar (rad): π/2, the fins coplanar and normal to the stroke."""
    buffer_angle: float = math.radians(10.0)
    """Fin angle at the buffer block (rad): slightly open (≈10°) so water can catch the
    fins; an exactly edge-on fin feels no opening torque."""
    bar_timeconst: float = 0.01
    """Limit bar stiffness as a solref time constant (s): a stiff metal bar."""
    bar_dampratio: float = 1.0
    """Limit bar damping ratio (1 = critical)."""
    buffer_timeconst: float = 0.02
    """Buffer block stiffness as a solref time constant (s): softer rubber block."""
    buffer_dampratio: float = 1.0
    """Buffer block damping ratio."""
    gear_timeconst: float = 0.01
    """Gear coupling of the two fins (joint equality) solref time constant (s)."""

    def __post_init__(self) -> None:
        _check_positive("stops", self)
        _check_range("stops", "open_angle", self.open_angle, 0.0, math.pi / 2, low_open=True)
        _check_range(
            "stops", "buffer_angle", self.buffer_angle, 0.0, self.open_angle, high_open=True
        )


@dataclass(frozen=True)
class DuckConfig:
    """Complete description of the duck-foot vehicle and its simulation."""

    rho: float = 1000.0
    """Water density (kg/m³): fresh water (sea water ≈ 1025)."""
    fin_mass: float = 0.015
    """Mass of each fin (kg): 4 × 10 cm × 3 mm of PLA (1240 kg/m³)."""
    hull_fixed: bool = False
    """Clamp the hull to the world (a bollard-pull rig) instead of a free joint."""
    fin_mode: str = "passive"
    """``"passive"``: the fins swing freely between their stops; ``"locked_open"`` /
    ``"locked_closed"``: held at the limit bar / buffer block."""
    gravity: float = 9.81
    """Gravitational acceleration (m/s²)."""
    timestep: float = 0.005
    """Physics time step (s), chosen by the convergence study (``tests/test_convergence.py``,
    ``scripts/convergence_study.py``): halving it to 2.5 ms changes the 30-s distance of
    the paper's drive by +1.65% (t0 = 1 s) and +1.23% (t0 = 2 s). Finer steps converge
    at first order towards values ~3% above (t0 = 1 s) and ~6% below (t0 = 2 s) those
    at 5 ms; 5 ms is the largest step that passes and keeps ≥ 2,000 env steps/s."""
    hull: HullConfig = field(default_factory=HullConfig)
    mechanism: MechanismConfig = field(default_factory=MechanismConfig)
    stops: StopConfig = field(default_factory=StopConfig)

    def __post_init__(self) -> None:
        _check_range("", "rho", self.rho, 0.0, low_open=True)
        _check_range("", "fin_mass", self.fin_mass, 0.0, low_open=True)
        _check_range("", "gravity", self.gravity, 0.0)
        _check_range("", "timestep", self.timestep, 0.0, 0.05, low_open=True)
        if not isinstance(self.hull_fixed, bool):
            raise ValueError(f"hull_fixed must be a bool, got {self.hull_fixed!r}")
        if self.fin_mode not in FIN_MODES:
            raise ValueError(f"fin_mode={self.fin_mode!r} is not one of {FIN_MODES}")
        for name, kind in (("hull", HullConfig), ("mechanism", MechanismConfig),
                           ("stops", StopConfig)):
            if not isinstance(getattr(self, name), kind):
                raise ValueError(f"{name} must be a {kind.__name__}")
        if self.stops.gear_timeconst < 2 * self.timestep:
            raise ValueError(
                f"stops.gear_timeconst={self.stops.gear_timeconst} must be >= 2 * timestep "
                f"({2 * self.timestep}); MuJoCo would soften it silently"
            )
        _ = self.hull_mass  # raises if neutral buoyancy is impossible

    # Derived quantities -------------------------------------------------------------
    @property
    def fin_volume(self) -> float:
        """Displaced volume of one fin (m³)."""
        m = self.mechanism
        return m.fin_chord * m.fin_span * m.fin_thickness

    @property
    def shaft_volume(self) -> float:
        """Displaced volume of one shaft (m³)."""
        m = self.mechanism
        return math.pi * m.shaft_diameter**2 / 4 * m.shaft_length

    @property
    def displaced_volume(self) -> float:
        """Total displaced volume of the vehicle (m³)."""
        return self.hull.volume + 2 * self.shaft_volume + 4 * self.fin_volume

    @property
    def hull_mass(self) -> float:
        """Hull mass (kg): ``hull.mass`` or, if ``None``, the neutrally buoyant value."""
        if self.hull.mass is not None:
            return self.hull.mass
        mass = self.rho * self.displaced_volume - 2 * self.mechanism.shaft_mass - 4 * self.fin_mass
        if mass <= 0:
            raise ValueError(
                "hull.mass=None asks for neutral buoyancy, but the shafts and fins already "
                f"outweigh the displaced water (hull mass would be {mass:.4g} kg); lower "
                "fin_mass / mechanism.shaft_mass or set hull.mass"
            )
        return mass

    @property
    def total_mass(self) -> float:
        """Mass of the whole vehicle (kg)."""
        return self.hull_mass + 2 * self.mechanism.shaft_mass + 4 * self.fin_mass
