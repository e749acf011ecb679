"""ResolutionCheck (duck_env.envs.resolution): an open-loop stroke run again at half the
physics step beside the env, its distance's change per halving reported in ``info``."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import duck_env
from agents.paper.convergence import STRESS_STROKES, stroke_distance
from agents.policies.sinusoidal import SinusoidalPolicy
from duck_env import DuckConfig
from duck_env.envs.resolution import ResolutionCheck


def _episode(policy_of, seconds: float = 30.0, policy=None) -> tuple[dict, int]:
    env = ResolutionCheck(duck_env.make(duck_env.ENV_ID_V1, reset_noise_scale=0.0,
                                        episode_seconds=seconds), policy=policy)
    policy = policy_of(env)
    observation, _ = env.reset(seed=0)
    state, start, done, flagged = None, np.ones(1, dtype=bool), False, 0
    while not done:
        action, state = policy.predict(observation, state, start, deterministic=True)
        start = np.zeros(1, dtype=bool)
        observation, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        flagged += info["under_resolved"]
    env.close()
    return info, flagged


@pytest.mark.parametrize("name", list(STRESS_STROKES))
def test_the_shadow_is_the_vehicle_at_half_the_step_and_flags_the_stress_strokes(name):
    """Convergence under a halved step, measured beside the run: for each stroke of the
    stress set the shadow's 30-s distance is a DuckSwim-v1 env's at half the physics step
    driven by the same stroke (to 1e-9 m), its change per halving is over the 2 % bound
    (+4.6 %, +5.3 %, +18 %: docs/physics.md) and the steps past 0.1 m are flagged."""
    info, flagged = _episode(lambda env: STRESS_STROKES[name](env.unwrapped.dt))
    half = stroke_distance(name, dataclasses.replace(
        DuckConfig(), timestep=DuckConfig().timestep / 2))
    assert info["half_step_distance"] == pytest.approx(half, abs=1e-9)
    assert info["resolution_change"] > 0.02 and info["under_resolved"]
    assert flagged > 1000


def test_the_papers_drive_is_resolved():
    """The gentle drive converges (+0.2 % per halving): never flagged."""
    info, flagged = _episode(lambda env: SinusoidalPolicy(env.unwrapped, amplitude_deg=60.0,
                                                          period_s=1.0))
    assert 0.0 < info["resolution_change"] < 0.005 and flagged == 0


def test_a_feedback_policy_in_closed_loop_is_the_convergence_study():
    """Convergence under a halved step for a feedback policy: given the policy, the shadow
    is a half-step env it drives on its own observations, so its 30-s distance is the
    convergence study's half-step run (``distance_at``) to 1e-9 m: the committed default
    gait +1.07 % (resolved, never flagged; replayed open-loop it read −53 %), the CMA-ES
    stroke −4.2 % (flagged)."""
    from agents.paper.convergence import distance_at
    from agents.policies.loading import load_policy
    from agents.uncertainty.study import GAITS

    half_step = dataclasses.replace(DuckConfig(), timestep=DuckConfig().timestep / 2)
    changes = {}
    for label, folder in GAITS[::2]:  # PPO default, CMA-ES stroke
        probe = duck_env.make(duck_env.ENV_ID_V1)
        policy = load_policy(folder, probe)
        probe.close()
        info, flagged = _episode(lambda env, policy=policy: policy, policy=policy)
        assert info["half_step_distance"] == pytest.approx(
            distance_at("model", str(folder), half_step), abs=1e-9)
        changes[label] = (info["resolution_change"], flagged)
    assert 0.005 < changes["PPO default"][0] < 0.02 and changes["PPO default"][1] == 0
    assert changes["CMA-ES stroke"][0] < -0.02 and changes["CMA-ES stroke"][1] > 100


def test_bad_arguments_name_the_problem():
    env = duck_env.make(duck_env.ENV_ID_V1)
    with pytest.raises(ValueError, match="bound must be a number > 0"):
        ResolutionCheck(env, bound=0.0)
    with pytest.raises(ValueError, match="wraps a DuckSwim single env"):
        ResolutionCheck(gym.make("CartPole-v1"))
    with pytest.raises(ValueError, match="policy must have SB3's predict"):
        ResolutionCheck(env, policy=object())


def test_the_closed_loop_shadow_keeps_the_envs_control_step_and_wrappers():
    """The shadow is the env at half the physics step only: an explicit frame_skip (a
    10-ms control step here) is halved with the step, so both take the same control
    steps; an observation wrapper around the env (in its spec) wraps the shadow too; the
    shadow does not render."""
    from gymnasium.wrappers import TransformObservation

    class Scaled:
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            self.seen = observation
            return np.zeros(2), state

    base = duck_env.make(duck_env.ENV_ID_V1, frame_skip=8, reset_noise_scale=0.0)
    env = TransformObservation(base, lambda o: 2.0 * o, base.observation_space)
    policy = Scaled()
    checked = ResolutionCheck(env, policy=policy)
    shadow = checked._closed_loop
    assert shadow.unwrapped.dt == env.unwrapped.dt == 0.01
    assert shadow.unwrapped.sim.config.timestep == env.unwrapped.sim.config.timestep / 2
    assert isinstance(shadow, TransformObservation)
    observation, _ = checked.reset(seed=0)
    checked.step(np.zeros(2))
    np.testing.assert_array_equal(policy.seen.shape, observation.shape)
    assert shadow.unwrapped.render_mode is None
    checked.close()


def test_a_diverged_shadow_is_reported_as_under_resolved():
    """A shadow that diverges stands still; the wrapper says so (``half_step_diverged``)
    and flags the step under-resolved whatever the distances, so a late divergence cannot
    read as resolved."""
    env = ResolutionCheck(duck_env.make(duck_env.ENV_ID_V1, reset_noise_scale=0.0))
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.ones(2, np.float32))
    assert info["half_step_diverged"] is False
    env._shadow.stepper.outputs.status[0] = 1  # as a divergence flags it
    _, _, _, _, info = env.step(np.ones(2, np.float32))
    assert info["half_step_diverged"] is True and info["under_resolved"] is True
    env.close()


def test_check_resolution_reports_the_drive_as_the_convergence_study_does():
    """``agents.evaluation.resolution.check_resolution`` (duck-train's final check): the
    paper's drive on v2 is resolved, its change per halving the convergence study's
    +0.20 % to within the reset noise's effect, and the distances are the episode's."""
    from agents import SinusoidalPolicy
    from agents.evaluation.resolution import check_resolution

    env = duck_env.make(duck_env.ENV_ID_V2)
    policy = SinusoidalPolicy(env, amplitude_deg=60, period_s=1.0)
    env.close()
    result = check_resolution(duck_env.ENV_ID_V2, policy, {"reset_noise_scale": 0.0})
    assert not result.under_resolved and result.diverged == ""
    assert result.distance == pytest.approx(6.159, abs=2e-3)
    assert result.change == pytest.approx(0.0020, abs=5e-4)
    assert "resolved" in result.describe() and "UNDER" not in result.describe()
