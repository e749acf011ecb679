"""Fin-hull clearance (duck_env.vehicle.clearance) against geometric laws and MuJoCo's own
distance."""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np
import pytest

from duck_env import DuckConfig, DuckSim
from duck_env.vehicle import clearance as cl
from duck_env.vehicle.model import ModelIndex, build_model

CFG = DuckConfig()
HULL = CFG.hull
MECH = CFG.mechanism
RADIUS = HULL.diameter / 2
HALF_SEGMENT = HULL.length / 2 - HULL.diameter / 2
IDENTITY = np.eye(3).ravel()


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix (3, 3) of ``angle`` (rad) about ``axis`` (any length)."""
    axis = np.asarray(axis, dtype=float)
    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat, axis / np.linalg.norm(axis), angle)
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, quat)
    return mat.reshape(3, 3)


def _posed(phi: float, theta: float) -> tuple[mujoco.MjModel, mujoco.MjData, ModelIndex]:
    """Default model, hull at the origin, both shafts at ``phi``, all fins at ``theta``."""
    model, index = build_model(CFG)
    data = mujoco.MjData(model)
    data.qpos[index.shaft_qpos] = phi
    data.qpos[index.fin_a_qpos] = theta
    data.qpos[index.fin_b_qpos] = theta
    mujoco.mj_kinematics(model, data)
    return model, data, index


def _clearance(phi: float, thetas: np.ndarray) -> float:
    """Smallest mid-surface clearance (m) at ±phi over ``thetas``, both sides."""
    return -float(cl.penetration_map(CFG, np.array([phi, -phi]), thetas).max())


# --- depth inside the hull capsule ----------------------------------------------------------


def test_centre_point_is_inside_by_the_radius():
    """The hull centre lies on the capsule's axis: depth = diameter/2."""
    depth = cl.depth_inside_hull(np.zeros(3), np.zeros(3), IDENTITY, HULL.length, HULL.diameter)
    assert depth == pytest.approx(RADIUS, abs=1e-15)


@pytest.mark.parametrize("beyond", [0.0, 0.01, 0.2])
@pytest.mark.parametrize("end", [1.0, -1.0])
def test_axis_point_beyond_the_cap_is_outside_by_its_distance_to_the_tip(beyond, end):
    """On the axis past a cap, the nearest surface point is the tip at x = ±length/2:
    depth = -(|x| - length/2)."""
    point = np.array([end * (HULL.length / 2 + beyond), 0.0, 0.0])
    depth = cl.depth_inside_hull(point, np.zeros(3), IDENTITY, HULL.length, HULL.diameter)
    assert depth == pytest.approx(-beyond, abs=1e-15)


def test_points_beside_the_cylinder_and_the_cap_are_at_their_distance_to_the_segment():
    """Depth = radius − distance to the axis segment: radial off the cylinder, spherical
    off the caps (their centres at x = ±(length/2 − diameter/2))."""
    points = np.array([
        [0.0, 0.1, 0.0],  # beside the cylinder, 0.1 m off the axis
        [0.1, 0.0, -0.03],  # inside the cylinder
        [HALF_SEGMENT + 0.03, 0.04, 0.0],  # off a cap, 0.05 m from its centre
        [-HALF_SEGMENT - 0.06, 0.0, 0.08],  # off the other cap, 0.1 m from its centre
    ])
    expected = RADIUS - np.array([0.1, 0.03, 0.05, 0.1])
    depth = cl.depth_inside_hull(points, np.zeros(3), IDENTITY, HULL.length, HULL.diameter)
    np.testing.assert_allclose(depth, expected, atol=1e-15)


def test_depth_is_invariant_under_a_rigid_motion_of_hull_and_points():
    """Moving and turning hull and points together changes no depth; the batched hull
    pose (9,) or (3, 3) broadcasts against the points' leading axes."""
    rng = np.random.default_rng(0)
    local = rng.uniform(-0.3, 0.3, size=(50, 3))
    reference = cl.depth_inside_hull(local, np.zeros(3), IDENTITY, HULL.length, HULL.diameter)
    rotations = np.stack([_rotation(rng.normal(size=3), a) for a in (0.3, 1.1, 2.9)])
    shifts = rng.normal(size=(3, 3))
    world = np.einsum("kij,nj->kni", rotations, local) + shifts[:, None, :]
    for mat in (rotations[:, None], rotations.reshape(3, 1, 9)):
        depth = cl.depth_inside_hull(world, shifts[:, None], mat, HULL.length, HULL.diameter)
        assert depth.shape == (3, 50)
        np.testing.assert_allclose(depth, np.broadcast_to(reference, (3, 50)), atol=1e-14)


# --- fin points -----------------------------------------------------------------------------


def test_fin_grid_fills_the_mid_surface_of_the_fin_box():
    """In the fin body frame the grid spans the box geom's mid-plane y = 0: x from the
    hinge (0) to the free edge (chord), z over ±span/2, corners included."""
    model, data, index = _posed(0.0, 0.0)
    geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "fin_a_left")
    centre, half = model.geom_pos[geom], model.geom_size[geom]
    grid = cl.fin_grid(MECH.fin_chord, MECH.fin_span, n_chord=3, n_span=4)
    assert grid.shape == (12, 3)
    np.testing.assert_allclose(grid.min(axis=0), centre - half * [1, 0, 1], atol=1e-15)
    np.testing.assert_allclose(grid.max(axis=0), centre + half * [1, 0, 1], atol=1e-15)
    np.testing.assert_allclose(grid[:4, 0], 0.0)  # chord-major: first row on the hinge
    np.testing.assert_allclose(grid[:4, 2], np.linspace(-MECH.fin_span / 2, MECH.fin_span / 2, 4))


@pytest.mark.parametrize(("phi", "theta"), [(0.0, 0.17), (0.8, 1.4), (-1.5, 1.62)])
def test_fin_points_are_the_box_mid_surface_placed_by_mujoco(phi, theta):
    """World points = geom_xpos + geom_xmat (p − geom_pos): the same points placed by the
    fin geoms' own world poses (an independent path through MuJoCo)."""
    model, data, index = _posed(phi, theta)
    points = cl.fin_points(model, data, index, MECH.fin_chord, MECH.fin_span, 4, 3)
    assert points.shape == (2, 2, 12, 3)
    grid = cl.fin_grid(MECH.fin_chord, MECH.fin_span, 4, 3)
    for s, side in enumerate(("left", "right")):
        for f, fin in enumerate(("a", "b")):
            geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"fin_{fin}_{side}")
            expected = (data.geom_xpos[geom]
                        + (grid - model.geom_pos[geom]) @ data.geom_xmat[geom].reshape(3, 3).T)
            np.testing.assert_allclose(points[s, f], expected, atol=1e-14)


def test_batched_fin_points_equal_one_pose_at_a_time():
    """fin_points_from_poses over stacked poses (..., nbody, 3/9) = fin_points of each."""
    poses = [(0.0, 0.2), (1.0, 1.57), (-1.7, 0.9)]
    singles, xpos, xmat = [], [], []
    for phi, theta in poses:
        model, data, index = _posed(phi, theta)
        singles.append(cl.fin_points(model, data, index, MECH.fin_chord, MECH.fin_span))
        xpos.append(data.xpos.copy())
        xmat.append(data.xmat.copy())
    batched = cl.fin_points_from_poses(
        np.array(xpos)[None], np.array(xmat)[None], index, MECH.fin_chord, MECH.fin_span
    )
    assert batched.shape == (1, 3, 2, 2, 25, 3)
    np.testing.assert_allclose(batched[0], np.array(singles), atol=1e-15)
    depth = cl.fin_penetration_from_poses(np.array(xpos), np.array(xmat), index, CFG, 5, 5)
    direct = cl.depth_inside_hull(np.array(singles), np.zeros(3), IDENTITY, HULL.length,
                                  HULL.diameter)
    np.testing.assert_allclose(depth, direct, atol=1e-15)


def test_left_and_right_fins_are_mirror_images():
    """The vehicle is mirror-symmetric in y: fin A left mirrors fin B right, so each
    side's deepest point is equally deep at every pose."""
    thetas = np.radians([0, 10, 45, 90, 93])
    depth = cl.penetration_map(CFG, np.radians([-170, -100, -30, 0, 60, 100]), thetas)
    np.testing.assert_allclose(depth[..., 0], depth[..., 1], atol=1e-14)


@pytest.mark.parametrize(("phi", "theta"), [(0.0, 0.17), (-1.745, math.pi / 2), (1.0, 1.2),
                                            (-1.745, math.radians(93.0))])
def test_mujoco_box_distance_brackets_the_mid_surface_clearance(phi, theta):
    """A plate of thickness t reaches t/2 beyond its mid-surface, so MuJoCo's
    box-capsule distance d_box satisfies d_box <= d_mid <= d_box + t/2 (to within the
    point grid)."""
    model, data, index = _posed(phi, theta)
    depth = cl.fin_penetration_from_poses(data.xpos, data.xmat, index, CFG, 41, 101)
    hull = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "hull")
    for s, side in enumerate(("left", "right")):
        for f, fin in enumerate(("a", "b")):
            geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"fin_{fin}_{side}")
            d_box = mujoco.mj_geomDistance(model, data, hull, geom, 1.0, None)
            d_mid = -depth[s, f].max()
            assert d_box - 1e-6 <= d_mid <= d_box + MECH.fin_thickness / 2 + 1e-6


def test_default_vehicle_at_rest_clears_the_hull():
    """At DuckSim's rest pose (shafts vertical, fins at the buffer block) every fin point
    of DuckConfig() is outside the hull, by more than 5 cm; the call leaves data alone."""
    sim = DuckSim(CFG, backend="numpy")
    xpos_before = sim.data.xpos.copy()
    depth = cl.max_fin_penetration(sim)
    assert depth < -0.05
    np.testing.assert_array_equal(sim.data.xpos, xpos_before)
    points = cl.fin_points(sim.model, sim.data, sim.index, MECH.fin_chord, MECH.fin_span)
    hull_pos = sim.data.xpos[sim.index.hull_body]
    hull_mat = sim.data.xmat[sim.index.hull_body]
    assert (cl.depth_inside_hull(points, hull_pos, hull_mat, HULL.length, HULL.diameter)
            < -0.05).all()


def test_max_fin_penetration_follows_the_state_of_the_sim():
    """max_fin_penetration reads the state in qpos (kinematics recomputed), on a free hull
    anywhere: it equals penetration_map at the same shaft and fin angles."""
    sim = DuckSim(CFG, backend="numpy")
    qpos = sim.rest_qpos()
    qpos[:3] = [0.3, -0.2, 0.1]
    qpos[3:7] = [math.cos(0.2), 0.0, math.sin(0.2), 0.0]  # hull pitched
    qpos[sim.index.shaft_qpos] = -1.7
    qpos[sim.index.fin_a_qpos] = qpos[sim.index.fin_b_qpos] = math.pi / 2
    sim.reset(qpos)
    expected = cl.penetration_map(CFG, [-1.7], [math.pi / 2]).max()
    assert cl.max_fin_penetration(sim) == pytest.approx(expected, abs=1e-12)


# --- shaft range clearing the hull ----------------------------------------------------------


@pytest.mark.parametrize("margin", [0.0, 0.005])
def test_range_clears_the_hull_by_exactly_the_margin(margin):
    """At ±φ_max the smallest clearance over the fin-angle grid is the margin (to within
    reach·tolerance); 5° further it is smaller; inside the range a dense scan of |φ| finds
    nothing closer."""
    overshoot = math.radians(3.0)
    phi_max = cl.shaft_range_clearing_hull(CFG, margin=margin, fin_overshoot=overshoot)
    assert 0.0 < phi_max < math.pi
    thetas = cl.fin_angle_grid(CFG, overshoot, math.radians(1.0))
    tolerance = cl.fin_reach(CFG) * 1e-5 + 1e-12
    assert _clearance(phi_max, thetas) == pytest.approx(margin, abs=tolerance)
    assert _clearance(phi_max + math.radians(5.0), thetas) < margin - 1e-4
    scan = np.linspace(-phi_max, phi_max, 241)
    assert -cl.penetration_map(CFG, scan, thetas).max() >= margin - tolerance


def test_range_with_fins_at_the_bar_has_the_open_fins_at_the_margin():
    """Without overshoot, the fins' closest approach is when fully open (θ = open_angle)
    for DuckConfig(): at ±φ_max the open fins clear the hull by the margin, and at
    φ_max + 5° they clear it by less (here: they penetrate)."""
    margin = 0.005
    phi_max = cl.shaft_range_clearing_hull(CFG, margin=margin, fin_overshoot=0.0)
    open_angle = np.array([CFG.stops.open_angle])
    assert _clearance(phi_max, open_angle) == pytest.approx(margin, abs=1e-5)
    assert _clearance(phi_max + math.radians(5.0), open_angle) < 0.0


def test_larger_margin_or_overshoot_gives_a_smaller_range():
    """The cleared set shrinks as the margin or the fins' swing grows."""
    base = cl.shaft_range_clearing_hull(CFG, margin=0.0, fin_overshoot=0.0)
    assert cl.shaft_range_clearing_hull(CFG, margin=0.01, fin_overshoot=0.0) < base
    assert cl.shaft_range_clearing_hull(CFG, margin=0.0, fin_overshoot=math.radians(3)) < base


def test_unreachable_margin_gives_the_half_turn_and_impossible_one_raises():
    """No point is deeper than the radius, so margin = −radius clears every angle (π);
    a margin beyond the vertical shaft's clearance has no range (ValueError)."""
    assert cl.shaft_range_clearing_hull(CFG, margin=-RADIUS - 1e-9) == math.pi
    with pytest.raises(ValueError, match="shaft vertical"):
        cl.shaft_range_clearing_hull(CFG, margin=0.2)


def test_range_search_is_fast():
    """Under a second for the default search."""
    start = time.perf_counter()
    cl.shaft_range_clearing_hull(CFG, margin=0.005)
    assert time.perf_counter() - start < 1.0
