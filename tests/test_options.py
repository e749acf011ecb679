"""The env options are written once (``duck_env.envs.options.EnvOptions``) and every face
reads them: the single env, the native vector env, ``duck_env.make``, pickling
(``EzPickle``) and the docs' env pages."""

from __future__ import annotations

import dataclasses
import pickle

import gymnasium as gym
import numpy as np
import pytest

import duck_env
from duck_env.envs.duck_swim import DuckSwimEnv, DuckSwimV1Env
from duck_env.envs.duck_swim_vector import DuckSwimV1VectorEnv, DuckSwimVectorEnv
from duck_env.envs.options import ALL_OPTIONS, V0, V1, EnvOptions, option_help
from duck_env.tasks import HoldHeading
from duck_env.vehicle.config import DuckConfig

GIVEN = {"episode_seconds": 2.0, "ctrl_cost_weight": 0.01, "reset_noise_scale": 0.005,
         "exclude_current_positions_from_observation": False, "width": 64, "height": 48}


@pytest.mark.parametrize("single, vector", [(DuckSwimEnv, DuckSwimVectorEnv),
                                            (DuckSwimV1Env, DuckSwimV1VectorEnv)])
def test_single_and_vector_env_resolve_the_same_options(single, vector):
    env, venv = single(**GIVEN), vector(num_envs=2, **GIVEN)
    assert env.options == venv.options == EnvOptions.of(single.version, **GIVEN)
    assert env.dt == venv.dt and env.episode_seconds == venv.episode_seconds == 2.0
    assert env.observation_space == venv.single_observation_space
    env.close()
    venv.close()


def test_version_records_hold_the_defaults_of_v0_and_v1():
    v0, v1 = EnvOptions.of(V0), EnvOptions.of(V1)
    assert v0.config == DuckConfig.v0() and v0.frame_skip == 4 and v0.reset_noise_scale == 0.01
    assert v1.config == DuckConfig() and v1.dt == pytest.approx(0.02)
    assert v1.reset_noise_scale == 1e-3
    assert V0.options == ALL_OPTIONS - {"energy_cost_weight", "task", "task_weights", "randomize",
                                        "observation_mode", "sensors", "latency",
                                        "observation_history", "privileged_observation"}
    assert V1.options == ALL_OPTIONS


@pytest.mark.parametrize("make", [
    lambda **kw: DuckSwimV1Env(**kw), lambda **kw: DuckSwimV1VectorEnv(num_envs=1, **kw),
    lambda **kw: duck_env.make(duck_env.ENV_ID, **kw)])
def test_an_unknown_option_is_refused_by_name(make):
    with pytest.raises(TypeError, match="energy_cost_weigth"):
        make(energy_cost_weigth=0.1)


@pytest.mark.parametrize("name", ["energy_cost_weight", "task", "randomize",
                                  "observation_mode"])
def test_v0_refuses_the_options_only_v1_has(name):
    value = {"energy_cost_weight": 0.1, "task": HoldHeading(), "randomize": True,
             "observation_mode": "onboard"}[name]
    for make in (DuckSwimEnv, lambda **kw: DuckSwimVectorEnv(num_envs=1, **kw)):
        with pytest.raises(TypeError, match=name):
            make(**{name: value})


@pytest.mark.parametrize("name, value, allowed", [
    ("frame_skip", 0, r"\[1, 2147483647\]"), ("frame_skip", True, "integer"),
    ("episode_seconds", -1.0, "> 0"), ("episode_seconds", float("nan"), "finite"),
    ("reset_noise_scale", 2.0, r"\[0, 1.0\]"), ("width", 0, ">= 1"),
    ("render_mode", "bogus", "human"), ("config", "v1", "DuckConfig"),
    ("ctrl_cost_weight", float("inf"), "finite"), ("energy_cost_weight", -1.0, ">= 0"),
])
def test_an_invalid_value_names_the_option_and_its_range(name, value, allowed):
    for make in (DuckSwimV1Env, lambda **kw: DuckSwimV1VectorEnv(num_envs=1, **kw)):
        if make is not DuckSwimV1Env and name in ("render_mode",):
            continue  # the vector env refuses any render_mode (its own message)
        with pytest.raises(ValueError, match=f"{name}.*{allowed}"):
            make(**{name: value})


def test_a_pickled_env_comes_back_with_its_options():
    """EzPickle keeps the options as given; the copy resolves them to the same values."""
    given = {key: value for key, value in GIVEN.items() if not key.endswith("_weight")}
    env = DuckSwimV1Env(task=HoldHeading(), **given)
    copy = pickle.loads(pickle.dumps(env))
    assert copy.options == env.options
    first, _ = env.reset(seed=3)
    again, _ = copy.reset(seed=3)
    assert np.array_equal(first, again)
    env.close()
    copy.close()


def test_make_sizes_the_time_limit_from_the_options():
    env = duck_env.make(duck_env.ENV_ID, episode_seconds=1.0,
                        config={"timestep": 0.000625})
    assert env.spec.max_episode_steps == 50  # 1 s of 20-ms steps, 32 substeps each
    assert env.unwrapped.options.frame_skip == 32
    env.close()


def test_the_docs_describe_every_option():
    """The env pages' Arguments tables read option_help(): it must cover every field."""
    assert set(option_help()) == {f.name for f in dataclasses.fields(EnvOptions)}
    page = (duck_env.__file__.rsplit("/", 2)[0] + "/docs/envs/duckswim-v1.md")
    text = open(page).read()
    for name in ALL_OPTIONS:
        assert f"| `{name}` |" in text


def test_the_vector_env_shortens_the_episode_to_its_step_limit():
    venv = gym.make_vec(duck_env.ENV_ID, num_envs=1, vectorization_mode="vector_entry_point",
                        max_episode_steps=10)
    assert venv.unwrapped.episode_seconds == pytest.approx(0.2)
    venv.close()


def test_task_weights_scale_the_tasks_reward_terms_and_nothing_else():
    """``task_weights`` sets a task's reward weight: with the same seed and actions the
    heading term scales by the weight (−w |e| / π per step, linear in w), the other terms
    and the dynamics stay bit for bit; a weight the task lacks is refused by name."""
    one = gym.make(duck_env.HEADING_ENV_ID)
    three = gym.make(duck_env.HEADING_ENV_ID, task_weights={"heading_weight": 3.0})
    one.reset(seed=4)
    three.reset(seed=4)
    rng = np.random.default_rng(1)
    for _ in range(100):
        action = rng.uniform(-1, 1, 2)
        obs1, _, _, _, info1 = one.step(action)
        obs3, _, _, _, info3 = three.step(action)
        np.testing.assert_array_equal(obs1, obs3)
        assert info3["reward_heading"] == pytest.approx(3.0 * info1["reward_heading"],
                                                        rel=1e-12)
        assert info3["reward_forward"] == info1["reward_forward"]
    assert info1["reward_heading"] < 0  # the term was exercised
    with pytest.raises(ValueError, match="no reward weight 'heading_wieght'"):
        gym.make(duck_env.HEADING_ENV_ID, task_weights={"heading_wieght": 3.0})
    with pytest.raises(ValueError, match="heading_weight"):
        gym.make(duck_env.HEADING_ENV_ID, task_weights={"heading_weight": float("nan")})
