"""Geometric clearance between the fins and the hull (kinematics only, no physics).

The model has no contacts (see :mod:`duck_env.vehicle.model`), so nothing stops a fin from
swinging through the hull. This module measures how close the fins come to the hull:

* :func:`fin_grid`: a grid of points on a fin plate's mid-surface, in the fin frame;
* :func:`fin_points` / :func:`fin_points_from_poses`: their world positions, from
  ``MjData`` or from batched body poses;
* :func:`depth_inside_hull`: signed penetration depth of points into the hull capsule;
* :func:`fin_penetration_from_poses`: the depth of every fin point, batched;
* :func:`max_fin_penetration`: the deepest fin point of a ``DuckSim`` at its current state;
* :func:`penetration_map`: the deepest fin point over a grid of shaft and fin angles;
* :func:`shaft_range_clearing_hull`: the largest shaft amplitude that keeps every fin
  point at least a margin away from the hull, whatever the fins' opening angle.

Frames (as built by :func:`duck_env.vehicle.model.build_spec`): the hull is a capsule along its
body x axis, radius ``diameter/2``, whose segment runs from ``x = -(length/2 - diameter/2)``
to ``+(length/2 - diameter/2)``. A fin body's frame has x along the chord, from the hinge
(x = 0) to the free edge (x = chord), y normal to the plate and z along the span with its
origin at mid-span (z in [-span/2, span/2]); the plate is a box centred at (chord/2, 0, 0).

Units: lengths in m, angles in rad. Depths are positive inside the hull and negative
(the clearance, with its sign flipped) outside. Points lie on the mid-surface of the
plates: the plate faces come up to ``fin_thickness/2`` closer to the hull than that.
"""

from __future__ import annotations

import math
from typing import Protocol

import mujoco
import numpy as np

from duck_env.vehicle.config import DuckConfig
from duck_env.vehicle.model import ModelIndex, build_model

DEFAULT_FIN_OVERSHOOT = math.radians(3.0)
"""Default overshoot (rad) of the fins past the limit bar: how far the stiff but soft
stop lets them go beyond ``stops.open_angle`` on a hard stroke."""

# Point grids for the clearance searches: 5 mm spacing on the default 4 x 10 cm fin.
SEARCH_N_CHORD = 9
SEARCH_N_SPAN = 21


class SimLike(Protocol):
    """What :func:`max_fin_penetration` needs of a simulation (e.g. ``duck_env.DuckSim``)."""

    model: mujoco.MjModel
    data: mujoco.MjData
    index: ModelIndex
    config: DuckConfig


def fin_grid(chord: float, span: float, n_chord: int = 5, n_span: int = 5) -> np.ndarray:
    """Points on a fin plate's mid-surface, in the fin body's frame.

    Args:
        chord: fin chord (m), hinge to free edge.
        span: fin span (m), along the shaft.
        n_chord: number of points along the chord (>= 1; 1 puts them on the hinge line).
        n_span: number of points along the span (>= 1; 1 puts them at mid-span).

    Returns:
        (n_chord * n_span, 3) positions (m); point ``i * n_span + j`` is the ``i``-th
        along the chord (x = 0 ... chord) and the ``j``-th along the span
        (z = -span/2 ... span/2), all at y = 0.
    """
    if n_chord < 1 or n_span < 1:
        raise ValueError(f"n_chord and n_span must be >= 1, got {n_chord}, {n_span}")
    x = np.linspace(0.0, chord, n_chord) if n_chord > 1 else np.zeros(1)
    z = np.linspace(-span / 2, span / 2, n_span) if n_span > 1 else np.zeros(1)
    xx, zz = np.meshgrid(x, z, indexing="ij")
    return np.stack([xx.ravel(), np.zeros(xx.size), zz.ravel()], axis=-1)


def _fin_bodies(index: ModelIndex) -> np.ndarray:
    """Body ids (2 sides, 2 fins): ``[[a_left, b_left], [a_right, b_right]]``."""
    return np.stack([np.asarray(index.fin_a_bodies), np.asarray(index.fin_b_bodies)], axis=1)


def _as_matrices(mat: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) from (..., 9) row-major or (..., 3, 3) arrays."""
    mat = np.asarray(mat, dtype=float)
    if mat.shape[-1] == 9:
        return mat.reshape(mat.shape[:-1] + (3, 3))
    if mat.shape[-2:] == (3, 3):
        return mat
    raise ValueError(f"rotation matrices must be (..., 9) or (..., 3, 3), got {mat.shape}")


def fin_points_from_poses(
    xpos: np.ndarray,
    xmat: np.ndarray,
    index: ModelIndex,
    chord: float,
    span: float,
    n_chord: int = 5,
    n_span: int = 5,
) -> np.ndarray:
    """World positions of the fin grid points from body poses (batched).

    Args:
        xpos: body positions (..., nbody, 3) (m), as ``MjData.xpos``.
        xmat: body orientations (..., nbody, 9) row-major, as ``MjData.xmat``, or
            (..., nbody, 3, 3).
        index: address table of the model (only ``fin_a_bodies``, ``fin_b_bodies``).
        chord: fin chord (m).
        span: fin span (m).
        n_chord: points along the chord.
        n_span: points along the span.

    Returns:
        (..., 2 sides (left, right), 2 fins (A, B), n_chord * n_span, 3) world
        positions (m); the point order is that of :func:`fin_grid`.
    """
    xpos = np.asarray(xpos, dtype=float)
    rot = _as_matrices(xmat)
    bodies = _fin_bodies(index)
    local = fin_grid(chord, span, n_chord, n_span)  # (N, 3)
    world = rot[..., bodies, :, :] @ local.T + xpos[..., bodies, :, None]  # (..., 2, 2, 3, N)
    return np.swapaxes(world, -1, -2)


def fin_points(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    index: ModelIndex,
    chord: float,
    span: float,
    n_chord: int = 5,
    n_span: int = 5,
) -> np.ndarray:
    """World positions of the fin grid points from the body poses in ``data``.

    Uses ``data.xpos`` and ``data.xmat`` as they stand: they must be current (after
    ``mj_kinematics`` or ``mj_forward``).

    Args:
        model: the compiled duck model (checked against ``data``).
        data: its data, with current kinematics.
        index: the model's address table.
        chord: fin chord (m).
        span: fin span (m).
        n_chord: points along the chord.
        n_span: points along the span.

    Returns:
        (2 sides, 2 fins, n_chord * n_span, 3) world positions (m); see
        :func:`fin_points_from_poses`.
    """
    if data.xpos.shape[0] != model.nbody:
        raise ValueError(f"data has {data.xpos.shape[0]} bodies, model {model.nbody}")
    return fin_points_from_poses(data.xpos, data.xmat, index, chord, span, n_chord, n_span)


def _capsule_depth(local: np.ndarray, length: float, diameter: float) -> np.ndarray:
    """Depth into the hull capsule of points given in the hull frame, coordinates on axis
    ``-2`` (..., 3, N) -> (..., N)."""
    half_segment = abs(length / 2 - diameter / 2)
    axial = np.maximum(np.abs(local[..., 0, :]) - half_segment, 0.0)
    distance = np.sqrt(axial**2 + local[..., 1, :] ** 2 + local[..., 2, :] ** 2)
    return diameter / 2 - distance


def depth_inside_hull(
    points_world: np.ndarray,
    hull_pos: np.ndarray,
    hull_mat: np.ndarray,
    length: float,
    diameter: float,
) -> np.ndarray:
    """Signed penetration depth of points into the hull capsule (vectorized).

    The depth is ``diameter/2 - distance(point, axis segment)``, the segment running
    from ``x = -(length/2 - diameter/2)`` to ``+(length/2 - diameter/2)`` of the hull
    frame: positive inside the hull (the distance to the surface), negative outside
    (minus the clearance).

    Args:
        points_world: points (..., 3) (m), world frame.
        hull_pos: hull body position (3,) or (..., 3) (m), broadcastable against the
            leading axes of ``points_world``.
        hull_mat: hull body orientation (9,) row-major or (3, 3), or batched (..., 9) /
            (..., 3, 3), broadcastable likewise.
        length: hull length (m), tip to tip.
        diameter: hull diameter (m).

    Returns:
        Depth (...) (m), one per point.
    """
    offset = np.asarray(points_world, dtype=float) - np.asarray(hull_pos, dtype=float)
    rot = _as_matrices(hull_mat)
    local = np.swapaxes(rot, -1, -2) @ offset[..., None]  # R^T (p - p_hull): (..., 3, 1)
    return _capsule_depth(local, length, diameter)[..., 0]


def fin_penetration_from_poses(
    xpos: np.ndarray,
    xmat: np.ndarray,
    index: ModelIndex,
    config: DuckConfig,
    n_chord: int = SEARCH_N_CHORD,
    n_span: int = SEARCH_N_SPAN,
) -> np.ndarray:
    """Penetration depth of every fin grid point into the hull, from body poses (batched).

    Same as :func:`depth_inside_hull` of :func:`fin_points_from_poses`, computed in the
    hull frame (one product per fin instead of two per point).

    Args:
        xpos: body positions (..., nbody, 3) (m).
        xmat: body orientations (..., nbody, 9) or (..., nbody, 3, 3).
        index: the model's address table.
        config: the vehicle (fin and hull dimensions).
        n_chord: points along the chord.
        n_span: points along the span.

    Returns:
        (..., 2 sides, 2 fins, n_chord * n_span) depths (m); > 0 inside the hull.
    """
    mech, hull = config.mechanism, config.hull
    xpos = np.asarray(xpos, dtype=float)
    rot = _as_matrices(xmat)
    bodies = _fin_bodies(index)
    hull_t = np.swapaxes(rot[..., index.hull_body, None, None, :, :], -1, -2)
    fin_rot = hull_t @ rot[..., bodies, :, :]  # (..., 2, 2, 3, 3) fin in hull frame
    offset = xpos[..., bodies, :] - xpos[..., index.hull_body, None, None, :]
    fin_pos = hull_t @ offset[..., None]  # (..., 2, 2, 3, 1)
    grid = fin_grid(mech.fin_chord, mech.fin_span, n_chord, n_span)
    lead = fin_rot.shape[:-2]
    # one matrix product for all fins: (M*3, 3) @ (3, N)
    local = (fin_rot.reshape(-1, 3) @ grid.T).reshape(lead + (3, grid.shape[0])) + fin_pos
    return _capsule_depth(local, hull.length, hull.diameter)


def max_fin_penetration(
    sim: SimLike, n_chord: int = SEARCH_N_CHORD, n_span: int = SEARCH_N_SPAN
) -> float:
    """Largest penetration of any fin point into the hull at the simulation's state.

    The kinematics are recomputed from ``sim.data.qpos`` in a scratch ``MjData``, so
    the result is that of the current state even if ``data.xpos`` lags a step behind,
    and ``sim.data`` is left untouched.

    Args:
        sim: a ``duck_env.DuckSim`` or anything with ``model``, ``data``, ``index``,
            ``config``.
        n_chord: points along the chord.
        n_span: points along the span.

    Returns:
        Depth (m) of the deepest fin point; negative: minus the smallest clearance.
    """
    scratch = mujoco.MjData(sim.model)
    scratch.qpos[:] = sim.data.qpos
    mujoco.mj_kinematics(sim.model, scratch)
    depth = fin_penetration_from_poses(
        scratch.xpos, scratch.xmat, sim.index, sim.config, n_chord, n_span
    )
    return float(depth.max())


class _PoseSweeper:
    """A model with its hull at the origin whose shaft and fin angles are set at will."""

    def __init__(self, config: DuckConfig, n_chord: int, n_span: int):
        self.config, self.n_chord, self.n_span = config, n_chord, n_span
        self.model, self.index = build_model(config)
        self.data = mujoco.MjData(self.model)
        self.poses = 0  # number of mj_kinematics calls so far

    def depths(self, shaft_angles: np.ndarray, fin_angles: np.ndarray) -> np.ndarray:
        """Max depth (n_phi, n_theta, 2 sides) over each side's fin points, both shafts
        at φ and all four fins at θ."""
        model, data, index = self.model, self.data, self.index
        phis = np.atleast_1d(np.asarray(shaft_angles, dtype=float))
        thetas = np.atleast_1d(np.asarray(fin_angles, dtype=float))
        shape = (phis.size, thetas.size)
        xpos = np.empty(shape + data.xpos.shape)
        xmat = np.empty(shape + data.xmat.shape)
        qpos = model.qpos0.copy()  # hull at the origin, level
        for i, phi in enumerate(phis):
            qpos[index.shaft_qpos] = phi
            for j, theta in enumerate(thetas):
                qpos[index.fin_a_qpos] = theta
                qpos[index.fin_b_qpos] = theta
                data.qpos[:] = qpos
                mujoco.mj_kinematics(model, data)
                xpos[i, j] = data.xpos
                xmat[i, j] = data.xmat
        self.poses += phis.size * thetas.size
        depth = fin_penetration_from_poses(
            xpos, xmat, index, self.config, self.n_chord, self.n_span
        )
        return depth.max(axis=(-1, -2))


def penetration_map(
    config: DuckConfig,
    shaft_angles: np.ndarray,
    fin_angles: np.ndarray,
    n_chord: int = SEARCH_N_CHORD,
    n_span: int = SEARCH_N_SPAN,
) -> np.ndarray:
    """Deepest fin point over a grid of poses, hull fixed at the origin.

    Each pose has both shafts at φ and all four fins at θ (the gears keep a pair equal).

    Args:
        config: the vehicle.
        shaft_angles: shaft angles φ (n_phi,) (rad); > 0 swings the foot aft.
        fin_angles: fin opening angles θ (n_theta,) (rad); 0 folded, π/2 fully open.
        n_chord: points along the chord.
        n_span: points along the span.

    Returns:
        (n_phi, n_theta, 2 sides (left, right)) depth (m) of each side's deepest fin
        point; > 0 inside the hull.
    """
    return _PoseSweeper(config, n_chord, n_span).depths(shaft_angles, fin_angles)


def fin_reach(config: DuckConfig) -> float:
    """Largest distance (m) of a fin point from its shaft's hinge:
    √((fin_root + fin_span)² + fin_chord²). A shaft turn of Δφ moves no fin point
    farther than this times |Δφ|, so no depth changes faster."""
    mech = config.mechanism
    return math.hypot(mech.fin_root + mech.fin_span, mech.fin_chord)


def fin_angle_grid(config: DuckConfig, fin_overshoot: float, theta_step: float) -> np.ndarray:
    """Fin angles θ (rad) that :func:`shaft_range_clearing_hull` checks: a uniform grid of
    [0, ``stops.open_angle`` + ``fin_overshoot``], endpoints included, steps <=
    ``theta_step``."""
    theta_max = config.stops.open_angle + fin_overshoot
    if theta_max < 0:
        raise ValueError(f"open_angle + fin_overshoot = {theta_max} rad is negative")
    return np.linspace(0.0, theta_max, max(2, math.ceil(theta_max / theta_step) + 1))


def shaft_range_clearing_hull(
    config: DuckConfig,
    margin: float = 0.005,
    fin_overshoot: float = DEFAULT_FIN_OVERSHOOT,
    *,
    n_chord: int = SEARCH_N_CHORD,
    n_span: int = SEARCH_N_SPAN,
    theta_step: float = math.radians(1.0),
    phi_step: float = math.radians(0.5),
    tolerance: float = 1e-5,
) -> float:
    """Largest shaft amplitude whose fins stay at least ``margin`` away from the hull.

    Returns the largest φ_max such that for every shaft angle |φ| <= φ_max and every fin
    angle θ in [0, ``stops.open_angle`` + ``fin_overshoot``] (both fins of a pair at θ,
    as the gears force), no fin grid point of either side comes within ``margin`` of the
    hull surface; the hull is fixed at the origin and θ runs over
    :func:`fin_angle_grid`.

    Search: from φ = 0, |φ| grows in steps of ``max(slack / reach, phi_step)``, with
    ``slack`` the clearance beyond ``margin`` (both signs of φ, both sides, all θ) and
    ``reach`` = :func:`fin_reach`. A step of ``slack / reach`` cannot carry any point
    within ``margin``, so only the ``phi_step`` steps, taken within ``reach·phi_step`` of
    the margin, could skip a violation narrower than themselves. The first failing step
    is bisected down to ``tolerance``.

    Args:
        config: the vehicle (its ``hull_fixed`` and ``fin_mode`` do not matter).
        margin: required clearance (m) between the fins' mid-surface and the hull; add
            ``mechanism.fin_thickness / 2`` to clear the plate faces. Negative: allowed
            penetration.
        fin_overshoot: how far (rad) the fins may open beyond ``stops.open_angle``.
        n_chord: fin points along the chord.
        n_span: fin points along the span.
        theta_step: largest step (rad) of the fin-angle grid.
        phi_step: smallest step (rad) of the shaft-angle search.
        tolerance: width (rad) of the final bisection bracket.

    Returns:
        φ_max (rad) in [0, π]; π if no shaft angle brings the fins that close. It is the
        lower end of the final bracket, so on the safe side.

    Raises:
        ValueError: if even the vertical shaft (φ = 0) violates the margin.
    """
    thetas = fin_angle_grid(config, fin_overshoot, theta_step)
    sweeper = _PoseSweeper(config, n_chord, n_span)
    reach = fin_reach(config)

    def slack(phi: float) -> float:
        """Clearance beyond the margin (m) at ±φ: min over θ, sides and points."""
        return -margin - float(sweeper.depths(np.array([phi, -phi]), thetas).max())

    phi, gap = 0.0, slack(0.0)
    if gap < 0:
        raise ValueError(
            f"fins come within {margin} m of the hull even with the shaft vertical "
            f"(deepest point {-(gap + margin):.4g} m)"
        )
    while phi < math.pi:
        step = max(gap / reach, phi_step)
        candidate = min(phi + step, math.pi)
        candidate_gap = slack(candidate)
        if candidate_gap < 0:
            low, high = phi, candidate
            while high - low > tolerance:
                mid = 0.5 * (low + high)
                if slack(mid) < 0:
                    high = mid
                else:
                    low = mid
            return low
        phi, gap = candidate, candidate_gap
    return math.pi
