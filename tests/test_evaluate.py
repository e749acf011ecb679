"""duck-evaluate: the plain baseline table, policy specs, reports and the committed policy."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from agents import SinusoidalPolicy
from agents.cli.evaluate import main
from agents.evaluation.rollouts import evaluate, gait_stats

ENV_ID = "duck_env:duck_env/DuckSwim-v0"
PRETRAINED_ROOT = Path(__file__).resolve().parents[1] / "agents" / "pretrained"
PRETRAINED = PRETRAINED_ROOT / "ppo_duckswim_v0"
V1_GAITS = ("ppo_duckswim_v1", "ppo_duckswim_v1_energy")


def test_plain_table_keeps_both_periods(capsys):
    main(["--seconds", "2"])
    out = capsys.readouterr().out
    assert "| period (s) | 2-s distance (m) |" in out
    rows = [line for line in out.splitlines() if line.startswith("| 2 |")
            or line.startswith("| 1 |")]
    assert len(rows) == 2


def test_gait_stats_of_the_baseline():
    env = gym.make(ENV_ID, episode_seconds=6.0, reset_noise_scale=0.0)
    policy = SinusoidalPolicy(env, amplitude_deg=60, period_s=1.0, phase_deg=90)
    gait = evaluate(env, policy, episodes=1).as_dict()["gait"]
    env.close()
    assert gait["period_s"] == pytest.approx(1.0, rel=0.03)
    assert gait["amplitude_deg"] == pytest.approx([60, 60], abs=6)
    assert gait["phase_right_minus_left_deg"] == pytest.approx(90, abs=8)  # right leads
    assert gait == gait_stats(evaluate(gym.make(ENV_ID, episode_seconds=6.0,
                                                reset_noise_scale=0.0), policy).trace)


def test_report_with_episodes_and_plots(tmp_path, capsys):
    main(["--policy", "baseline:period=1.0,amplitude=60", "--policy",
          "baseline:period=0.5,amplitude=40,phase=180", "--episodes", "2", "--seconds", "3",
          "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert "t0 = 0.5 s" in out and "± " in out
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["settings"]["reset_noise_scale"] == 1e-3  # the v1 env's default here
    first = results["policies"][0]
    assert first["episodes"] == 2 and first["seeds"] == [0, 1]
    for key in ("distance", "mean_speed", "mean_power", "cost_of_transport", "episode_return"):
        assert {"mean", "std"} <= set(first["stats"][key])
    assert first["stats"]["distance"]["std"] > 0  # reset noise differs between seeds
    assert abs(results["policies"][1]["gait"]["phase_right_minus_left_deg"]) > 150
    for name in ("results.md", "comparison.png", "distance.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_bad_spec_is_rejected():
    with pytest.raises(ValueError, match="unknown baseline key"):
        main(["--policy", "baseline:periodd=1", "--seconds", "1"])


@pytest.mark.skipif(not (PRETRAINED / "model.zip").exists(), reason="no committed policy")
def test_committed_policy_reproduces_its_reported_distance():
    pytest.importorskip("stable_baselines3")
    from agents import load_policy

    reported = json.loads((PRETRAINED / "eval" / "results.json").read_text())
    settings, trained, baseline = (reported["settings"], reported["policies"][0],
                                   reported["policies"][1])
    env = gym.make(ENV_ID, episode_seconds=settings["episode_seconds"],
                   reset_noise_scale=settings["reset_noise_scale"])
    policy = load_policy(PRETRAINED, env)
    result = evaluate(env, policy, episodes=1, seed=trained["seeds"][0])
    env.close()
    distance = result.summaries[0].distance
    assert distance == pytest.approx(trained["runs"][0]["distance"], rel=0.05)
    # The claim: under the same torque limit, >= 25 % farther than the paper's t0 = 1 s.
    assert distance >= 1.25 * baseline["stats"]["distance"]["mean"]
    assert np.isfinite(result.summaries[0].cost_of_transport)


@pytest.mark.parametrize("name", V1_GAITS)
def test_committed_v1_gaits_reproduce_their_reported_runs(name):
    """The committed v1 gaits: one seeded episode reproduces the distance and cost of
    transport their evaluation reports (same code, same seed: to 1e-6), and their claims
    hold against the paper's t0 = 1 s drive (the default gait >= 1.25x as far; the energy
    gait at least as far at a lower mechanical cost of transport)."""
    from agents import load_policy

    folder = PRETRAINED_ROOT / name
    reported = json.loads((folder / "eval" / "results.json").read_text())
    settings, trained, baseline = (reported["settings"], reported["policies"][0],
                                   reported["policies"][1])
    env = gym.make("duck_env:duck_env/DuckSwim-v1", episode_seconds=settings["episode_seconds"],
                   reset_noise_scale=settings["reset_noise_scale"])
    result = evaluate(env, load_policy(folder, env), episodes=1, seed=trained["seeds"][0])
    env.close()
    run = result.summaries[0]
    assert run.distance == pytest.approx(trained["runs"][0]["distance"], rel=1e-6)
    assert run.cost_of_transport == pytest.approx(trained["runs"][0]["cost_of_transport"],
                                                  rel=1e-6)
    paper = baseline["stats"]
    if name == "ppo_duckswim_v1":
        assert run.distance >= 1.25 * paper["distance"]["mean"]
    else:
        assert run.distance >= paper["distance"]["mean"]
        assert run.cost_of_transport < paper["cost_of_transport"]["mean"]


def test_loading_a_gait_into_another_env_version_warns():
    """Contract: a model loaded into an env version it was not trained on says so (the v0
    gait's config predates env_id and names DuckSwim-v0); the matching version is quiet."""
    import warnings

    from agents import load_policy

    with pytest.warns(UserWarning, match="trained on duck_env/DuckSwim-v0"):
        load_policy(PRETRAINED, gym.make("duck_env:duck_env/DuckSwim-v1"))
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        load_policy(PRETRAINED_ROOT / "ppo_duckswim_v1", gym.make("duck_env:duck_env/DuckSwim-v1"))
        load_policy(PRETRAINED, gym.make(ENV_ID))
