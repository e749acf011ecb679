"""Morison hydrodynamics and hydrostatics, vectorized over elements (and over a batch).

Each hydrodynamic element (hull, shaft, fin) belongs to one MuJoCo body and is described
in that body's frame by

* drag points: body-frame positions ``p`` with per-axis coefficients ``k = ½ ρ C_D A``
  (kg/m); the force at a point is ``F_i = -k_i v_i |v_i|`` on each body axis ``i``, with
  ``v`` the point's velocity relative to still water (Morison's drag term). The points
  sit at Gauss-Legendre nodes of the element, so the strip integrals of a plate or a
  rod rotating about a hinge (integrands cubic in the radius) are exact;
* a 6 × 6 added-mass matrix ``S`` about the body origin in body axes, built from strip
  theory (2-D added mass per unit length integrated along the element). Its force
  ``-S ξ̇`` is Morison's inertia term in still water, ``-C_a ρ V a_n``;
* buoyancy points with ``ρ g V`` acting along world +z.

Drag and buoyancy are explicit generalized forces. The added mass is a body-fixed
spatial inertia, so its force follows Kirchhoff's equations, exactly like a rigid body's
inertia in MuJoCo's recursive Newton-Euler: ``w = -(S α + ξ ×* S ξ)`` with ``α`` the
body's spatial acceleration. The part proportional to the joint accelerations,
``Σ_b Y_bᵀ S_b Y_b q̈``, is implicit: it is added to the joint-space inertia matrix between
``mj_step1`` and ``mj_step2`` (see :mod:`duck_env.sim`), because the explicit form
``-m_a a_{n-1}`` diverges once the added mass exceeds the body's own (DESIGN.md §2). The
velocity-product part (the bias acceleration ``cdof_dot q̇`` and ``ξ ×* S ξ``, which holds
the Munk moment) is explicit. Leaving it out would not conserve momentum: a foot
swinging on its shaft would feel a spurious mean force.

Spatial vectors follow MuJoCo: ``[angular(3), linear(3)]``. All functions accept any
number of leading batch axes (``...``) so one call serves many simulations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Two-point Gauss-Legendre rule on [0, 1]: exact for cubic integrands.
GAUSS2_NODES = np.array([0.5 - 0.5 / np.sqrt(3.0), 0.5 + 0.5 / np.sqrt(3.0)])
GAUSS2_WEIGHTS = np.array([0.5, 0.5])


@dataclass(frozen=True)
class HydroTables:
    """Static description of every hydrodynamic element of one compiled model.

    ``B`` bodies carry hydrodynamics, ``P`` drag points, ``Q`` buoyancy points.
    """

    body_ids: np.ndarray  # (B,) MuJoCo body ids
    root_ids: np.ndarray  # (B,) id of each body's kinematic-tree root (cvel/cdof frame)
    dof_mask: np.ndarray  # (B, nv) 1.0 where the DoF moves the body (itself or ancestor)
    point_body: np.ndarray  # (P,) index into body_ids
    point_pos: np.ndarray  # (P, 3) body-frame position (m)
    point_k: np.ndarray  # (P, 3) per-axis drag coefficient ½ρC_D·A (kg/m)
    point_select: np.ndarray  # (B, P) 1.0 where the point belongs to the body
    point_map: np.ndarray  # (P, 3, 6) body twist -> point velocity, [-[p]x, I]
    buoy_body: np.ndarray  # (Q,) index into body_ids
    buoy_pos: np.ndarray  # (Q, 3) body-frame centre of buoyancy (m)
    buoy_force: np.ndarray  # (Q,) ρ g V (N), along world +z
    buoy_select: np.ndarray  # (B, Q)
    added_mass: np.ndarray  # (B, 6, 6) body-frame added mass about the body origin

    @property
    def num_bodies(self) -> int:
        return int(self.body_ids.shape[0])


def strip_added_mass(
    positions: np.ndarray, weights: np.ndarray, normal: np.ndarray, mass_per_length: float
) -> np.ndarray:
    """Added-mass matrix (6 × 6, body frame, about the origin) of a strip of 2-D sections.

    Each section at ``positions[i]`` (m), of length ``weights[i]`` (m), resists motion
    along ``normal`` with ``mass_per_length`` (kg/m). The normal velocity of a section is
    ``g·ξ`` with ``g = [p × n, n]``, so its kinetic energy ½ m' w (g·ξ)² gives
    ``S = Σ m' w g gᵀ``; with Gauss nodes the span integral is exact (quadratic integrand).
    """
    normal = np.asarray(normal, dtype=float)
    g = np.concatenate([np.cross(positions, normal), np.broadcast_to(normal, positions.shape)], 1)
    return mass_per_length * np.einsum("p,pi,pj->ij", weights, g, g)


def rotational_added_inertia(axis: np.ndarray, inertia: float) -> np.ndarray:
    """6 × 6 added-mass matrix of a pure rotational added inertia (kg·m²) about ``axis``."""
    h = np.concatenate([np.asarray(axis, dtype=float), np.zeros(3)])
    return inertia * np.outer(h, h)


def point_added_mass(pos: np.ndarray, direction: np.ndarray, mass: float) -> np.ndarray:
    """6 × 6 added-mass matrix of a mass (kg) resisting motion of ``pos`` along ``direction``."""
    return strip_added_mass(np.atleast_2d(pos), np.ones(1), direction, mass)


def spatial_to_body(vectors: np.ndarray, xmat: np.ndarray, arm: np.ndarray) -> np.ndarray:
    """Motion vectors (..., B, [K,] 6) at a reference point, world axes -> body frames.

    ``arm`` (..., B, 3) is each body origin minus the reference point; ``xmat``
    (..., B, 3, 3) the body orientations. For a K axis pass ``arm``/``xmat`` with a
    matching extra axis.
    """
    rot = vectors[..., :3]
    # v at the body origin = v at the reference point + ω × (origin - reference)
    lin = vectors[..., 3:] + np.cross(rot, arm)
    return np.concatenate(
        [np.einsum("...j,...ji->...i", rot, xmat), np.einsum("...j,...ji->...i", lin, xmat)],
        axis=-1,
    )


def body_jacobians(
    xpos: np.ndarray, xmat: np.ndarray, ref: np.ndarray, cdof: np.ndarray, dof_mask: np.ndarray
) -> np.ndarray:
    """Body-frame spatial Jacobians ``Y`` (..., B, nv, 6) from MuJoCo's ``cdof``.

    ``Y[b, n]`` is the twist ``[ω, v_origin]`` of body ``b`` in its own axes per unit
    velocity of DoF ``n``. Args: body origins ``xpos`` (..., B, 3) and orientations
    ``xmat`` (..., B, 3, 3); ``ref`` (..., B, 3) the point ``cdof`` is expressed at
    (``subtree_com`` of each body's root); ``cdof`` (..., nv, 6); ``dof_mask`` (B, nv).
    """
    arm = (xpos - ref)[..., :, None, :]
    jac = spatial_to_body(cdof[..., None, :, :], xmat[..., :, None, :, :], arm)
    return jac * dof_mask[..., None]


def cross_force(motion: np.ndarray, force: np.ndarray) -> np.ndarray:
    """Spatial cross product ``motion ×* force`` (..., 6) for ``[ω, v]`` and ``[τ, f]``."""
    omega, vel = motion[..., :3], motion[..., 3:]
    torque, lin = force[..., :3], force[..., 3:]
    return np.concatenate(
        [np.cross(omega, torque) + np.cross(vel, lin), np.cross(omega, lin)], axis=-1
    )


def added_mass_bias(twists: np.ndarray, bias_accel: np.ndarray, tables: HydroTables) -> np.ndarray:
    """Velocity-product part of the added-mass wrench (..., B, 6), body frame, sign as applied.

    ``-(S α_bias + ξ ×* S ξ)`` with ``twists`` ξ and ``bias_accel`` α_bias (the body
    acceleration at zero joint acceleration, MuJoCo's ``cdof_dot q̇``), both (..., B, 6).
    """
    momentum = np.einsum("bij,...bj->...bi", tables.added_mass, twists)
    inertial = np.einsum("bij,...bj->...bi", tables.added_mass, bias_accel)
    return -(inertial + cross_force(twists, momentum))


def drag_point_forces(
    twists: np.ndarray, tables: HydroTables
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Morison drag at every drag point: ``F_i = -k_i v_i |v_i|`` on body axes.

    Args: ``twists`` (..., B, 6) body-frame twists. Returns the point forces (..., P, 3)
    in body axes (N), the resulting body wrenches (..., B, 6) about the body origins, and
    the drag's damping matrices (..., B, 6, 6) ``-∂w/∂ξ = Σ_p G_pᵀ diag(2 k |v|) G_p``.
    """
    omega = twists[..., tables.point_body, :3]
    vel = twists[..., tables.point_body, 3:] + np.cross(omega, tables.point_pos)
    speed = np.abs(vel)
    force = -tables.point_k * vel * speed
    wrench = np.concatenate([np.cross(tables.point_pos, force), force], axis=-1)
    slope = 2.0 * tables.point_k * speed  # -dF_i/dv_i (kg/s)
    damping = np.einsum("pki,...pk,pkj->...pij", tables.point_map, slope, tables.point_map)
    return (
        force,
        np.einsum("bp,...pi->...bi", tables.point_select, wrench),
        np.einsum("bp,...pij->...bij", tables.point_select, damping),
    )


def buoyancy_wrenches(xmat: np.ndarray, tables: HydroTables) -> np.ndarray:
    """Body wrenches (..., B, 6) of buoyancy ``ρ g V`` along world +z at each centre of buoyancy."""
    up_in_body = xmat[..., tables.buoy_body, 2, :]  # Rᵀ ẑ is the third row of R
    force = tables.buoy_force[:, None] * up_in_body
    wrench = np.concatenate([np.cross(tables.buoy_pos, force), force], axis=-1)
    return np.einsum("bq,...qi->...bi", tables.buoy_select, wrench)


def generalized_force(jacobians: np.ndarray, wrenches: np.ndarray) -> np.ndarray:
    """Generalized force (..., nv) of body-frame wrenches (..., B, 6): ``Σ_b Y_bᵀ w_b``."""
    return np.einsum("...bni,...bi->...n", jacobians, wrenches)


def generalized_inertia(jacobians: np.ndarray, body_matrices: np.ndarray) -> np.ndarray:
    """Joint-space matrix (..., nv, nv) ``Σ_b Y_bᵀ A_b Y_b`` of body-frame 6 × 6 matrices ``A_b``.

    With ``A_b = S_b`` this is the generalized added mass; :mod:`duck_env.sim` passes
    ``S_b + h D_b`` so the drag damping ``D_b`` is integrated implicitly too.
    """
    ay = np.einsum("...bij,...bmj->...bim", body_matrices, jacobians)
    return np.einsum("...bni,...bim->...nm", jacobians, ay)


def added_mass_wrenches(
    jacobians: np.ndarray, qacc: np.ndarray, bias: np.ndarray, tables: HydroTables
) -> np.ndarray:
    """Total added-mass wrenches (..., B, 6): ``-S_b Y_b q̈`` plus the velocity part ``bias``."""
    accel = np.einsum("...bni,...n->...bi", jacobians, qacc)
    return bias - np.einsum("bij,...bj->...bi", tables.added_mass, accel)
