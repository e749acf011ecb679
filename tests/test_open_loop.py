"""The open-loop stroke (agents.policies.stroke) and its CMA-ES search
(agents.training.open_loop): the Fourier series as written, clipping into square waves,
the policy-folder round trip, the batched search episodes equal to single-env rollouts."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import duck_env
from agents.evaluation.rollouts import rollout
from agents.policies.loading import load_policy
from agents.policies.stroke import FourierStroke, vector_size
from agents.training.open_loop import StrokeSearch, swim_distances

DT = 0.02


def test_the_command_is_the_clipped_fourier_series():
    # left: 0.2 + 0.5 cos(2πt/T) - 0.3 sin(4πt/T); right: a full-command sine
    coefficients = np.array([[0.2, 0.5, 0.0, 0.0, -0.3], [0.0, 0.0, 0.0, 1.0, 0.0]])
    stroke = FourierStroke(0.8, coefficients, DT)
    t = np.linspace(0.0, 2.0, 101)
    w = 2 * math.pi / 0.8
    expected_left = np.clip(0.2 + 0.5 * np.cos(w * t) - 0.3 * np.sin(2 * w * t), -1, 1)
    np.testing.assert_allclose(stroke.command(t)[:, 0], expected_left, atol=1e-12)
    np.testing.assert_allclose(stroke.command(t)[:, 1], np.sin(w * t), atol=1e-12)
    # periodic in T
    np.testing.assert_allclose(stroke.command(t + 0.8), stroke.command(t), atol=1e-9)
    # a large sine clips into a square wave of the same period
    square = FourierStroke(0.2, np.array([[0, 0, 50.0]] * 2), DT).command(t[1:50] * 0.2 + 0.001)
    assert set(np.unique(np.round(square, 6))) <= {-1.0, 1.0}


def test_predict_keeps_each_episodes_clock_and_holds_the_command_of_the_step_start():
    stroke = FourierStroke(0.4, np.array([[0, 0, 1.0], [0.1, 0.5, 0.0]]), DT)
    obs = np.zeros(18)
    actions, clocks = [], None
    for k in range(5):
        action, clocks = stroke.predict(obs, state=clocks, episode_start=np.array([k == 0]))
        actions.append(action)
    np.testing.assert_allclose(clocks, [5 * DT])
    np.testing.assert_allclose(np.array(actions), stroke.command(np.arange(5) * DT), atol=1e-6)
    batch, clocks = stroke.predict(np.zeros((3, 18)), state=np.array([0.0, 0.1, 0.2]))
    assert batch.shape == (3, 2) and batch.dtype == np.float32
    np.testing.assert_allclose(batch, stroke.command(np.array([0.0, 0.1, 0.2])), atol=1e-6)


def test_bad_strokes_are_refused_with_the_field_and_its_range():
    with pytest.raises(ValueError, match=r"period_s must be in \[0.1, 4.0\] s"):
        FourierStroke(0.05, np.zeros((2, 3)), DT)
    with pytest.raises(ValueError, match="coefficients must be finite, of shape"):
        FourierStroke(1.0, np.zeros((2, 4)), DT)
    with pytest.raises(ValueError, match="coefficients must be finite"):
        FourierStroke(1.0, np.full((2, 3), np.nan), DT)
    with pytest.raises(ValueError, match="takes 15 numbers"):
        FourierStroke.from_vector(np.zeros(14), 3, DT)
    with pytest.raises(ValueError, match="harmonics must be an integer >= 1"):
        vector_size(0)
    with pytest.raises(ValueError, match="start_periods must lie in"):
        StrokeSearch(start_periods=(5.0,))
    with pytest.raises(ValueError, match="popsize must be an integer >= 2"):
        StrokeSearch(popsize=1)


def test_a_stroke_folder_loads_as_a_policy_and_checks_the_control_step(tmp_path):
    x = np.arange(vector_size(2), dtype=float) / 10.0
    x[0] = 0.7
    stroke = FourierStroke.from_vector(x, 2, DT, info={"note": "test"})
    stroke.save(tmp_path / "stroke")
    env = gym.make(duck_env.ENV_ID, episode_seconds=1.0)
    loaded = load_policy(tmp_path / "stroke", env)
    assert isinstance(loaded, FourierStroke) and loaded.info == {"note": "test"}
    t = np.linspace(0, 3, 50)
    np.testing.assert_array_equal(loaded.command(t), stroke.command(t))
    FourierStroke(0.7, stroke.coefficients, 0.01).save(tmp_path / "other_dt")
    with pytest.raises(ValueError, match="made for a 0.01 s control step"):
        load_policy(tmp_path / "other_dt", env)
    env.close()


def test_the_searchs_batched_episodes_are_single_env_rollouts():
    """Each sub-env of the search's vector env swims what a single env reset with the same
    seed swims under the same stroke (the native vector env equals single envs)."""
    strokes = [FourierStroke(0.3, np.array([[0, 2.0, 1.0]] * 2), DT),
               FourierStroke(0.9, np.array([[0.1, 0.0, 1.0], [-0.1, 1.0, 0.0]]), DT)]
    venv = gym.make_vec(duck_env.ENV_ID, num_envs=2, vectorization_mode="vector_entry_point",
                        episode_seconds=2.0)
    distances = swim_distances(venv, strokes, seed=7)
    venv.close()
    env = gym.make(duck_env.ENV_ID, episode_seconds=2.0)
    singles = [rollout(env, stroke, seed=7)[0].distance for stroke in strokes]
    env.close()
    np.testing.assert_allclose(distances, singles, rtol=0, atol=1e-12)
    assert distances[0] != distances[1]


def test_a_tiny_search_returns_its_best_candidate_with_its_record():
    from agents.training.open_loop import search_stroke

    pytest.importorskip("cma")
    settings = StrokeSearch(harmonics=1, start_periods=(0.3,), generations=2, popsize=3,
                            env_kwargs={"episode_seconds": 1.0})
    stroke = search_stroke(settings, progress=False)
    record = stroke.info["search"]
    assert record["episodes"] == 6 == settings.episodes
    best = max(row["best_distance"] for row in stroke.info["history"])
    assert record["search_episode_distance"] == best
    venv = gym.make_vec(duck_env.ENV_ID, num_envs=3, vectorization_mode="vector_entry_point",
                        episode_seconds=1.0)
    again = swim_distances(venv, [stroke] * 3, seed=settings.seed)
    venv.close()
    assert again[0] == best  # the best candidate swims its recorded distance again
