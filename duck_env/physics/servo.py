"""The servo as a DC motor behind a gear: its output torque line, its drive's soft travel
limit and its electrical power.

MuJoCo computes the output torque (``duck_env.vehicle.model``: gain τ_s, affine bias −τ_s/ω0·ω,
force range ±τ_s): τ = clip(τ_s (u − ω/ω0), −τ_s, τ_s) for the command u ∈ [−1, 1], the
fraction of the supply voltage the drive applies. Before each physics substep the drive
caps the command near the shaft's end stops (:func:`travel_limited_command`, the
reference of the compiled kernel's ``limit_travel``); this module also gives what the
drive costs.

For a DC motor of resistance R and constant k (gear folded in), V = u·V_s, I = (V − kω)/R,
τ = kI, so τ_s = kV_s/R and ω0 = V_s/k, and the power drawn from the supply is

    P = V·I = u·V_s·τ/k = u·ω0·τ,

the mechanical power τω plus the copper loss I²R. It holds with the current limit too
(τ then is the clamped torque). A servo holding a stop at full command draws τ_s·ω0
(28.5 W for the SW-1212SG) while doing no mechanical work, which a cost of transport
built on mechanical work alone would miss. Regenerated power (P < 0) is not recovered.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from duck_env.vehicle.config import MechanismConfig


@dataclass(frozen=True)
class TravelLimit:
    """The drive's soft travel limit in the units the steppers use (see
    ``MechanismConfig.travel_limit_deceleration``); ``deceleration = 0``: off."""

    deceleration: float  # a (rad/s²)
    time: float  # T (s)
    gain: float  # K (N·m per rad/s)
    torque_limit: float  # τ_s (N·m)
    back_emf: float  # τ_s/ω0 (N·m per rad/s); 0 for an ideal torque source
    low: float  # end stops, φ (rad)
    high: float

    @classmethod
    def of(cls, mechanism: MechanismConfig) -> TravelLimit:
        back_emf = 0.0 if math.isinf(mechanism.no_load_speed) else (
            mechanism.torque_limit / mechanism.no_load_speed)
        return cls(deceleration=mechanism.travel_limit_deceleration or 0.0,
                   time=mechanism.travel_limit_time,
                   gain=mechanism.travel_limit_gain, torque_limit=mechanism.torque_limit,
                   back_emf=back_emf, low=-mechanism.shaft_range, high=mechanism.shaft_range)


def travel_limited_command(command: np.ndarray, angle: np.ndarray, speed: np.ndarray,
                           limit: TravelLimit, supply: np.ndarray | float = 1.0) -> np.ndarray:
    """The command (..., 2) the drive applies for ``command`` at shaft ``angle`` (rad) and
    ``speed`` (rad/s), each (..., 2), from a supply at ``supply`` × its rated voltage.

    The applied command is the voltage over the rated one, so a sagging supply (< 1)
    scales the caller's command first and bounds the result to ±``supply``.

    Towards the + stop the shaft may move at most ω_max = √(2·a·d + (aT)²) − aT with
    d = φ_high − φ (braking at a, ending linearly as d/T); the drive
    caps u at the value whose torque τ_s·u − τ_s·ω/ω0 is the speed loop's K·(ω_max − ω),
    mirrors it towards the − stop, and keeps the result in [-1, 1]. Far from the stops
    the caps lie beyond ±1 and ``command`` passes bit for bit.
    """
    command = np.asarray(command, dtype=np.float64) * supply
    if limit.deceleration <= 0.0:
        return command
    angle, speed = np.asarray(angle), np.asarray(speed)
    back = limit.back_emf * speed
    a, at = limit.deceleration, limit.deceleration * limit.time
    towards_high = np.sqrt(2.0 * a * np.maximum(limit.high - angle, 0.0) + at * at) - at
    towards_low = at - np.sqrt(2.0 * a * np.maximum(angle - limit.low, 0.0) + at * at)
    high = (back + limit.gain * (towards_high - speed)) / limit.torque_limit
    low = (back + limit.gain * (towards_low - speed)) / limit.torque_limit
    # then the supply's range (the rated one is [-1, 1], where MuJoCo's ctrlrange clamps)
    capped = np.maximum(np.minimum(command, high), low)
    return np.maximum(np.minimum(capped, supply), -supply)


def electrical_power(mean_command_torque: np.ndarray, mean_mechanical: np.ndarray,
                     mechanism: MechanismConfig | Sequence[MechanismConfig]) -> np.ndarray:
    """Mean power (W) each servo draws over a control step, ω0·mean(u·τ), shape (..., 2).

    Args:
        mean_command_torque: the applied command times the output torque, u·τ (N·m),
            averaged over the step's substeps (the steppers' ``command_torque_sum`` over
            ``completed``); u is the drive's, after its travel limit.
        mean_mechanical: the mean mechanical power τω (..., 2) (W), returned as is for an
            ideal (lossless) torque source, ``no_load_speed = inf``.
        mechanism: the servo's ``no_load_speed`` ω0 (rad/s); or one mechanism per row
            (N of them, for rows (N, 2) of vehicles with servos of their own).
    """
    command_torque = np.asarray(mean_command_torque, dtype=np.float64)
    mechanical = np.asarray(mean_mechanical, dtype=np.float64)
    if isinstance(mechanism, MechanismConfig):
        if math.isinf(mechanism.no_load_speed):
            return mechanical
        return mechanism.no_load_speed * command_torque
    speeds = np.array([m.no_load_speed for m in mechanism], dtype=np.float64)[:, None]
    ideal = np.isinf(speeds)
    return np.where(ideal, mechanical, np.where(ideal, 0.0, speeds) * command_torque)
