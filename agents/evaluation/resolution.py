"""Is a trained gait resolved by the physics step? One episode under
:class:`duck_env.envs.ResolutionCheck`, closed loop, as ``duck-train`` reports it.

A learner can be rewarded for an integration error (``docs/physics.md#convergence``): of
five PPO gaits on DuckSwim-v2, two move their 30-s distance by −14 % and +10 % when the
physics step is halved. The check drives a half-step copy of the gait's env with the same
policy and reports the distance's change per halving; past the bound (2 %) the gait's
figure is not a property of the vehicle.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import duck_env
from duck_env.envs.resolution import DEFAULT_BOUND, ResolutionCheck


@dataclass(frozen=True)
class Resolution:
    """One episode's distance (m) at the env's physics step and at half of it, their
    relative change per halving, the bound it is judged by, whether it is past it, and
    which run diverged (``""``, ``"physics step"``, ``"half step"``; a diverged run is
    under-resolved)."""

    distance: float
    half_step_distance: float
    change: float
    bound: float
    under_resolved: bool
    diverged: str = ""

    def describe(self) -> str:
        """One line for a report."""
        verdict = ("UNDER-RESOLVED: the gait's figure rests on an integration error; check "
                   "it with scripts/convergence_study.py before reporting it"
                   if self.under_resolved else "resolved")
        if self.diverged:
            verdict = f"UNDER-RESOLVED: the run at the {self.diverged} diverged"
        return (f"half-step check (ResolutionCheck, 1 episode): {self.distance:.3f} m at the "
                f"physics step, {self.half_step_distance:.3f} m at half of it "
                f"({100 * self.change:+.2f} %, bound ±{100 * self.bound:g} %): {verdict}")

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def check_resolution(env_id: str, policy: Any, env_kwargs: dict | None = None, *,
                     seed: int = 0, bound: float = DEFAULT_BOUND) -> Resolution:
    """Run ``policy`` (SB3 ``predict``) for one seeded episode of ``env_id`` (with
    ``env_kwargs``) beside a closed-loop copy at half the physics step; the last step's
    figures. A run that diverges is reported so (``diverged``), not raised."""
    env = ResolutionCheck(duck_env.make(env_id, **dict(env_kwargs or {})), bound=bound,
                          policy=policy)
    try:
        observation, info = env.reset(seed=seed)
        start_x = float(info["x_position"])
        state, start, done = None, True, False
        while not done:
            action, state = policy.predict(observation, state=state, episode_start=[start],
                                           deterministic=True)
            start = False
            observation, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        diverged = ("physics step" if info.get("diverged")
                    else "half step" if info["half_step_diverged"] else "")
        return Resolution(float(info["x_position"]) - start_x, float(info["half_step_distance"]),
                          float(info["resolution_change"]), bound,
                          bool(info["under_resolved"]) or bool(diverged), diverged)
    finally:
        env.close()
