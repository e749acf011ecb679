"""DuckSwim's task: swim forward along world x, cheaply."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from duck_env.tasks.base import StepResult, Task, check_finite, control_cost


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
        check_finite("forward_reward_weight", self.forward_reward_weight)
        check_finite("ctrl_cost_weight", self.ctrl_cost_weight)
        check_finite("energy_cost_weight", self.energy_cost_weight, low=0.0)

    def rewards(self, step: StepResult) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """``(reward (n,), terms)`` of one control step; each term is (n,)."""
        # (ndarray methods rather than np.sum: a single env calls this every 20 ms)
        forward = self.forward_reward_weight * np.asarray(step.x_velocity, dtype=np.float64)
        ctrl_cost = control_cost(step.actions, self.ctrl_cost_weight)
        reward = forward - ctrl_cost
        terms = {"reward_forward": forward, "reward_ctrl": -ctrl_cost}
        if step.electrical_power is not None:
            energy = self.energy_cost_weight * np.maximum(step.electrical_power, 0.0).sum(
                axis=-1)
            reward = reward - energy
            terms["reward_energy"] = -energy
        return reward, terms
