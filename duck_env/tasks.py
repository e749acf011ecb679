"""What a DuckSwim env asks of the vehicle: the task, apart from the vehicle's physics.

A task (:class:`Task`) has per-vehicle state it draws at reset (a target, say), adds
entries to the observation, and turns one control step of a batch of vehicles
(:class:`StepResult`, read off the steppers' records) into rewards, their named terms and
terminations, vectorized over the batch. The single env is the batch of one; both envs
put every reward term into ``info`` as is, so a reward is always explained by its terms
(as Gymnasium's Swimmer-v5 does with ``reward_forward`` and ``reward_ctrl``).
:class:`SwimForward` is DuckSwim's; ``docs/extending.md`` shows how to add one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from gymnasium import spaces

if TYPE_CHECKING:
    from duck_env.model import ModelIndex
    from duck_env.stepping import StepOutputs


@dataclass(frozen=True)
class StepResult:
    """One control step of ``n`` vehicles (arrays with a leading batch axis).

    Attributes:
        x_velocity: (n,) hull displacement along world x over the step / dt (m/s).
        actions: (n, 2) the clipped actions.
        electrical_power: (n, 2) the servos' mean electrical power over the step (W), or
            ``None`` for an env without it (v0).
        outputs: the stepper's records after the step (row i: vehicle i), for tasks that
            need more of the state (hull pose ``xpos``/``xmat``, ``qpos``, ``qvel``, ...).
        index: where each quantity sits in the records' MuJoCo arrays.
    """

    x_velocity: np.ndarray
    actions: np.ndarray
    electrical_power: np.ndarray | None = None
    outputs: StepOutputs | None = None
    index: ModelIndex | None = None


class Task:
    """Base of the tasks: no state, no extra observation, never terminates; subclasses
    define :meth:`rewards` and override what they need. A task serves a batch of
    ``num_envs`` vehicles (1 for the single env); :meth:`bind` sizes its state first."""

    observation_size = 0  # entries the task appends to the observation

    def bind(self, num_envs: int) -> None:
        """Allocate per-vehicle state for ``num_envs`` vehicles (called once by the env,
        on its own copy of the task)."""
        object.__setattr__(self, "num_envs", int(num_envs))  # frozen dataclasses too

    def reset(self, i: int, rng: np.random.Generator) -> dict[str, float]:
        """Draw the task state of vehicle ``i`` at its reset from ``rng`` (after the
        vehicle's own start-state draws); what it returns goes into the reset ``info``."""
        return {}

    def observation(self, outputs: StepOutputs, index: ModelIndex) -> np.ndarray:
        """Task entries (num_envs, observation_size) of the observation."""
        return np.zeros((len(outputs.time), 0))

    def observation_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(low, high)`` of the task entries, each (observation_size,)."""
        return np.zeros(0), np.zeros(0)

    def rewards(self, step: StepResult) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """``(reward (n,), terms)`` of one control step; each term is (n,)."""
        raise NotImplementedError

    def terminated(self, step: StepResult) -> np.ndarray:
        """(n,) bool: the task is over for these vehicles (e.g. a target reached)."""
        return np.zeros(len(step.x_velocity), dtype=bool)


def with_task_entries(space: spaces.Box, task: Task) -> spaces.Box:
    """The observation ``Box`` ``space`` with ``task``'s entries appended."""
    if task.observation_size == 0:
        return space
    low, high = task.observation_bounds()
    return spaces.Box(np.concatenate([space.low, low]), np.concatenate([space.high, high]),
                      dtype=space.dtype)


def _finite(name: str, value: float, low: float = -math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    if not (math.isfinite(value) and value >= low):
        bound = "finite" if low == -math.inf else f"finite and >= {low:g}"
        raise ValueError(f"{name} must be {bound}, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class SwimForward(Task):
    """Swim forward along world x, cheaply: DuckSwim's task.

    ``reward = forward_reward_weight × x_velocity − ctrl_cost_weight × Σ action²
    − energy_cost_weight × Σ max(P, 0)``, P each servo's mean electrical power (W) in the
    step (regenerated power is not recovered). Terms: ``reward_forward``, ``reward_ctrl``
    (≤ 0) and, where the env reports electrical power, ``reward_energy`` (≤ 0).

    Raises ``ValueError`` naming the weight that is not finite (or negative, for the
    energy weight).
    """

    forward_reward_weight: float = 1.0
    ctrl_cost_weight: float = 1e-3
    energy_cost_weight: float = 0.0

    def __post_init__(self) -> None:
        _finite("forward_reward_weight", self.forward_reward_weight)
        _finite("ctrl_cost_weight", self.ctrl_cost_weight)
        _finite("energy_cost_weight", self.energy_cost_weight, low=0.0)

    def rewards(self, step: StepResult) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """``(reward (n,), terms)`` of one control step; each term is (n,)."""
        # (ndarray methods rather than np.sum: a single env calls this every 20 ms)
        forward = self.forward_reward_weight * np.asarray(step.x_velocity, dtype=np.float64)
        actions = np.asarray(step.actions)
        ctrl_cost = self.ctrl_cost_weight * (actions * actions).sum(axis=-1)
        reward = forward - ctrl_cost
        terms = {"reward_forward": forward, "reward_ctrl": -ctrl_cost}
        if step.electrical_power is not None:
            energy = self.energy_cost_weight * np.maximum(step.electrical_power, 0.0).sum(
                axis=-1)
            reward = reward - energy
            terms["reward_energy"] = -energy
        return reward, terms
