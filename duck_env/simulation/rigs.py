"""Prescribed shaft motion: the paper's ADAMS motion driver, as a MuJoCo joint equality.

ADAMS imposes φ(t) = S0 sin(2π t / t0) on the shaft exactly (paper eq. 1); the torque
needed is whatever the dynamics ask. :class:`PrescribedShaftDrive` does the same with one
joint equality per shaft (``drive_left``/``drive_right``), added through
``DuckSim(config, spec_hook=drive.spec_hook)``.

Why a feed-forward: a MuJoCo equality ``q − c = 0`` is a soft constraint whose reference
acceleration is ``a_ref = −B q̇ − K I (q − c)`` (``solref`` gives K, B; ``solimp`` gives I).
With ``c = φ(t)`` the ``−B q̇`` term pulls against the motion, and the shaft lags the
target by ~B φ̇ / K (measured: 3.8° peak at t0 = 2 s, 7.5° at t0 = 1 s, S0 = 60°).
Setting the target each substep to

    c_n = φ_n + (φ̈_n + B φ̇_n) / (K I)

turns ``a_ref`` into ``φ̈_n − B (q̇ − φ̇_n) − K I (q − φ_n)``: the error obeys a damped
second-order law and the trajectory is followed with no lag. φ̇_n and φ̈_n are the
backward and central differences of φ over one time step h, which are exactly what
MuJoCo's semi-implicit Euler (``q_{n+1} = q_n + h q̇_{n+1}``) needs for q_n = φ(t_n) at
every step. An impedance I = 0.9999 (MuJoCo's maximum) leaves 10⁻⁴ of the unconstrained
acceleration leaking through: the measured error is < 0.002° on the paper's drive, and
replaying a torque-driven run's recorded shaft motion reproduces its 30-s distance to
1e-4 (``tests/test_paper.py``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from duck_env.simulation.sim import DuckSim
from duck_env.vehicle.model import SIDES

# MuJoCo clamps the impedance to [1e-4, 0.9999]; a driver should be as hard as allowed.
DRIVE_SOLIMP = [0.9999, 0.9999, 0.001, 0.5, 2.0]
DRIVE_DAMPRATIO = 1.0  # critically damped error dynamics


Trajectory = Callable[[np.ndarray], np.ndarray]  # time (..., ) s -> shaft angles (..., 2) rad


def sinusoid(amplitude: float, period: float, phases: Sequence[float] = (0.0, 0.0)) -> Trajectory:
    """φ_i(t) = S0 sin(2π t / t0 + phase_i) (paper eq. 1): S0 (rad), t0 (s), phases (rad)."""
    if not (math.isfinite(amplitude) and 0.0 < amplitude < math.pi):
        raise ValueError(f"amplitude={amplitude!r} is outside the allowed range (0, π) rad")
    if not (math.isfinite(period) and period > 0.0):
        raise ValueError(f"period={period!r} must be finite and > 0 s")
    omega = 2.0 * math.pi / period
    offsets = np.asarray(phases, dtype=float).reshape(2)

    def angle(time: np.ndarray) -> np.ndarray:
        return amplitude * np.sin(omega * np.asarray(time, dtype=float)[..., None] + offsets)

    return angle


def sampled(time: np.ndarray, angles: np.ndarray) -> Trajectory:
    """Piecewise-linear trajectory through samples ``angles`` (n, 2) rad at ``time`` (n,) s,
    held constant outside them (e.g. to replay a recorded run's shaft motion)."""
    time = np.asarray(time, dtype=float)
    angles = np.asarray(angles, dtype=float)

    def angle(t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return np.stack([np.interp(t, time, angles[:, i]) for i in range(2)], axis=-1)

    return angle


class PrescribedShaftDrive:
    """Make both shafts follow a trajectory φ(t) exactly, e.g. :func:`sinusoid`.

    Usage::

        drive = PrescribedShaftDrive(sinusoid(math.radians(60), 2.0))
        sim = DuckSim(config, spec_hook=drive.spec_hook)
        drive.start(sim)              # shafts on the trajectory at t = 0
        for _ in range(n):
            drive.update(sim)         # target of the coming substep
            sim.step()

    Args:
        trajectory: shaft angles (..., 2) rad of (left, right) at times (...) s; smooth
            enough that its one-step differences are meaningful.
        timeconst: ``solref`` time constant of the error dynamics (s); ``None``: 2 ×
            timestep, the stiffest MuJoCo allows.
    """

    def __init__(self, trajectory: Trajectory, timeconst: float | None = None):
        if timeconst is not None and not (math.isfinite(timeconst) and timeconst > 0.0):
            raise ValueError(f"timeconst={timeconst!r} must be finite and > 0 s")
        self.trajectory = trajectory
        self.timeconst = timeconst
        self._eq_ids: np.ndarray | None = None
        self._solref: tuple[float, float] | None = None  # set by spec_hook
        self._gain: tuple[float, float] = (0.0, 0.0)  # (K·I, B)

    @property
    def gains(self) -> tuple[float, float]:
        """(K·I (1/s²), B (1/s)) of the drive equalities' reference acceleration, as
        MuJoCo computes them from ``solref``/``solimp``; set by :meth:`start`."""
        return self._gain

    def angle(self, time: float | np.ndarray) -> np.ndarray:
        """φ (rad) of the (left, right) shaft at ``time`` (s), shape (..., 2)."""
        return self.trajectory(np.asarray(time, dtype=float))

    # Model edit ------------------------------------------------------------------
    def spec_hook(self, spec: mujoco.MjSpec) -> None:
        """Add the equalities ``drive_left``/``drive_right`` on the shaft hinges, and take
        the servos out (zero gain and back-EMF): the rig moves the shafts in their place,
        as ADAMS's motion driver does, so no servo brakes or drives them."""
        timestep = spec.option.timestep
        timeconst = 2.0 * timestep if self.timeconst is None else self.timeconst
        # MuJoCo raises a time constant below 2·h to 2·h; say so instead of softening.
        if timeconst < 2.0 * timestep - 1e-12:
            raise ValueError(f"timeconst={timeconst} must be >= 2 * timestep ({2 * timestep})")
        for side in SIDES:
            servo = spec.actuator(f"servo_{side}")
            servo.gainprm[0] = 0.0
            servo.biasprm[2] = 0.0
            spec.add_equality(
                name=f"drive_{side}", type=mujoco.mjtEq.mjEQ_JOINT, name1=f"shaft_{side}",
                data=[0.0] * 12, solref=[timeconst, DRIVE_DAMPRATIO], solimp=DRIVE_SOLIMP,
            )
        self._solref = (timeconst, DRIVE_DAMPRATIO)

    def start(self, sim: DuckSim) -> None:
        """Bind to ``sim`` and put the shafts on the trajectory at ``sim.data.time``.

        Sets the shaft angles to φ(t) and their rates to the one-step backward
        difference (what the integrator will hold them to); other DoFs are untouched.
        """
        model, data = sim.model, sim.data
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, f"drive_{s}")
               for s in SIDES]
        if min(ids) < 0:
            raise ValueError("the model has no drive equalities: build the DuckSim with "
                             "spec_hook=drive.spec_hook")
        if self._solref is None:
            raise ValueError("this drive's spec_hook did not build the model")
        self._eq_ids = np.array(ids)
        timeconst, dampratio = self._solref
        dmax = DRIVE_SOLIMP[1]
        stiffness = 1.0 / (dmax**2 * timeconst**2 * dampratio**2)
        self._gain = (stiffness * DRIVE_SOLIMP[0], 2.0 / (dmax * timeconst))
        h, t = model.opt.timestep, data.time
        ix = sim.index
        data.qpos[ix.shaft_qpos] = self.angle(t)
        data.qvel[ix.shaft_dof] = (self.angle(t) - self.angle(t - h)) / h
        mujoco.mj_forward(model, data)
        self.update(sim)

    def update(self, sim: DuckSim) -> None:
        """Set the drive targets for the substep that starts at ``sim.data.time``."""
        if self._eq_ids is None:
            raise RuntimeError("call start(sim) before update(sim)")
        model, t = sim.model, sim.data.time
        h = model.opt.timestep
        before, now, after = self.angle(t - h), self.angle(t), self.angle(t + h)
        rate = (now - before) / h
        accel = (after - 2.0 * now + before) / h**2
        kp, kd = self._gain
        target = now + (accel + kd * rate) / kp
        # The equality residual is measured from qpos0.
        model.eq_data[self._eq_ids, 0] = target - model.qpos0[sim.index.shaft_qpos]

    # Read-outs -------------------------------------------------------------------
    def drive_torque(self, sim: DuckSim) -> np.ndarray:
        """Torque (N·m) the drive applied on each shaft (left, right) in the last substep.

        The equality's constraint force; its Jacobian is +1 on the shaft DoF.
        """
        data = sim.data
        n = data.nefc
        rows = np.flatnonzero(data.efc_type[:n] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
        torque = np.zeros(2)
        for side, eq_id in enumerate(self._eq_ids):
            torque[side] = data.efc_force[rows[data.efc_id[rows] == eq_id]].sum()
        return torque

    def tracking_error(self, sim: DuckSim) -> np.ndarray:
        """Shaft angle minus φ(t) (rad) at the current state, (left, right)."""
        return sim.data.qpos[sim.index.shaft_qpos] - self.angle(sim.data.time)
