"""Property-based fuzzing (Hypothesis) of configs, env kwargs and actions.

The property, for any input: a clear error (``ValueError``/``TypeError`` naming what was
wrong), or an env whose observations stay finite and inside the declared bounds, with
finite rewards, a divergence (if any) reported as such.
"""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from duck_env import DuckConfig, HullConfig, MechanismConfig, StopConfig

ENV_ID = "duck_env/DuckSwim-v1"
DERANDOMIZE = True  # the same examples on every run (set False locally to explore)
SECTIONS = {"": DuckConfig, "hull": HullConfig, "mechanism": MechanismConfig,
            "stops": StopConfig}
FIELDS = [(section, f.name) for section, cls in SECTIONS.items() for f in dataclasses.fields(cls)
          if f.name not in SECTIONS]

ODD = [None, "1.0", [1.0], (0.1, 0.0, 0.0), True, False, np.float32(0.5), np.int64(3),
       np.float16(2.0), np.float64(-1.0), np.bool_(True), "passive", "plate", 0, -1, 2**40]
VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-10.0, max_value=10.0),
    st.floats(min_value=1e-4, max_value=1.0),
    st.integers(-10, 10),
    st.sampled_from(ODD),
)
ACTIONS = st.lists(st.one_of(st.floats(-5.0, 5.0), st.floats(allow_nan=True, allow_infinity=True)),
                   min_size=2, max_size=2)
def fuzz(examples: int):
    """Seeded (derandomized) Hypothesis settings: the same examples on every run."""
    return settings(max_examples=examples, deadline=None, derandomize=DERANDOMIZE,
                    suppress_health_check=[HealthCheck.too_slow])


def config_with(section: str, name: str, value) -> DuckConfig:
    if section == "":
        return DuckConfig(**{name: value})
    nested = dataclasses.replace(getattr(DuckConfig(), section), **{name: value})
    return DuckConfig(**{section: nested})


def run_and_check(env: gym.Env, actions: list[list[float]], steps: int = 15) -> None:
    """Reset and step: finite observations inside the bounds, finite rewards; a
    non-finite action is refused with a ValueError naming the allowed range."""
    space = env.observation_space
    obs, _ = env.reset(seed=0)
    assert space.contains(obs), obs
    for k in range(steps):
        action = np.asarray(actions[k % len(actions)])
        if not np.isfinite(action).all():
            with pytest.raises(ValueError, match=r"allowed range \[-1, 1\]"):
                env.step(action)
            continue
        obs, reward, terminated, truncated, info = env.step(action)
        assert np.isfinite(obs).all() and space.contains(obs), obs
        assert math.isfinite(reward)
        if info["diverged"]:
            assert terminated
        if terminated or truncated:
            break


@fuzz(200)
@given(field=st.sampled_from(FIELDS), value=VALUES, actions=st.lists(ACTIONS, min_size=1,
                                                                       max_size=4))
def test_any_config_value_is_refused_by_name_or_gives_a_bounded_env(field, value, actions):
    section, name = field
    try:
        config = config_with(section, name, value)
        env = gym.make(ENV_ID, config=config)
    except (ValueError, TypeError) as error:
        assert name in str(error), (field, value, str(error))
        return
    run_and_check(env, actions)


KWARGS = ["frame_skip", "episode_seconds", "reset_noise_scale", "forward_reward_weight",
          "ctrl_cost_weight", "energy_cost_weight", "exclude_current_positions_from_observation",
          "randomize"]


@fuzz(120)
@given(name=st.sampled_from(KWARGS), value=VALUES, actions=st.lists(ACTIONS, min_size=1,
                                                                      max_size=4))
def test_any_env_kwarg_is_refused_by_name_or_gives_a_bounded_env(name, value, actions):
    if name == "frame_skip" and isinstance(value, (int, np.integer)) and value > 64:
        value = 64  # valid, but stepping 2**40 substeps would take days
    try:
        env = gym.make(ENV_ID, **{name: value})
    except (ValueError, TypeError) as error:
        assert name.split("_")[0] in str(error) or name in str(error), (name, value, error)
        return
    run_and_check(env, actions)


@fuzz(80)
@given(action=st.one_of(
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=4),
    st.sampled_from(ODD),
    st.builds(np.full, st.sampled_from([(2,), (1, 2), (2, 1), (3,)]),
              st.floats(-1e9, 1e9))))
def test_any_action_is_refused_clearly_or_applied_within_bounds(action):
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    try:
        obs, reward, *_ = env.step(action)
    except (ValueError, TypeError) as error:
        assert "action" in str(error)
        return
    assert env.observation_space.contains(obs) and math.isfinite(reward)
