"""Published figures the tank compares the fin model with, each with its source and regime.

Transcribed from the project's collection of reference data (figures gathered from the
papers and handbooks named here; nothing is tuned to them). Every value is a
measurement or a handbook figure in its own regime, stated beside it; the tank reports
where the model falls against each and says which regime differs from the env's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from duck_env.vehicle import config


@dataclass(frozen=True)
class Source:
    """A published source: a short key, its citation and the regime its figures hold in."""

    key: str
    citation: str
    regime: str


DNV = Source(
    "DNV-RP-H103", "DNV-RP-H103, *Modelling and Analysis of Marine Operations* (2011)",
    "Table B-2: steady drag at high Reynolds number (Re ≥ 10⁴); Table A-2: potential-flow "
    "added mass of a thin plate moving normal to itself")
HOERNER = Source(
    "Hoerner 1965", "S. F. Hoerner, *Fluid-Dynamic Drag* (1965), normal flat plate",
    "steady, a plate broadside to the stream, C_D against Reynolds number (as digitized in "
    "public code)")
PELLETIER_MUELLER = Source(
    "Pelletier & Mueller 2000",
    "A. Pelletier & T. J. Mueller, *J. Aircraft* 37(5):825 (2000)",
    "steady wind-tunnel plates at Re 1.4 × 10⁵, values rounded to ±0.05")
ORTIZ = Source(
    "Ortiz et al. 2015",
    "X. Ortiz, D. Rival & D. Wood, *Energies* 8:2438 (2015), doi:10.3390/en8042438",
    "steady plates of AR 0.4–9 at Re 6 × 10⁴–2 × 10⁵, α 0–90° (from the abstract)")
LINDENBURG = Source(
    "Lindenburg 2001",
    "C. Lindenburg, *Aerodynamic airfoil coefficients at large angles of attack*, ECN report "
    "ECN-RX--01-004 (2001)",
    "a normal-force model for sections in deep stall (separated flow, α well past the "
    "stall), fitted to measured airfoils and plates, with an aspect-ratio term; a model "
    "of measurements, not a measurement")


def lindenburg_normal(alpha: np.ndarray | float, aspect_ratio: float) -> np.ndarray:
    """Lindenburg's deep-stall normal force over its value at 90°, C_N(α)/C_N(90°) =
    sin α [1/(0.56 + 0.44 sin α) − 0.41(1 − e^(−17/A))]/[1 − 0.41(1 − e^(−17/A))], at
    angles ``alpha`` (rad) for aspect ratio A: 0.67 at 25°, 0.88 at 45° for A = 2.5."""
    s = np.sin(np.asarray(alpha, dtype=float))
    tip = 0.41 * (1.0 - math.exp(-17.0 / aspect_ratio))
    return s * (1.0 / (0.56 + 0.44 * s) - tip) / (1.0 - tip)

# --- normal flat plate, steady -----------------------------------------------------------

# DNV-RP-H103 Table B-2: a rectangular plate normal to the flow, C_D against b/h
DNV_PLATE_DRAG: dict[float, float] = {1.0: 1.16, 5.0: 1.20, 10.0: 1.50, math.inf: 1.90}

# Hoerner's normal plate against Reynolds number (2000–3500 reads 1.2 over that range;
# "≥ 10⁴" reads 1.17, entered at 10⁴)
HOERNER_PLATE_DRAG: dict[float, float] = {
    100.0: 1.5, 1000.0: 1.45, 2000.0: 1.2, 3500.0: 1.2, 6000.0: 1.15, 1.0e4: 1.17,
}

# --- plates at an angle of attack ---------------------------------------------------------

PELLETIER_MUELLER_REYNOLDS = 1.4e5
PELLETIER_MUELLER_ROUNDING = 0.05  # every C_L and C_D is rounded to this
# aspect ratio -> {α (degrees): (C_L, C_D)}
PELLETIER_MUELLER_PLATES: dict[float, dict[float, tuple[float, float]]] = {
    1.0: {10.0: (0.25, 0.06), 15.0: (0.50, 0.15), 20.0: (0.70, 0.28), 25.0: (0.85, 0.42)},
    2.0: {10.0: (0.50, 0.08), 15.0: (0.70, 0.18), 20.0: (0.75, 0.28), 25.0: (0.67, 0.33)},
}
# The plate law fitted to the AR-2 plate, DuckSwim-v2's (defined with the vehicle it sets;
# tests/test_post_stall.py checks it is scripts/model_variants.py's fit)
AR2_FITTED_PLATE_LAW = dict(config.AR2_FITTED_PLATE_LAW)
# "the lower aspect ratio stalls later (about 25–28° against about 20°)": (low, high) in
# degrees; the tabulated angles are 5° apart
PELLETIER_MUELLER_STALL: dict[float, tuple[float, float]] = {1.0: (25.0, 28.0),
                                                             2.0: (20.0, 20.0)}
PELLETIER_MUELLER_SPACING = 5.0  # degrees between the tabulated angles

# Ortiz et al.: drag over lift follows 1/tan α (the resultant stays normal to the plate,
# so the chordwise force is about zero); the normal force fluctuates by 10–20 % in a free
# stream
ORTIZ_FLUCTUATION = (0.10, 0.20)

# --- added mass of a plate moving normal to itself ----------------------------------------

# DNV-RP-H103 Table A-2: m_a = ρ·C_A·(π/4)·a²·b with a the short side; C_A against b/a
DNV_PLATE_ADDED_MASS: dict[float, float] = {
    1.0: 0.579, 1.5: 0.690, 2.0: 0.757, 3.0: 0.830, 4.0: 0.872, 5.0: 0.897, 10.0: 0.947,
    math.inf: 1.000,
}


def normal_force_coefficient(lift: float, drag: float, alpha: float) -> float:
    """C_N = C_L cos α + C_D sin α: the force normal to the plate from the lift and drag
    coefficients at angle of attack ``alpha`` (rad)."""
    return lift * math.cos(alpha) + drag * math.sin(alpha)


def chordwise_force_coefficient(lift: float, drag: float, alpha: float) -> float:
    """C_T = C_D cos α − C_L sin α: the force along the chord, positive downstream, from
    the lift and drag coefficients at angle of attack ``alpha`` (rad)."""
    return drag * math.cos(alpha) - lift * math.sin(alpha)


def rounding_in_plate_axes(alpha: float) -> float:
    """The largest error of C_N or C_T at ``alpha`` (rad) that the ±0.05 rounding of
    Pelletier & Mueller's C_L and C_D allows: 0.05 (cos α + sin α)."""
    return PELLETIER_MUELLER_ROUNDING * (math.cos(alpha) + math.sin(alpha))


def dnv_added_mass(aspect_ratio: float) -> float:
    """DNV Table A-2's C_A at ``aspect_ratio`` b/a (≥ 1), linearly interpolated between
    the table's finite entries (exact at an entry; ``ValueError`` beyond b/a = 10)."""
    table = {k: v for k, v in DNV_PLATE_ADDED_MASS.items() if math.isfinite(k)}
    ratios = np.array(sorted(table))
    if not ratios[0] <= aspect_ratio <= ratios[-1]:
        raise ValueError(f"b/a = {aspect_ratio!r} is outside DNV Table A-2's finite rows "
                         f"[{ratios[0]:g}, {ratios[-1]:g}]")
    return float(np.interp(aspect_ratio, ratios, [table[r] for r in ratios]))


RIBAK = Source(
    "Ribak et al. 2010",
    "G. Ribak, J. G. Swallow & D. R. Jones, *PLoS ONE* 5:e12565 (2010)",
    "diving ducks holding station at 1.5 m depth; a blade-element model of their feet, not "
    "a force measurement; feet larger than the env's fins, strokes faster")
# both feet: work per paddling cycle (J) and mean power (W), mean ± s.d.
RIBAK_WORK_PER_CYCLE = (1.1, 0.2)
RIBAK_POWER = (3.7, 0.5)

WAGNER = Source(
    "Wagner (R. T. Jones)",
    "H. Wagner, *Z. angew. Math. Mech.* 5:17 (1925), in R. T. Jones's approximation, "
    "NACA Report 681 (1940)",
    "the circulatory lift's growth after a step in α, thin aerofoil in attached, inviscid "
    "2-D flow; separated plates build their force within 1-3 chords instead")
# Jones's approximation's published values of Φ(s) at s = 2Ut/c (chords of travel × 2)
WAGNER_TABLE = {0.0: 0.500, 1.0: 0.594, 2.0: 0.666, 5.0: 0.794, 10.0: 0.879, 20.0: 0.933}


def wagner(s: np.ndarray | float) -> np.ndarray:
    """Φ(s) = 1 − 0.165 e^(−0.0455 s) − 0.335 e^(−0.3 s) (Jones), s = 2Ut/c ≥ 0."""
    s = np.asarray(s, dtype=float)
    return 1.0 - 0.165 * np.exp(-0.0455 * s) - 0.335 * np.exp(-0.3 * s)


# --- plates in oscillating flow (the Keulegan–Carpenter dependence) -----------------------

LUHAR_NEPF = Source(
    "Luhar & Nepf 2016",
    "M. Luhar & H. M. Nepf, *J. Fluids Struct.* 61:20 (2016), a fit to Keulegan & "
    "Carpenter (1958) and Sarpkaya & O'Keefe (1996)",
    "2-D rigid plates in planar oscillating flow, 1.7 ≤ KC ≤ 118 (KC = 2πX/b, X the "
    "excursion's amplitude, b the plate's width); an upper bracket for a swung 3-D fin")
LUHAR_NEPF_KC = (1.7, 118.0)  # the fit's range


def luhar_nepf(kc: float) -> tuple[float, float]:
    """(C_D, C_M) of a plate in oscillating flow at Keulegan–Carpenter number ``kc``
    (Luhar & Nepf's fit): C_D = max(10 KC^(−1/3), 1.95); C_M = min(1 + 0.35 KC^(2/3),
    1 + (KC − 18)²/49) below KC 20, min(1 + 0.15 KC^(2/3), ...) from 20 on. C_M is the
    inertia coefficient on ρ(π/4)b² per span (a thin plate displaces nothing, so it is
    the plate's added-mass coefficient: 1 in potential flow). ``ValueError`` outside the
    fit's range."""
    low, high = LUHAR_NEPF_KC
    if not low <= kc <= high:
        raise ValueError(f"kc={kc!r} is outside Luhar & Nepf's fit ({low} <= KC <= {high})")
    drag = max(10.0 * kc ** (-1.0 / 3.0), 1.95)
    first = 1.0 + (0.35 if kc < 20.0 else 0.15) * kc ** (2.0 / 3.0)
    return drag, min(first, 1.0 + (kc - 18.0) ** 2 / 49.0)


# --- a plate started from rest -----------------------------------------------------------

RINGUETTE = Source(
    "Ringuette et al. 2007",
    "Ringuette, Milano & Gharib (2007), *J. Fluid Mech.* 581:453",
    "normal flat plates of AR 2 and 6 accelerated from rest: drag above the steady value "
    "during the acceleration (as the project's reference notes give it; no figure "
    "transcribed)")
GRIFT = Source(
    "Grift et al. 2019",
    "Grift et al. (2019), *J. Fluid Mech.* 866:369",
    "a normal plate of AR 2 accelerated from rest at Re 4-8 × 10⁴: drag above the steady "
    "value during the acceleration (as the project's reference notes give it; no figure "
    "transcribed)")
