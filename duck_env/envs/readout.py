"""Observations and ``info`` of a batch of vehicles, read off the stepper's records.

The records (:class:`duck_env.records.StepOutputs`) are the envs' one source of state:
the single env is a batch of one over them, the vector env a batch of N, so both observe,
reward and report through these functions. Arrays have a leading batch axis.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from duck_env.config import MechanismConfig
from duck_env.model import ModelIndex
from duck_env.observation import observation
from duck_env.records import StepOutputs
from duck_env.servo import electrical_power


def observe(outputs: StepOutputs, index: ModelIndex, include_position: bool) -> np.ndarray:
    """Observations (N, 18 or 21) of every simulation, as recorded after its last call."""
    return observation(index, outputs.qpos, outputs.qvel, outputs.xpos, outputs.xmat,
                       include_position)


def mean_power(outputs: StepOutputs) -> np.ndarray:
    """Mean shaft mechanical power (N, 2) (W) over each simulation's last call."""
    return outputs.power_sum / np.maximum(outputs.completed, 1)[:, None]


def mean_electrical_power(outputs: StepOutputs, mechanism: MechanismConfig,
                          power: np.ndarray | None = None) -> np.ndarray:
    """Mean electrical power (N, 2) (W) each servo drew over the last call
    (:func:`duck_env.servo.electrical_power`); ``power``: :func:`mean_power`, if known."""
    completed = np.maximum(outputs.completed, 1)[:, None]
    power = mean_power(outputs) if power is None else power
    return electrical_power(outputs.command_torque_sum / completed, power, mechanism)


def step_info(
    outputs: StepOutputs, index: ModelIndex, version: int, *, x_velocity: np.ndarray,
    power: np.ndarray, terms: dict[str, np.ndarray], electrical: np.ndarray | None,
    y_velocity: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """The per-step ``info`` of every simulation, each entry (N,) or (N, 2): clock and hull
    position, ``x_velocity`` (m/s), the reward ``terms``, the divergence flag, mechanical
    ``power`` (W) and, where given, ``electrical`` power (W), then the recorded
    diagnostics (:func:`recorded_diagnostics`). ``version`` 0 gives
    DuckSwim-v0's keys; from v1 on, ``y_velocity`` (m/s) and ``distance_from_origin`` (m,
    of the hull in the horizontal plane) as Swimmer-v5 has them."""
    info: dict[str, Any] = {
        "time": outputs.time.copy(),
        "x_position": outputs.xpos[:, index.hull_body, 0].copy(),
        "y_position": outputs.xpos[:, index.hull_body, 1].copy(),
        "x_velocity": np.asarray(x_velocity, dtype=np.float64),
        **terms,  # the task's reward terms, whatever they are
        "diverged": outputs.status.astype(bool),
        "power": power,
        # forces read 0 for a simulation reset or diverged in this call: the stepper's rule
        **recorded_diagnostics(outputs, index, version=version),
    }
    if electrical is not None:
        info["electrical_power"] = electrical
    if version >= 1:
        hull = outputs.xpos[:, index.hull_body]
        info["y_velocity"] = np.zeros(len(hull)) if y_velocity is None else np.asarray(
            y_velocity, dtype=np.float64)
        info["distance_from_origin"] = np.hypot(hull[:, 0], hull[:, 1])
    return info


def first_row(info: dict[str, np.ndarray]) -> dict[str, Any]:
    """A batch-of-one ``info`` as a single env's: (1,) entries as Python scalars, (1, k)
    entries as (k,) arrays."""
    return {key: value.item() if value.ndim == 1 else value[0] for key, value in info.items()}


def recorded_diagnostics(
    outputs: StepOutputs, index: ModelIndex, rows: int | slice = slice(None), version: int = 1,
) -> dict[str, np.ndarray]:
    """The per-step ``info`` diagnostics of simulations ``rows`` (an int: one, unbatched),
    read off a stepper's records: shaft and fin angles (rad), shaft speed (rad/s), servo
    output torque (N·m) and the command its drive applied (after its travel limit), fin
    thrust and hull drag (N), stop torques (N·m): the fin pairs' (bar + buffer) and, in
    v1, the shafts' end stops.

    ``version`` 0 gives ``DuckSwim-v0``'s keys (``fin_force``, ``stop_force*``, no shaft
    torque or speed); 1 the v1 names (``fin_thrust``, ``stop_torque*``).
    """
    stop = outputs.stop[rows]
    bar, buffer = stop[..., 0:2].copy(), stop[..., 2:4].copy()
    qpos = outputs.qpos[rows]
    pick = index.selectors  # slices (views): each entry below is copied
    if version == 0:
        return {
            "shaft_angle": qpos[..., index.shaft_qpos],
            "fin_angle": qpos[..., index.fin_a_qpos],
            "fin_force": outputs.fin_force[rows].copy(),
            "hull_drag": np.array(outputs.hull_drag[rows]),
            "stop_force": bar + buffer,
            "stop_force_bar": bar,
            "stop_force_buffer": buffer,
        }
    return {
        "shaft_angle": qpos[..., pick["shaft_qpos"]].copy(),
        "shaft_speed": outputs.qvel[rows][..., pick["shaft_dof"]].copy(),
        "shaft_torque": outputs.actuator_force[rows][..., pick["actuators"]].copy(),
        "servo_command": outputs.command[rows].copy(),
        "fin_angle": qpos[..., pick["fin_a_qpos"]].copy(),
        "fin_thrust": outputs.fin_force[rows].copy(),
        "hull_drag": np.array(outputs.hull_drag[rows]),
        "stop_torque": bar + buffer,
        "stop_torque_bar": bar,
        "stop_torque_buffer": buffer,
        "shaft_stop_torque": stop[..., 4:6].copy(),
    }
