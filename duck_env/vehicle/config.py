"""Validated, frozen configuration of the duck-foot vehicle.

Every physical quantity is in SI units (m, kg, s, rad, N, N·m). The source paper
(TELKOMNIKA 11(8):4735-4741, 2013) publishes no dimensions, so the defaults describe a
plausible small vehicle; each field's docstring says where its default comes from.

Construct with keyword overrides, e.g. ``DuckConfig(rho=1025.0)`` or
``dataclasses.replace(cfg, hull=dataclasses.replace(cfg.hull, length=0.6))``.
Invalid values raise :class:`ValueError` naming the field and its allowed range.

``DuckConfig()`` is the buildable vehicle of ``DuckSwim-v1``: a real servo's torque-speed
envelope, fins modelled as hinged plates (circulation at the quarter chord, stall, the
pair's shared added mass), stops that hold. ``DuckConfig.v0()`` is the vehicle of
``DuckSwim-v0``, kept bit for bit (an ideal torque source and isolated Morison strips).
``DuckConfig.v2()`` is the vehicle of ``DuckSwim-v2``: v1's, with the fin's plate law
fitted to measured aspect-ratio-2 plates (:data:`AR2_FITTED_PLATE_LAW`).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass, field, fields

import numpy as np

from duck_env.vehicle.parameters import check_current

FIN_MODES = ("passive", "locked_open", "locked_closed")
FIN_MODELS = ("plate", "isolated_strips")
STALL_LAWS = ("cap", "viterna")
# The plate law fitted to Pelletier & Mueller's AR-2 flat plate (Re 1.4e5; J. Aircraft
# 37:825, 2000), DuckSwim-v2's (MechanismConfig fields): the attached lift slope fitted at
# 10° and 15°, then Viterna & Corrigan's post-stall law from the stall angle fitted at 20°
# and 25° (scripts/model_variants.py fits both; tests/test_post_stall.py checks these are
# its fits). v1's finite-span slope 3.49/rad with the broadside cap from 19° is 25-61 %
# above that plate at 10-25°; this law is within 5.6 % (docs/validation.md).
AR2_FITTED_PLATE_LAW = {"fin_lift_slope": 2.63, "fin_stall_law": "viterna",
                        "fin_stall_angle": 16.0}

# Savöx SW-1212SG waterproof coreless servo, manufacturer's rating at 7.4 V: 25 kg·cm,
# 0.09 s/60°.
SERVO_STALL_TORQUE = 25.0 * 0.0980665  # N·m
SERVO_NO_LOAD_SPEED = (math.pi / 3) / 0.09  # rad/s
SERVO_RATED_VOLTAGE = 7.4  # V: the supply the ratings are given at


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


def _coerce_fields(owner: str, cfg: object) -> None:
    """Check each field's type against its annotation and store numbers as Python floats
    (NumPy scalars included), so every range check sees a float: ``ValueError`` naming
    the field otherwise (a string, ``None`` or a list where a number belongs)."""
    for f in fields(cfg):  # type: ignore[arg-type]
        value, label = getattr(cfg, f.name), f"{owner}.{f.name}" if owner else f.name
        kind = str(f.type)
        if kind in ("float", "float | None"):
            if value is None and kind == "float | None":
                continue
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
                allowed = "a real number or None" if "None" in kind else "a real number"
                raise ValueError(f"{label} must be {allowed}, got {value!r}")
            object.__setattr__(cfg, f.name, float(value))
        elif kind == "bool":
            if not isinstance(value, (bool, np.bool_)):
                raise ValueError(f"{label} must be True or False, got {value!r}")
            object.__setattr__(cfg, f.name, bool(value))
        elif kind == "tuple[float, float, float]":
            object.__setattr__(cfg, f.name, check_current(value, label))
        elif kind == "str" and not isinstance(value, str):
            raise ValueError(f"{label} must be a string, got {value!r}")
        elif kind in ("HullConfig", "MechanismConfig", "StopConfig") and \
                type(value).__name__ != kind:
            raise ValueError(f"{label} must be a {kind}, got {type(value).__name__}")


# Bound of every positive quantity in its SI unit: far beyond any vehicle this models, and
# small enough that no derived quantity (volumes, inertias) overflows.
MAX_MAGNITUDE = 1e6


# Smallest part a vehicle of this kind is built from: 1 mm, 1 mg (MuJoCo refuses bodies
# whose inertia underflows, and such parts are not a vehicle).
MIN_SIZE, MIN_MASS = 1e-3, 1e-6


def _check_parts(owner: str, cfg: object, sizes: tuple[str, ...], masses: tuple[str, ...]):
    """Dimensions ``sizes`` (m) at least :data:`MIN_SIZE`, ``masses`` (kg) at least
    :data:`MIN_MASS` (``None`` skipped)."""
    for names, low, unit in ((sizes, MIN_SIZE, "m"), (masses, MIN_MASS, "kg")):
        for name in names:
            value = getattr(cfg, name)
            if value is not None and value < low:
                raise ValueError(f"{owner}.{name}={value!r} {unit} is below the smallest "
                                 f"part this models ({low} {unit})")


def _check_positive(owner: str, cfg: object, skip: tuple[str, ...] = ()) -> None:
    """Every float field of ``cfg`` except ``skip`` must be finite, > 0 and at most
    :data:`MAX_MAGNITUDE`."""
    for f in fields(cfg):  # type: ignore[arg-type]
        value = getattr(cfg, f.name)
        if f.name not in skip and isinstance(value, (int, float)) and value is not None:
            _check_range(owner, f.name, value, 0.0, MAX_MAGNITUDE, low_open=True)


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
        _coerce_fields("hull", self)
        _check_positive("hull", self, skip=("buoyancy_offset",))
        if self.mass is not None:
            _check_range("hull", "mass", self.mass, 0.0, MAX_MAGNITUDE, low_open=True)
        _check_parts("hull", self, ("length", "diameter"), ("mass",))
        if not self.diameter < self.length:  # the hull is a capsule along its axis
            raise ValueError(f"hull.diameter={self.diameter!r} must be smaller than "
                             f"hull.length={self.length!r}")
        if not 0.0 <= self.buoyancy_offset <= self.diameter / 2:
            raise ValueError(f"hull.buoyancy_offset={self.buoyancy_offset!r} is outside the "
                             f"allowed range [0, hull.diameter / 2 = {self.diameter / 2}]")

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
    shaft_range: float = math.radians(90.0)
    """Hard end stop of the shaft, ± this angle (rad). The paper swings ±60°. 90° keeps
    every point of an open fin (even 3° past its bar) at least 5 mm off the hull with the
    shaft 3° past its stop (``duck_env.vehicle.clearance.shaft_range_clearing_hull`` gives 96° for
    that); v0's 100° let the inner fin reach into the hull."""
    servo_armature: float = 1.8e-3
    """Servo rotor inertia reflected to the shaft, J_rotor·N² (kg·m²): a coreless rotor of
    ~1e-7 kg·m² (a 16-mm coreless motor) behind a ~135:1 gear train (a 15,000 rpm motor
    at the SW-1212SG's 11.6 rad/s output)."""
    shaft_damping: float = 0.005
    """Viscous friction of the servo gear train on the shaft (N·m·s/rad)."""
    torque_limit: float = SERVO_STALL_TORQUE
    """Servo stall torque (N·m): Savöx SW-1212SG waterproof (IP67) coreless servo,
    25 kg·cm at 7.4 V. Action ±1 maps to ± this torque; the output torque is clamped to
    ± this whatever the shaft does (the drive's current limit)."""
    no_load_speed: float = SERVO_NO_LOAD_SPEED
    """Servo no-load speed (rad/s): the SW-1212SG's 0.09 s/60° at 7.4 V (11.6 rad/s).
    The output torque is the DC-motor line τ = τ_s·(u − ω/ω0) clamped to ±τ_s; its peak
    mechanical power is τ_s·ω0/4 (7.1 W). Chosen over the slower SW-1210SG (0.15 s/60°,
    7 rad/s) because the paper's t0 = 1 s drive needs 6.6 rad/s, where that servo has
    almost no torque left. ``inf``: an ideal torque source (``DuckSwim-v0``)."""
    travel_limit_deceleration: float | None = 300.0
    """Soft travel limit of the servo drive (rad/s²), as servo drives have: near an end
    stop the drive lets the shaft move towards it no faster than √(2·a·d), d the travel
    left (rad), so a shaft driven at full command comes to rest at the stop instead of
    knocking into it (without it, v1's gaits hit the stop at ~10 rad/s with 9-10 × the
    stall torque through the gear train). A speed loop of gain ``travel_limit_gain`` does
    it by capping the command: u ≤ (τ_s·ω/ω0 + K·(√(2ad) − ω))/τ_s towards the + stop,
    the mirror image towards the − stop; away from the stops (for full command, beyond
    ~16° of them) the command passes unchanged, so the paper's ±60° drive never
    meets it. 300 rad/s² is a third of what the stalled servo can decelerate the open fin
    pair at (τ_s / 2.8e-3 kg·m²). ``None``: no soft limit (v0)."""
    travel_limit_time: float = 0.005
    """Within the last a·T²/2 of travel the speed limit of the soft travel limit goes to 0
    linearly, as d/T (T in s): ω_max = √(2ad + (aT)²) − aT. It keeps the law smooth
    at the stop, where √(2ad) has an infinite slope that turns rounding into chaos."""
    travel_limit_gain: float = 1.9
    """Speed-loop gain K of the soft travel limit (N·m per rad/s): 1.9 ≈ 9·τ_s/ω0, which
    settles the shaft's speed in ~1.3 ms (≈ (armature + fins) / K), one physics step;
    much larger gains ring at the 1.25-ms step."""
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
    fin_added_mass_coefficient: float = 0.80
    """Added-mass coefficient C_A of one isolated fin, on the 2-D strip value ρπc²/4 per
    unit span (and ρπc⁴/128 rotational): a rectangular plate of span/chord 2.5 has
    C_A = 0.801 of the strip value (DNV-RP-H103, 2011, Table A-2; 1.0 = infinite span,
    potential-flow thin plate, Newman, Marine Hydrodynamics, 1977, §4.13, as in v0).
    ``fin_model="plate"`` then scales it by the pair factor
    (``fin_pair_added_mass_folded`` … ``_open``)."""
    fin_hinge_damping: float = 1e-4
    """Viscous friction of the fin hinges and gears (N·m·s/rad)."""
    fin_model: str = "plate"
    """How water loads a fin. ``"plate"`` (v1): a hinged flat plate with its aerodynamic
    centre at the quarter chord, the quasi-steady model of thin-airfoil theory (in 2-D,
    Theodorsen's steady moment is the circulation's at the quarter chord): the
    circulatory normal force acts at the quarter chord from the leading edge (whichever
    edge meets the flow) and, while there is circulation (lift slope > 0), the added
    mass's steady chordwise Munk couple, which that placement stands for, is removed, so
    a plate hinged at its leading edge trails whatever its added mass; the normal force
    (drag plus circulation) never exceeds a broadside plate's ½ρC_D·A·|v|² (stall, by
    default: ``fin_stall_law``;
    Hoerner, Fluid-Dynamic Lift, 1985, ch. 3), so past stall the centre of pressure moves
    aft towards mid-chord; and the two fins of a pair share their flow (``fin_pair_*``).
    Left out by default: the pitch-rate (Theodorsen's θ̇) circulation
    (``fin_rotational_circulation``), the wake's lag (Wagner, ``fin_wagner_lag``),
    coefficients set by the stroke's Keulegan–Carpenter number (``fin_keulegan_carpenter``).
    ``"isolated_strips"`` (v0): each fin an isolated Morison strip, circulation (if any)
    at mid-chord beside the full Munk couple."""
    fin_rotational_circulation: bool = False
    """Rotational circulation, off by default (v1 as released): the circulation of a
    plate pitching about its hinge at rate θ̇ is set by the normal velocity at its
    three-quarter chord from the leading edge (thin-airfoil theory's rear neutral point;
    Sane & Dickinson, J. Exp. Biol. 205:1087, 2002: C_rot = π(3/4 − x̂₀) for a pitch axis
    at x̂₀ chords), not at mid-chord: each point's circulatory velocity gains θ̇·(x_¾ − x).
    The drag part and the stall cap are as without it. ``fin_model="plate"`` only; no
    effect without circulation (lift slope 0)."""
    fin_wagner_lag: bool = False
    """The wake's lag on the circulation (Wagner), off by default (v1 as released): each
    plate point's circulatory normal velocity follows the quasi-steady one through R. T.
    Jones's two-term approximation of Wagner's function, Φ(s) = 1 − 0.165e^(−0.0455s) −
    0.335e^(−0.3s) of the reduced time s = 2Ut/c (U the point's speed through the water):
    half the circulation at once after a change, 0.879 of it after 10 semichords. Two
    states per point, reset with the vehicle. The drag part and the stall cap are as
    without it. ``fin_model="plate"`` only; no effect without circulation."""
    fin_keulegan_carpenter: bool = False
    """Drag and inertia coefficients set by the stroke's Keulegan–Carpenter number, off by
    default (v1 as released). Each plate point keeps its normal displacement since its
    half-stroke began and the extreme it reached; once it has come back from the extreme
    by more than the excursion of KC 1.7 (smaller wiggles are jitter on a stroke, not
    strokes), the half-stroke's excursion E is kept and the next one begins. KC = πE/w on
    the open pair's width w = 2c, of the longer of the last half-stroke and the one under
    way (so a steady motion's growing excursion brings the steady coefficients back). The
    point's normal drag (and the stall cap) scale by C_D(KC)/1.95 and the fin's added mass
    by C_M(KC), the mean of its points', with Luhar & Nepf's fit to Keulegan & Carpenter's
    plates (J. Fluids Struct. 61:20, 2016; KC clamped to the fit's 1.7-118): C_D = max(10
    KC^(−1/3), 1.95), C_M = min(1 + 0.35 KC^(2/3), 1 + (KC − 18)²/49), the first term 1 +
    0.15 KC^(2/3) from KC 20 on: ratios to the fit's steady drag floor and potential-flow
    inertia, so the 2-D fit's offset from a finite plate stays out (the drag factor is
    1.046 at the fit's end, not 1). The fit is 2-D oscillating flow: an upper bracket for a
    swung fin. Until a point's first half-stroke both factors are 1 (from rest there is no
    wake to stroke back into). The added mass's change enters in momentum form (the
    water's momentum f·g·Sξ changes only as the body answers it), so the vehicle keeps
    its momentum and each change does work instead. Three states per point (in the
    ``wake`` record), reset with the vehicle. ``fin_model="plate"`` only."""
    fin_stall_law: str = "cap"
    """The plate's normal force past its stall. ``"cap"`` (v1): the attached law until it
    reaches a broadside plate's force ½ρC_D·A·|v|², then that force (Hoerner, Fluid-Dynamic
    Lift, 1985, ch. 3), which measured plates of aspect ratio 1-2 do not reach below 25°
    (docs/validation.md). ``"viterna"``: the attached law up to ``fin_stall_angle`` α_s,
    then Viterna & Corrigan's post-stall law (NASA CP-2230, 1982) for a plate whose force
    stays normal to it (Ortiz et al. 2015) and whose C_D at 90° is its broadside one,
    C_D90: C_N/C_D90 = sin α + K cot α, K = sin α_s (r_s − sin α_s)/cos α_s, r_s the
    steady law's C_N/C_D90 just below α_s (the attached law, or 1 past its cap), so the
    two meet there; C_D90 at 90°, passed on the way by a little, as Viterna's curve is
    (0.6 % near 84° for the AR-2-fitted law, 2.2 % from a stall at the cap at 25°). With
    Wagner's lag or rotational circulation the attached part is theirs; past
    α_s the force is quasi-steady, so in a transient it steps at α_s by their lag or pitch
    term (the lag states keep advancing there). ``fin_model="plate"`` only."""
    fin_stall_angle: float = 16.0
    """α_s (degrees, 5-60) where ``fin_stall_law="viterna"`` leaves the attached law: 16°
    fits Pelletier & Mueller's AR-2 plate at 20° and 25° together with the attached slope
    fitted to it below its stall, ``fin_lift_slope=2.63`` (``scripts/model_variants.py``;
    a fitted parameter, 4° below the plate's reported stall); with another slope it is no
    fit. Unused with ``"cap"``."""
    fin_lift_slope: float | None = None
    """Circulatory lift-curve slope a of a fin (1/rad). ``None``: the finite-span value
    2π/(1 + 2/A) with A = span/chord (Anderson, Fundamentals of Aerodynamics, lifting-line
    theory; 3.49 for 10 × 4 cm). Each strip feels the normal force -½ρ·a·c·s·|v_t|·v_n
    (v_t chordwise, v_n normal). 0 turns circulation off (v0's default)."""
    fin_pair_added_mass_open: float = 1.6
    """Factor on each fin's isolated added mass when the pair is open (θ = π/2): the two
    coplanar fins are one plate of twice the chord (8 × 10 cm, span/chord 1.25, C_A = 0.642
    by DNV-RP-H103 Table A-2), whose added mass 0.642·ρπ(2c)²s/4 is 1.6 times the two
    isolated fins' 2 × 0.801·ρπc²s/4 (2-D strips would say 2: added mass ∝ chord²).
    ``fin_model="plate"`` only."""
    fin_pair_added_mass_folded: float = 0.5
    """Factor on each fin's isolated added mass when the pair is folded (θ = 0): the two
    fins lie on each other and move as one plate of chord c, so each carries half of
    ρπc²/4. Between the two, the factor goes as ``folded + (open − folded)·sin²θ``; its
    change with θ enters the equations of motion (Lagrange: -ḟ·S·ξ and ½f'·ξᵀSξ on the
    hinge), so no energy is created. The factor acts on the fin's whole motion, its
    opening about the hinge included, where two stacked plates separating draw water into
    the gap rather than sharing it: a simplification that makes the pair open a little
    too easily from the buffer. ``fin_model="plate"`` only."""
    fin_pair_force_folded: float = 0.5
    """Factor on each fin's normal force (drag and circulation) when the pair is folded:
    two stacked plates shed one wake, so each feels half of one plate's force; it rises
    to 1 as ``folded + (1 − folded)·sin²θ`` to the open, coplanar pair.
    ``fin_model="plate"`` only."""

    def __post_init__(self) -> None:
        _coerce_fields("mechanism", self)
        _check_positive("mechanism", self, skip=(
            "mount_x", "no_load_speed", "fin_lift_slope", "fin_model",
            "travel_limit_deceleration", "fin_rotational_circulation", "fin_wagner_lag",
            "fin_keulegan_carpenter", "fin_stall_law"))
        if self.fin_model not in FIN_MODELS:
            raise ValueError(f"mechanism.fin_model={self.fin_model!r} is not one of {FIN_MODELS}")
        if self.fin_stall_law not in STALL_LAWS:
            raise ValueError(f"mechanism.fin_stall_law={self.fin_stall_law!r} is not one of "
                             f"{STALL_LAWS}")
        _check_range("mechanism", "fin_stall_angle", self.fin_stall_angle, 5.0, 60.0)
        if self.fin_stall_law != "cap" and self.fin_model != "plate":
            raise ValueError(f"mechanism.fin_stall_law={self.fin_stall_law!r} needs "
                             f"fin_model='plate', got fin_model={self.fin_model!r}")
        for name in ("fin_rotational_circulation", "fin_wagner_lag", "fin_keulegan_carpenter"):
            if getattr(self, name) and self.fin_model != "plate":
                raise ValueError(f"mechanism.{name}=True needs fin_model='plate' (the "
                                 f"hinged-plate model), got fin_model={self.fin_model!r}")
        if self.fin_lift_slope is not None:
            _check_range("mechanism", "fin_lift_slope", self.fin_lift_slope, 0.0, 4 * math.pi)
        for name in ("fin_pair_added_mass_open", "fin_pair_added_mass_folded",
                     "fin_pair_force_folded"):
            _check_range("mechanism", name, getattr(self, name), 0.0, 4.0, low_open=True)
        _check_parts("mechanism", self, ("shaft_length", "shaft_diameter", "fin_chord",
                                         "fin_span", "fin_thickness"), ("shaft_mass",))
        _check_range("mechanism", "mount_x", self.mount_x, -1.0, 1.0)
        _check_range("mechanism", "shaft_range", self.shaft_range, 0.0, math.pi, low_open=True)
        _check_range(
            "mechanism", "no_load_speed", self.no_load_speed, 0.0, low_open=True, allow_inf=True
        )
        if self.travel_limit_deceleration is not None:
            _check_range("mechanism", "travel_limit_deceleration",
                         self.travel_limit_deceleration, 0.0, 1e5, low_open=True)
        _check_range("mechanism", "travel_limit_time", self.travel_limit_time, 0.0, 1.0,
                     low_open=True)
        _check_range("mechanism", "travel_limit_gain", self.travel_limit_gain, 0.0, 100.0,
                     low_open=True)
        reach = self.shaft_length - self.fin_span
        if not 0.0 <= self.fin_root <= reach:
            raise ValueError(f"mechanism.fin_root={self.fin_root!r} is outside the allowed range "
                             f"[0, mechanism.shaft_length - mechanism.fin_span = {reach:.6g}]")

    @property
    def lift_slope(self) -> float:
        """The circulatory lift slope in use (1/rad): ``fin_lift_slope`` or, if ``None``,
        2π/(1 + 2/A) with the fin's aspect ratio A = span/chord."""
        if self.fin_lift_slope is not None:
            return self.fin_lift_slope
        return 2 * math.pi / (1 + 2 * self.fin_chord / self.fin_span)


@dataclass(frozen=True)
class StopConfig:
    """The fins' two stops: the limit bar (fully open) and the buffer block (folded).

    Each stop is a MuJoCo joint limit; ``*_timeconst`` and ``*_dampratio`` are its
    ``solref`` (s, dimensionless). MuJoCo keeps a time constant ≥ 2 × timestep.
    """

    open_angle: float = math.pi / 2
    """Fin angle at the limit bar (rad): π/2, the fins coplanar and normal to the stroke."""
    buffer_angle: float = math.radians(15.0)
    """Fin angle at the buffer block (rad): slightly open so water can catch the fins (an
    exactly edge-on fin feels no opening torque, and the opening moment grows with the
    angle). 15° (v0: 10°) opens them early enough in the power stroke to be open for
    half of it with the paper's drive, and still reads as folded (≤ 20°)."""
    bar_timeconst: float = 0.0025
    """Limit bar stiffness as a solref time constant (s): a stiff metal bar, as stiff as
    MuJoCo allows at the default time step (2 × timestep)."""
    bar_dampratio: float = 1.0
    """Limit bar damping ratio (1 = critical)."""
    buffer_timeconst: float = 0.0025
    """Buffer block stiffness as a solref time constant (s): a hard rubber block (2 ×
    timestep; a softer one lets the gait fold the fins through each other)."""
    buffer_dampratio: float = 1.0
    """Buffer block damping ratio."""
    gear_timeconst: float = 0.0025
    """Gear coupling of the two fins (joint equality) solref time constant (s)."""
    shaft_timeconst: float | None = 0.0025
    """Shaft end stop (the servo's mechanical stop at ± ``mechanism.shaft_range``) as a
    solref time constant (s); stiff, with the stops' narrow impedance. ``None``: MuJoCo's
    default soft joint limit (0.02 s, solimp 0.9-0.95), as in ``DuckSwim-v0``."""
    shaft_dampratio: float = 1.0
    """Shaft end stop damping ratio."""

    def __post_init__(self) -> None:
        _coerce_fields("stops", self)
        _check_positive("stops", self)
        _check_range("stops", "open_angle", self.open_angle, 0.0, math.pi / 2, low_open=True)
        if not 0.0 <= self.buffer_angle < self.open_angle:
            raise ValueError(f"stops.buffer_angle={self.buffer_angle!r} is outside the allowed "
                             f"range [0, stops.open_angle = {self.open_angle!r})")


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
    current: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Velocity of the water (m/s, world x, y, z), steady and uniform: the Morison forces
    act on the velocity relative to it (:mod:`duck_env.vehicle.parameters`). Still water by
    default; a vector env can give each vehicle its own (``Stepper.parameters``)."""
    timestep: float = 0.00125
    """Physics time step (s): the largest step at which the stops hold within 3° under
    bang-bang drives and halving it changes 30-s distances by ≤ 2 % (the convergence study,
    ``scripts/convergence_study.py`` and ``tests/test_convergence.py``)."""
    hull: HullConfig = field(default_factory=HullConfig)
    mechanism: MechanismConfig = field(default_factory=MechanismConfig)
    stops: StopConfig = field(default_factory=StopConfig)

    def __post_init__(self) -> None:
        _coerce_fields("", self)
        _check_range("", "rho", self.rho, 0.0, 2e4, low_open=True)  # mercury: 1.35e4
        _check_range("", "fin_mass", self.fin_mass, MIN_MASS, MAX_MAGNITUDE)
        _check_range("", "gravity", self.gravity, 0.0, 100.0)
        _check_range("", "timestep", self.timestep, 1e-5, 0.05)  # 1e-5: 2000 substeps a step
        if not isinstance(self.hull_fixed, bool):
            raise ValueError(f"hull_fixed must be a bool, got {self.hull_fixed!r}")
        if self.fin_mode not in FIN_MODES:
            raise ValueError(f"fin_mode={self.fin_mode!r} is not one of {FIN_MODES}")
        for name, kind in (("hull", HullConfig), ("mechanism", MechanismConfig),
                           ("stops", StopConfig)):
            if not isinstance(getattr(self, name), kind):
                raise ValueError(f"{name} must be a {kind.__name__}")
        for name in ("gear_timeconst", "bar_timeconst", "buffer_timeconst", "shaft_timeconst"):
            value = getattr(self.stops, name)
            if value is not None and value < 2 * self.timestep - 1e-12:
                raise ValueError(
                    f"stops.{name}={value} must be >= 2 * timestep ({2 * self.timestep}); "
                    "MuJoCo would soften it silently"
                )
        _ = self.hull_mass  # raises if neutral buoyancy is impossible

    @classmethod
    def from_dict(cls, values: dict, base: DuckConfig | None = None) -> DuckConfig:
        """A config from a nested dict of fields (``{"rho": 1025, "mechanism":
        {"torque_limit": 2.0}}``, as a YAML file gives), the others ``base``'s (default:
        ``DuckConfig()``'s); ``ValueError`` naming unknown fields."""
        return _from_dict(cls, values, "", base)

    @classmethod
    def v0(cls) -> DuckConfig:
        """The vehicle of ``DuckSwim-v0``, unchanged since its release: an ideal torque
        source of the SW-1210SG's stall torque, fins as isolated Morison strips with no
        circulation, MuJoCo's default soft shaft stop, a 5-ms step. Its fins reopen on
        the recovery stroke and its stops give; kept so v0 results stay reproducible."""
        return cls(
            timestep=0.005,
            mechanism=MechanismConfig(
                servo_armature=5e-3, torque_limit=2.94, no_load_speed=math.inf,
                shaft_range=math.radians(100.0),
                fin_model="isolated_strips", fin_lift_slope=0.0, fin_added_mass_coefficient=1.0,
                fin_pair_added_mass_open=1.0, fin_pair_added_mass_folded=1.0,
                fin_pair_force_folded=1.0, travel_limit_deceleration=None,
            ),
            stops=StopConfig(buffer_angle=math.radians(10.0), bar_timeconst=0.01,
                             buffer_timeconst=0.02, gear_timeconst=0.01, shaft_timeconst=None),
        )

    @classmethod
    def v2(cls) -> DuckConfig:
        """The vehicle of ``DuckSwim-v2``: v1's (``DuckConfig()``) with the fin's plate law
        fitted to measured AR-2 plates, :data:`AR2_FITTED_PLATE_LAW` (an attached lift
        slope of 2.63/rad, Viterna & Corrigan's post-stall force from 16°), in place of
        v1's finite-span slope under a broadside cap, which sits 25-61 % above those
        plates at the 10-25° a fin passes through as it opens and folds."""
        return cls(mechanism=MechanismConfig(**AR2_FITTED_PLATE_LAW))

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
                f"hull.mass=None asks for neutral buoyancy, but at rho={self.rho!r} kg/m³ the "
                f"shafts and fins already outweigh the displaced water (hull mass would be "
                f"{mass:.4g} kg); raise rho, lower fin_mass / mechanism.shaft_mass or set "
                "hull.mass"
            )
        return mass

    @property
    def total_mass(self) -> float:
        """Mass of the whole vehicle (kg)."""
        return self.hull_mass + 2 * self.mechanism.shaft_mass + 4 * self.fin_mass


def _from_dict(cls: type, values: dict, owner: str, base=None):
    if not isinstance(values, dict):
        raise ValueError(f"{owner or 'config'} must be a mapping of fields, got "
                         f"{type(values).__name__}")
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ValueError(f"unknown {cls.__name__} fields: {unknown}")
    nested = {"hull": HullConfig, "mechanism": MechanismConfig, "stops": StopConfig}
    kwargs = {}
    for key, value in values.items():
        if cls is DuckConfig and key in nested and isinstance(value, dict):
            value = _from_dict(nested[key], value, key,
                               None if base is None else getattr(base, key))
        kwargs[key] = value
    return cls(**kwargs) if base is None else dataclasses.replace(base, **kwargs)

