"""duck-train's fast preset and the multi-seed benchmark: presets, staggered first episodes,
the KL-adaptive learning rate, stopping on a budget, and the benchmark's files and
aggregation (a tiny configuration; the real figures come from ``duck-benchmark``)."""

from __future__ import annotations

import csv
import json
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from agents.training.callbacks import KLAdaptiveLearningRate  # noqa: E402
from agents.training.config import resolve_config  # noqa: E402
from agents.training.native_vec_env import DuckSwimSB3VecEnv  # noqa: E402


def test_the_energy_preset_is_the_documented_energy_command():
    """``--preset energy`` resolves to exactly the settings of the energy command in
    docs/training.md (the fast preset with gamma 0.995, the env's energy weight 0.05 and
    its curriculum, 2.4 M steps); the env's weight stays the user's to change, and the
    curriculum then ends at the user's value."""
    by_flags = resolve_config(
        "ppo", overrides={"total_timesteps": 2_400_000,
                          "env_kwargs": {"energy_cost_weight": 0.05}},
        assignments=["hyperparams.gamma=0.995", "curriculum.energy_cost_weight.start=0",
                     "curriculum.energy_cost_weight.steps=[200000, 1200000]"])
    by_preset = resolve_config("ppo", preset="energy")
    assert by_preset.pop("preset") == "energy" and by_flags.pop("preset") == "fast"
    assert by_preset == by_flags
    heavier = resolve_config("ppo", preset="energy",
                             overrides={"env_kwargs": {"energy_cost_weight": 0.08}})
    assert heavier["env_kwargs"]["energy_cost_weight"] == 0.08
    assert heavier["curriculum"] == by_preset["curriculum"]
    assert resolve_config("ppo")["env_kwargs"] == {}  # the fast preset is untouched


def test_the_fast_preset_is_the_default_and_the_zoo_stays_reachable():
    fast = resolve_config("ppo")
    assert fast["preset"] == "fast" and fast["n_envs"] == 64
    assert fast["hyperparams"]["n_steps"] == 64 and fast["hyperparams"]["gamma"] == 0.99
    assert fast["stagger_episodes"] and fast["adaptive_lr"]["target_kl"] == 0.01
    zoo = resolve_config("ppo", preset="zoo")
    assert (zoo["n_envs"], zoo["hyperparams"]["n_steps"], zoo["hyperparams"]["gamma"],
            zoo["total_timesteps"]) == (4, 1024, 0.9999, 1_000_000)
    assert not zoo["stagger_episodes"] and zoo["adaptive_lr"] is None
    # a preset named in a config (a written run's config.yaml) is honoured
    assert resolve_config(None, overrides={"preset": "zoo"})["n_envs"] == 4
    with pytest.raises(ValueError, match="preset='quick' is not one of"):
        resolve_config("ppo", preset="quick")
    with pytest.raises(ValueError, match="presets are PPO settings"):
        resolve_config("sac", preset="zoo")
    with pytest.raises(ValueError, match="stagger_episodes needs the native VecEnv"):
        resolve_config("ppo", overrides={"vec_env": "dummy"})
    with pytest.raises(ValueError, match="adaptive_lr: unknown keys"):
        resolve_config("ppo", assignments=["adaptive_lr.target=0.02"])
    with pytest.raises(ValueError, match="stop must be null or a mapping"):
        resolve_config("ppo", assignments=["stop.steps=3"])


def test_staggered_first_episodes_are_truncations_at_evenly_spread_lengths():
    """legged_gym's random initial episode length, made even: of a T-step episode, sub-env
    i's first one is cut after T - i T / n steps, as a truncation (PPO bootstraps it, so the
    MDP is unchanged); every later episode runs the full T."""
    env = DuckSwimSB3VecEnv(4, stagger_episodes=True, episode_seconds=0.2)  # T = 10 steps
    steps = env.episode_steps()
    assert steps == 10
    env.seed(0)
    env.reset()
    ends: dict[int, list[int]] = {i: [] for i in range(4)}
    for t in range(1, 31):
        _, _, done, infos = env.step(np.zeros((4, 2), dtype=np.float32))
        for i in np.flatnonzero(done):
            assert infos[i]["TimeLimit.truncated"] is True
            assert infos[i]["terminal_observation"].shape == (18,)
            ends[int(i)].append(t)
    first = [steps - (i * steps) // 4 for i in range(4)]  # 10, 8, 5, 3
    for i in range(4):
        assert ends[i][0] == first[i]
        assert np.all(np.diff(ends[i]) == steps), ends[i]
    plain = DuckSwimSB3VecEnv(4, episode_seconds=0.2)
    plain.reset()
    for _ in range(9):
        assert not plain.step(np.zeros((4, 2), dtype=np.float32))[2].any()
    assert plain.step(np.zeros((4, 2), dtype=np.float32))[2].all()  # all at once
    env.close()
    plain.close()


def _fake_model(kl: float | None, rate: float):
    from stable_baselines3.common.utils import ConstantSchedule

    return SimpleNamespace(logger=SimpleNamespace(name_to_value={} if kl is None else
                                                  {"train/approx_kl": kl}),
                           lr_schedule=ConstantSchedule(rate), _current_progress_remaining=1.0)


@pytest.mark.parametrize("kl, expected", [(0.05, 1e-3 / 1.5), (0.001, 1.5e-3), (0.01, 1e-3),
                                          (None, 1e-3)])
def test_kl_adaptive_learning_rate_follows_rsl_rls_rule(kl, expected):
    """rsl_rl: KL above 2x its target divides the rate by 1.5, below half multiplies it;
    in between (or before the first update) it stays."""
    callback = KLAdaptiveLearningRate(target_kl=0.01)
    callback.model = _fake_model(kl, 1e-3)
    callback._on_rollout_start()
    assert callback.model.lr_schedule(1.0) == pytest.approx(expected)


def test_kl_adaptive_learning_rate_stays_in_its_bounds_and_refuses_bad_settings():
    callback = KLAdaptiveLearningRate(target_kl=0.01, min_lr=1e-4, max_lr=2e-3)
    callback.model = _fake_model(1.0, 1.1e-4)
    callback._on_rollout_start()
    assert callback.model.lr_schedule(1.0) == 1e-4
    callback.model = _fake_model(0.0, 1.9e-3)
    callback._on_rollout_start()
    assert callback.model.lr_schedule(1.0) == 2e-3
    with pytest.raises(ValueError, match="adaptive_lr.target_kl must be > 0"):
        KLAdaptiveLearningRate(target_kl=0.0)
    with pytest.raises(ValueError, match="min_lr"):
        KLAdaptiveLearningRate(target_kl=0.01, min_lr=1e-2, max_lr=1e-3)


def test_a_run_stops_at_its_wall_time_budget(tmp_path):
    """stop.wall_s: the first evaluation past the budget ends the run early."""
    from agents.training.sb3 import train

    config = resolve_config("ppo", assignments=[
        "total_timesteps=40000", "n_envs=8", "eval.freq=1024", "eval.episodes=1",
        "env_kwargs.episode_seconds=0.5", "stop.wall_s=0.01", "checkpoint_freq=100000"])
    summary = train(config, tmp_path / "run", progress_bar=False, final_eval=False)
    assert summary["num_timesteps"] < 40000
    with open(tmp_path / "run" / "eval_log.csv") as handle:
        assert len(list(csv.DictReader(handle))) == 1


def _synthetic_benchmark(folder, finals, steps_to=(3, 5, None, 4, 6)):
    """A benchmark folder of 5 seeds whose metric climbs by 1 m per evaluation from 0 m
    to its final value, reaching the 8.625-m threshold at the given evaluation."""
    (folder / "raw").mkdir(parents=True)
    runs = []
    for seed, final in enumerate(finals):
        name = f"ppo-fast_DuckSwim-v1_seed{seed}"
        with open(folder / "raw" / f"{name}.csv", "w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(["env_steps", "wall_s", "return", "metric"])
            for k in range(8):
                hit = steps_to[seed] is not None and k >= steps_to[seed]
                writer.writerow([1000 * (k + 1), 2.0 * (k + 1), 0.0,
                                 final if hit else min(k, 8.0)])
        runs.append({"name": name, "label": "PPO fast", "env_id": "duck_env/DuckSwim-v1",
                     "seed": seed, "metric": "30-s distance", "metric_unit": "m",
                     "threshold": 8.625, "raw_csv": f"raw/{name}.csv",
                     "env_steps_per_s": 1000.0 + seed,
                     "final": {"metric": final, "depth_change": 0.0, "lateral_drift": 0.0},
                     "last": {"metric": final}})
    (folder / "runs.json").write_text(json.dumps({"runs": runs, "threshold": 8.625}))


def test_aggregation_iqm_ci_and_time_to_threshold(tmp_path):
    """IQM of 5 runs = mean of the middle three (25 % trimmed each side); its bootstrap CI
    holds it and lies within the runs' range; steps and seconds to the threshold are the
    first evaluation reaching it, and a run that never does is counted out."""
    pytest.importorskip("rliable")
    from agents.benchmark.aggregate import aggregate

    finals = [9.0, 12.0, 2.0, 10.0, 11.0]
    _synthetic_benchmark(tmp_path, finals)
    summary = aggregate(tmp_path)["PPO fast on DuckSwim-v1"]
    assert summary["final_metric"]["iqm"] == pytest.approx(np.mean([9.0, 10.0, 11.0]))
    low, high = summary["final_metric"]["ci95"]
    assert min(finals) <= low <= summary["final_metric"]["iqm"] <= high <= max(finals)
    assert summary["reached"] == 4
    # evaluations k = 3, 5, 4, 6 (0-based) at 1000 (k + 1) steps, 2 (k + 1) s
    assert summary["steps_to_threshold"]["median"] == pytest.approx(5500.0)
    assert (summary["steps_to_threshold"]["min"], summary["steps_to_threshold"]["max"]) == \
        (4000.0, 7000.0)
    assert summary["wall_s_to_threshold"]["median"] == pytest.approx(11.0)
    text = (tmp_path / "summary.md").read_text()
    assert "PPO fast" in text and "4/5" in text
    for plot in ("learning_curves.png", "performance_profile.png"):
        assert (tmp_path / plot).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_benchmark_command_end_to_end_on_a_tiny_configuration(tmp_path):
    """CI's tiny benchmark: 1 seed, a few thousand steps, two algorithms (PPO and SAC);
    checks the files and the aggregation, not the figures."""
    pytest.importorskip("rliable")
    from agents.cli.benchmark import main

    out = tmp_path / "bench"
    main(["--settings", "ppo-fast", "sac", "--seeds", "0", "--out", str(out),
          "--set", "total_timesteps=2048", "--set", "n_envs=4", "--set", "eval.freq=1024",
          "--set", "eval.episodes=1", "--set", "env_kwargs.episode_seconds=1.0",
          "--set", "checkpoint_freq=100000", "--final-episodes", "1"])
    index = json.loads((out / "runs.json").read_text())
    assert [run["algo"] for run in index["runs"]] == ["ppo", "sac"]
    assert index["versions"]["stable_baselines3"] != "not installed"
    for run in index["runs"]:
        with open(out / run["raw_csv"]) as handle:
            rows = list(csv.DictReader(handle))
        assert rows and set(rows[0]) == {"env_steps", "wall_s", "return", "metric",
                                         "cost_of_transport"}
        assert np.isfinite(run["final"]["metric"]) and run["env_steps"] >= 2048
    summary = json.loads((out / "summary.json").read_text())
    assert len(summary) == 2
    # the open-loop baselines, scored as the gaits are (one 30-s episode here), on the
    # default env, DuckSwim-v2: the paper's drive at t0 = 1 s swims the README's 6.16 m,
    # bang-bang every 0.1 s 9.16 m in this seed's episode (mean 9.22, min 9.13 m over the 10 of
    # docs/benchmark_v2, with their reset noise; on v1 5.75 and 8.50 m)
    baselines = {row["baseline"]: row["final"] for row in index["baselines"]}
    assert {"paper-t0-1", "paper-t0-2", "bang-bang"} <= set(baselines)
    assert baselines["paper-t0-1"]["metric"] == pytest.approx(6.16, abs=0.01)
    assert baselines["bang-bang"]["metric"] == pytest.approx(9.16, abs=0.01)
    assert baselines["paper-t0-2"]["metric"] < baselines["paper-t0-1"]["metric"]
    assert "Open-loop references" in (out / "summary.md").read_text()
    # a second call with the same folder runs nothing again, nor scores the baselines again
    index["baselines"][0]["final"]["metric"] = 123.0  # a mark a new scoring would undo
    (out / "runs.json").write_text(json.dumps(index))
    main(["--settings", "ppo-fast", "sac", "--seeds", "0", "--out", str(out),
          "--set", "total_timesteps=2048", "--final-episodes", "1"])
    again = json.loads((out / "runs.json").read_text())
    assert len(again["runs"]) == 2
    assert again["baselines"][0]["final"]["metric"] == 123.0


def test_the_benchmark_runs_the_task_chain_and_judges_it_by_success(tmp_path):
    """The task settings end to end on a tiny configuration: the heading runs start from
    a clone of the steering controller, the waypoint runs from the heading gait of the
    same seed; each raw CSV's metric is the in-training success rate (a fraction), each
    gait is the validation's pick, judged over twice the final episodes; the task's
    baseline is scored beside them; the summary has a section per task."""
    pytest.importorskip("rliable")
    from agents.cli.benchmark import main

    out = tmp_path / "bench"
    main(["--settings", "ppo-heading", "ppo-waypoint", "--seeds", "0", "--out", str(out),
          "--set", "total_timesteps=2048", "--set", "n_envs=4", "--set", "eval.freq=1024",
          "--set", "eval.episodes=2", "--set", "env_kwargs.episode_seconds=1.0",
          "--set", "checkpoint_freq=1024", "--final-episodes", "1", "--clone-steps", "512",
          "--select-episodes", "2"])
    index = json.loads((out / "runs.json").read_text())
    heading, waypoint = index["runs"]
    assert (heading["setting"], waypoint["setting"]) == ("ppo-heading", "ppo-waypoint")
    assert "clones" in heading["started_from"]
    assert waypoint["started_from"] == str(out / heading["gait"])
    for run in index["runs"]:
        with open(out / run["raw_csv"]) as handle:
            metrics = [float(row["metric"]) for row in csv.DictReader(handle)]
        assert metrics and all(0.0 <= m <= 1.0 for m in metrics)
        assert run["gait"].endswith("selected") and run["selection"]["episodes"] == 2
        assert run["final"]["episodes"] == 2 and 0 <= run["final"]["successes"] <= 2
        assert run["metric"] == "success rate" and run["threshold"] == 0.9
    assert {row["baseline"] for row in index["baselines"]} == {"task-baseline"}
    text = (out / "summary.md").read_text()
    assert "## DuckHeading-v1" in text and "## DuckWaypoint-v1" in text


def test_a_setting_without_its_start_is_refused():
    from agents.benchmark.runs import cases

    with pytest.raises(ValueError, match="ppo-heading"):
        cases(["ppo-waypoint"], ["duck_env/DuckSwim-v1"], [0])
    assert [c[0] for c in cases(["ppo-waypoint", "ppo-heading"], [], [0])] == [
        "ppo-heading", "ppo-waypoint"]


def test_the_forward_reward_telescopes_to_the_distance_swum():
    """The basis of DuckSwim-v1's reward_threshold: the forward reward is the weight times
    the hull's x displacement per step over dt, so an episode's sum is weight × distance /
    dt exactly (a telescoping sum), 50 per metre at the default weight 1 and 20-ms step."""
    import gymnasium as gym

    from agents import SinusoidalPolicy

    env = gym.make("duck_env/DuckSwim-v1", episode_seconds=3.0)
    policy = SinusoidalPolicy(env, amplitude_deg=60, period_s=1.0)
    obs, info = env.reset(seed=0)
    x0, total, state, done = info["x_position"], 0.0, None, False
    while not done:
        action, state = policy.predict(obs, state)
        obs, _, terminated, truncated, info = env.step(action)
        total += info["reward_forward"]
        done = terminated or truncated
    env.close()
    distance = info["x_position"] - x0
    assert distance > 0.1
    assert total == pytest.approx(distance / 0.02, rel=1e-9)


@pytest.mark.parametrize(("env_id", "folder", "group", "distance"), [
    ("duck_env/DuckSwim-v1", "benchmark", "PPO fast on DuckSwim-v1", 1.5 * 5.75),
    ("duck_env/DuckSwim-v0", "benchmark_v0", "PPO fast on DuckSwim-v0", 1.5 * 1.245),
    ("duck_env/DuckSwim-v2", "benchmark_v2", "PPO fast on DuckSwim-v2", 1.5 * 6.159),
])
def test_registered_reward_threshold_is_the_committed_benchmarks(env_id, folder, group,
                                                                 distance):
    """A forward env's reward_threshold is the return at 1.5× the paper's drive on its
    vehicle read off its committed benchmark (docs/benchmark, _v0, _v2), and that
    return is the forward reward of that distance (50 per metre) less a control cost of at
    most 1e-3 × Σu² ≤ 1e-3 × 2 × 1500 = 3."""
    from pathlib import Path

    import gymnasium as gym

    summary = json.loads((Path(__file__).resolve().parents[1] / "docs" / folder /
                          "summary.json").read_text())
    assert summary[group]["threshold"] == pytest.approx(distance, abs=1e-3)
    fit = summary[group]["return_at_threshold"]
    assert gym.spec(env_id).reward_threshold == pytest.approx(fit["value"], abs=0.5)
    assert 50 * distance - 3.0 <= fit["value"] <= 50 * distance
    assert fit["slope"] == pytest.approx(50.0, rel=0.01) and fit["max_residual"] < 2.0


@pytest.mark.parametrize(("env_ids", "setting"), [
    (("duck_env/DuckHeading-v1", "duck_env/DuckHeadingOnboard-v1"), "ppo-heading"),
    (("duck_env/DuckWaypoint-v1", "duck_env/DuckWaypointOnboard-v1"), "ppo-waypoint"),
])
def test_a_task_envs_reward_threshold_is_a_return_every_benchmark_evaluation_above_passed(
        env_ids, setting):
    """A task env's reward_threshold (and its onboard variant's: the same reward) is the
    committed benchmark's ``return_for_success`` rounded up, and the law it states holds
    in the raw evaluation files themselves: every in-training evaluation whose mean return
    reached it passed the task in at least 90 % of its episodes, and some did reach it."""
    from pathlib import Path

    import gymnasium as gym

    folder = Path(__file__).resolve().parents[1] / "docs" / "benchmark"
    summary = json.loads((folder / "summary.json").read_text())
    fit = next(item["return_for_success"] for item in summary.values()
               if item["env_id"] == env_ids[0] and "return_for_success" in item)
    threshold = gym.spec(env_ids[0]).reward_threshold
    assert fit["value"] <= threshold <= fit["value"] + 1.0
    assert gym.spec(env_ids[1]).reward_threshold == threshold
    index = json.loads((folder / "runs.json").read_text())
    rows = []
    for run in index["runs"]:
        if run["setting"] == setting:
            with open(folder / run["raw_csv"]) as handle:
                rows += [(float(r["return"]), float(r["metric"]))
                         for r in csv.DictReader(handle)]
    above = [rate for ret, rate in rows if ret >= threshold]
    assert above and all(rate >= 0.9 for rate in above)
    assert len(rows) == fit["evaluations"]


def test_return_for_success_is_the_lowest_return_above_which_every_evaluation_passed():
    from agents.benchmark.aggregate import return_for_success

    def runs(*pairs):
        return [{"rows": [{"return": ret, "metric": rate} for ret, rate in pairs]}]

    fit = return_for_success(runs((10.0, 1.0), (9.0, 0.9), (8.0, 0.5), (7.0, 1.0)), 0.9)
    assert fit["value"] == 9.0 and fit["evaluations_at_or_above"] == 2
    assert fit["passing_below"] == 1 and fit["evaluations"] == 4
    assert np.isnan(return_for_success(runs((10.0, 0.5), (9.0, 1.0)), 0.9)["value"])
    # a failing evaluation at the same return as a passing one: the level sits above both,
    # whatever their order
    for order in (((9.0, 1.0), (9.0, 0.0)), ((9.0, 0.0), (9.0, 1.0))):
        assert return_for_success(runs((10.0, 1.0), *order), 0.9)["value"] == 10.0


def test_the_onboard_forward_env_shares_duckswims_reward_and_threshold():
    """DuckSwimOnboard-v1's reward_threshold is DuckSwim-v1's because its reward is the
    same function of the true state: the same seed and actions give the same rewards bit
    for bit whether the vehicle observes ground truth or its sensors."""
    import gymnasium as gym

    import duck_env

    truth = gym.make(duck_env.ENV_ID_V1)
    onboard = gym.make(duck_env.ENV_ID_V1, observation_mode="onboard")
    truth.reset(seed=3)
    onboard.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(200):
        action = rng.uniform(-1, 1, 2)
        assert truth.step(action)[1] == onboard.step(action)[1]
    assert (gym.spec(duck_env.ONBOARD_ENV_ID).reward_threshold
            == gym.spec(duck_env.ENV_ID_V1).reward_threshold == 429.0)


def test_the_vectorized_learning_curve_iqm_is_rliables():
    """The learning curves' IQM at every point is rliable's aggregate_iqm at that point."""
    pytest.importorskip("rliable")
    from rliable import metrics

    from agents.benchmark.aggregate import iqm_per_point

    scores = np.random.default_rng(0).normal(size=(5, 1, 7))
    expected = [metrics.aggregate_iqm(scores[..., i]) for i in range(7)]
    np.testing.assert_allclose(iqm_per_point(scores), expected, rtol=0, atol=1e-12)


def test_the_bootstrap_cis_are_reproducible_and_leave_numpys_global_rng_alone():
    """rliable's stratified bootstrap draws from NumPy's global RNG: the same scores give
    the same CI on every call, and the caller's global RNG state is put back."""
    pytest.importorskip("rliable")
    from agents.benchmark.aggregate import interval_estimate

    scores = [11.2721, 12.0329, 12.0789, 10.5127, 10.6623]  # the fast preset's finals, m
    np.random.seed(5)  # noqa: NPY002
    expected_next = np.random.random()  # noqa: NPY002
    np.random.seed(5)  # noqa: NPY002
    first, second = interval_estimate(scores), interval_estimate(scores)
    assert first == second
    assert np.random.random() == expected_next  # noqa: NPY002


def test_a_reward_weight_curriculum_ramps_the_training_env_only():
    """The training env's energy weight goes linearly from start to the env's own value
    over the scheduled steps; the evaluation env (another env) is left at the env's own."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import configure

    from agents.training.callbacks import RewardWeightCurriculum
    from agents.training.config import validate_curriculum

    venv = DuckSwimSB3VecEnv(2, energy_cost_weight=0.05)
    other = DuckSwimSB3VecEnv(1, energy_cost_weight=0.05)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, device="cpu")
    model.set_logger(configure(None, []))
    callback = RewardWeightCurriculum({"energy_cost_weight": {"start": 0.01,
                                                              "steps": [100, 300]}})
    callback.init_callback(model)
    callback.on_training_start({}, {})
    assert venv.venv.task.energy_cost_weight == pytest.approx(0.01)
    for steps, expected in ((50, 0.01), (200, 0.03), (300, 0.05), (10_000, 0.05)):
        model.num_timesteps = steps
        callback.on_rollout_start()
        assert venv.venv.task.energy_cost_weight == pytest.approx(expected)
    assert other.venv.task.energy_cost_weight == 0.05
    # the reward follows the weight: the energy term is the weight times the power drawn
    model.num_timesteps = 200
    callback.on_rollout_start()
    venv.reset()
    venv.step_async(np.ones((2, 2), dtype=np.float32))
    _, _, _, infos = venv.step_wait()
    drawn = np.maximum(infos[0]["electrical_power"], 0.0).sum()
    assert infos[0]["reward_energy"] == pytest.approx(-0.03 * drawn)
    with pytest.raises(ValueError, match="SwimForward has no reward weight 'speed_weight'"):
        venv.env_method("set_task_weights", speed_weight=0.0)
    assert venv.venv.task.energy_cost_weight == pytest.approx(0.03)  # left as it was
    with pytest.raises(ValueError, match=r"curriculum.energy_cost_weight.steps must be two"):
        validate_curriculum({"energy_cost_weight": {"start": 0.0, "steps": [300, 100]}})
    with pytest.raises(ValueError, match="not a task reward weight"):
        validate_curriculum({"gamma": {"start": 0.9, "steps": [0, 1]}})
    venv.close()
    other.close()


def test_single_envs_get_the_run_env_kwargs_without_the_vector_envs_own():
    """A run with ``--env num_threads=1`` (the native vector env's kernel threads) must
    still build its single envs (final comparison, gait figures): they do not take it."""
    import gymnasium as gym

    import duck_env
    from agents.training.settings import build_env_kwargs

    kwargs = {"num_threads": 1, "energy_cost_weight": 0.05}
    assert build_env_kwargs(kwargs) == kwargs
    single = build_env_kwargs(kwargs, single=True)
    assert single == {"energy_cost_weight": 0.05}
    gym.make(duck_env.ENV_ID, **single).close()


def test_task_gaits_chain_writes_its_files_and_counts_seeds(tmp_path):
    """The task-gait chain (clone, PPO from it, the task's comparison) on a tiny budget:
    each seed is indexed with its comparison's success counts, the summary counts seeds
    at the 18-of-20 bar scaled to the episodes run, a second call keeps indexed seeds, a
    run started from an earlier one's gaits clones nothing, and a task without a success
    test (the forward task) is refused."""
    from agents.benchmark.task_gaits import run_task_gaits, summary_table

    kwargs = {"assignments": ["total_timesteps=4096", "n_envs=4", "hyperparams.n_steps=512",
                              "eval.freq=2048"],
              "episodes": 1, "clone_steps": 800, "clone_epochs": 1}
    index = run_task_gaits("duck_env/DuckHeading-v1", [0], tmp_path, **kwargs)
    (run,) = index["runs"]
    assert run["seed"] == 0 and run["env_steps"] >= 4096
    assert run["successes"] == round(run["gait"]["success_rate"])
    assert (tmp_path / "runs" / "seed0" / "best").is_dir()
    table = (tmp_path / "summary.md").read_text()
    assert f"| 0 | {run['successes']}/1 |" in table
    assert f"{int(run['successes'] >= 1)} of 1 seeds at ≥ 1/1" in table
    assert table.startswith("# DuckHeading-v1 gaits on every seed")
    assert table.rstrip().endswith(summary_table(index))
    again = run_task_gaits("duck_env/DuckHeading-v1", [0], tmp_path, **kwargs)
    assert [(r["seed"], r["train_wall_s"]) for r in again["runs"]] == [(0, run["train_wall_s"])]
    # the waypoint task from the heading gait of the same seed (its bearing entries)
    waypoint = run_task_gaits("duck_env/DuckWaypoint-v1", [0], tmp_path / "waypoint",
                              start_from=tmp_path, **kwargs)
    assert waypoint["runs"][0]["started_from"] == str(tmp_path / "runs" / "seed0" / "best")
    assert not (tmp_path / "waypoint" / "clones").exists()
    with pytest.raises(ValueError, match="no task figures"):
        run_task_gaits("duck_env/DuckSwim-v1", [0], tmp_path / "forward")


def test_task_gait_selection_ranks_by_successes_then_return_then_earliest():
    """The selection's rule: more validation successes win whatever the return (these
    tasks' returns do not track their success tests); equal successes, the higher mean
    return; equal both, the earlier policy."""
    from agents.benchmark.task_gaits import pick

    scores = [{"policy": "a", "successes": 3, "mean_return": 90.0},
              {"policy": "b", "successes": 4, "mean_return": 10.0},
              {"policy": "c", "successes": 4, "mean_return": 10.0},
              {"policy": "d", "successes": 2, "mean_return": 500.0}]
    assert pick(scores)["policy"] == "b"
    assert pick(scores[2:])["policy"] == "c"
    assert pick([scores[0], {**scores[0], "policy": "e", "mean_return": 91.0}])["policy"] == "e"


def test_task_gaits_chain_selects_each_seeds_gait_on_validation_episodes(tmp_path):
    """``select_episodes``: every checkpoint and ``best/`` of a seed's run is scored on
    validation episodes whose seeds are none of the comparison's, the pick is copied to
    ``runs/seed<k>/selected`` (loadable), judged over the comparison's episodes as the gait
    was, and the summary counts seeds by the pick."""
    from agents.benchmark.task_gaits import VALIDATION_SEED, pick, run_task_gaits
    from agents.policies.loading import load_policy

    kwargs = {"assignments": ["total_timesteps=4096", "n_envs=4", "hyperparams.n_steps=512",
                              "eval.freq=2048", "checkpoint_freq=2048"],
              "episodes": 1, "clone_steps": 800, "clone_epochs": 1}
    index = run_task_gaits("duck_env/DuckWaypoint-v1", [0], tmp_path, select_episodes=1,
                           **kwargs)
    selection = index["runs"][0]["selection"]
    assert [s["policy"] for s in selection["scores"]] == ["2,048 steps", "4,096 steps", "best"]
    assert selection["first_seed"] == VALIDATION_SEED >= index["episodes"]
    assert selection["selected"] == pick(selection["scores"])["policy"]
    selected = tmp_path / "runs" / "seed0" / "selected"
    import duck_env

    env = duck_env.make("duck_env/DuckWaypoint-v1")
    load_policy(selected, env)
    env.close()
    assert selection["successes"] == round(selection["gait"]["success_rate"])
    table = (tmp_path / "summary.md").read_text()
    assert f"| {selection['successes']}/1 ({selection['selected']}) |" in table
    assert f"{int(selection['successes'] >= 1)} of 1 seeds at ≥ 1/1" in table


def test_the_evaluation_tallies_each_episodes_electrical_energy():
    """The evaluation's energy is the time integral of the servos' positive electrical
    power, episode by episode and env by env (E = Σ max(P, 0)·Δt over the 20-ms steps),
    its distance the end x position and its duration the episode's 0.5 s."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.evaluation import evaluate_policy

    from agents.training.callbacks import EvalEpisodes

    venv = DuckSwimSB3VecEnv(2, episode_seconds=0.5)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, device="cpu", seed=0)
    figures, by_hand = EvalEpisodes(), {0: [], 1: []}
    running = {0: 0.0, 1: 0.0}

    def both(locals_, globals_):
        figures(locals_, globals_)
        i, info = locals_["i"], locals_["info"]
        running[i] += np.maximum(info["electrical_power"], 0.0).sum() * 0.02
        if locals_["done"]:
            by_hand[i].append((running[i], info["x_position"]))
            running[i] = 0.0

    evaluate_policy(model, venv, n_eval_episodes=4, deterministic=False, callback=both,
                    warn=False)
    expected = np.array(sorted(by_hand[0] + by_hand[1]))
    assert len(figures.energies) == 4 and all(e > 0 for e in figures.energies)
    tallied = np.array(sorted(zip(figures.energies, figures.distances, strict=True)))
    np.testing.assert_allclose(tallied, expected, rtol=1e-12)
    assert figures.durations == pytest.approx([0.5] * 4)
    venv.close()

