"""Training smoke runs: PPO and SAC save, reload and evaluate; --resume continues."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

from agents import load_policy  # noqa: E402
from agents.cli.train import run  # noqa: E402
from agents.evaluation.rollouts import evaluate  # noqa: E402
from agents.training.config import learning_rate_schedule, resolve_config  # noqa: E402
from agents.training.run_files import latest_checkpoint, read_eval_log  # noqa: E402

ENV_ID = "duck_env:duck_env/DuckSwim-v0"
# A few thousand steps on 2-s episodes: enough to exercise every callback; on the zoo
# preset's 4 envs (dummy VecEnv: single envs in this process)
SMOKE_ANY_ALGO = ["--eval-freq", "1000", "--eval-episodes", "1", "--checkpoint-freq", "1000",
                  "--env", "episode_seconds=2.0", "--vec-env", "dummy", "--no-progress-bar",
                  "--set", "eval.final_episodes=1"]
SMOKE = ["--preset", "zoo", *SMOKE_ANY_ALGO]  # PPO's presets; SAC has its own defaults


def test_config_precedence(tmp_path):
    path = tmp_path / "cfg.yaml"
    path.write_text(yaml.safe_dump({"algo": "ppo", "hyperparams": {"n_steps": 512},
                                    "env_kwargs": {"ctrl_cost_weight": 0.01}}))
    cfg = resolve_config(None, path, {"seed": 3}, ["hyperparams.n_steps=256",
                                                   "env_kwargs.config.rho=1025"])
    assert cfg["hyperparams"]["n_steps"] == 256
    assert cfg["hyperparams"]["gamma"] == 0.99  # the fast preset's default kept
    assert cfg["seed"] == 3 and cfg["env_kwargs"]["ctrl_cost_weight"] == 0.01
    assert cfg["env_kwargs"]["config"] == {"rho": 1025}
    assert resolve_config("sac")["hyperparams"]["learning_starts"] == 10_000
    with pytest.raises(ValueError, match="unknown DuckConfig"):
        resolve_config(None, None, None, ["env_kwargs.config.bogus=1"])
    # 3e-4 is a string to YAML 1.1 (PyYAML) but a number to the person who typed it, in a
    # flag or anywhere in a YAML file
    path.write_text("hyperparams:\n  ent_coef: 1e-3\nenv_kwargs:\n  ctrl_cost_weight: 2e-3\n")
    from_file = resolve_config(None, path)
    assert from_file["hyperparams"]["ent_coef"] == 1e-3
    assert from_file["env_kwargs"]["ctrl_cost_weight"] == 2e-3
    assert resolve_config("ppo", assignments=["hyperparams.learning_rate=3e-4"])[
        "hyperparams"]["learning_rate"] == 3e-4
    assert learning_rate_schedule("3e-4") == 3e-4
    assert learning_rate_schedule("lin_1e-3")(0.5) == 5e-4


@pytest.mark.parametrize(
    "algo, extra",
    [("ppo", ["--hp", "n_steps=256", "--hp", "batch_size=128"]),
     ("ppo", ["--hp", "n_steps=256", "--hp", "batch_size=128", "--vec-env", "native"]),
     ("sac", ["--hp", "learning_starts=500", "--hp", "buffer_size=5000",
              "--hp", "batch_size=64"]),
     ("td3", ["--hp", "learning_starts=500", "--hp", "buffer_size=5000",
              "--hp", "batch_size=64", "--hp", "policy_kwargs={net_arch: [32, 32]}"])],
)
def test_smoke_train_save_reload_evaluate(tmp_path, algo, extra):
    run_dir = tmp_path / algo
    summary = run(["--algo", algo, "--total-timesteps", "2000", "--run-dir", str(run_dir),
                   "--export", str(tmp_path / "export"),
                   *(SMOKE if algo == "ppo" else SMOKE_ANY_ALGO), *extra])
    assert summary["num_timesteps"] >= 2000
    for folder in ("best", "final", "export"):
        base = tmp_path / "export" if folder == "export" else run_dir / folder
        assert (base / "model.zip").exists() and (base / "vecnormalize.pkl").exists()
        assert (base / "policy.pt").exists() and (base / "policy.json").exists()
        assert (base / "normalization.npz").exists()
    saved = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert saved["algo"] == algo and saved["env_kwargs"]["episode_seconds"] == 2.0
    assert len(read_eval_log(run_dir / "eval_log.csv")["timesteps"]) >= 2
    assert (run_dir / "eval" / "results.json").exists()
    assert (run_dir / "eval" / "comparison.png").exists()
    # the gait's half-step check: its two distances and their change, saved and stated
    resolution = json.loads((run_dir / "eval" / "results.json").read_text())["resolution"]
    assert np.isfinite([resolution["distance"], resolution["half_step_distance"]]).all()
    assert resolution["change"] == pytest.approx(
        (resolution["half_step_distance"] - resolution["distance"])
        / max(abs(resolution["distance"]), 1e-3))
    assert "half-step check" in (run_dir / "eval" / "results.md").read_text()
    assert (run_dir / "learning_curve.png").exists()
    assert any((run_dir / "tb").rglob("events.out.tfevents*"))
    if algo in ("sac", "td3"):  # only the newest replay buffer is kept
        assert len(list((run_dir / "checkpoints").glob("*replay_buffer*.pkl"))) == 1

    env = gym.make(ENV_ID, episode_seconds=2.0)
    policy = load_policy(tmp_path / "export", env)
    assert policy.config["algo"] == algo
    result = evaluate(env, policy, episodes=2, seed=0)
    assert np.isfinite(result.stats()["distance"]["mean"])
    # Batched prediction, as on a vector env.
    obs = np.stack([env.reset(seed=s)[0] for s in (0, 1)])
    actions, state = policy.predict(obs, episode_start=np.ones(2, bool))
    assert actions.shape == (2, 2) and np.all(np.abs(actions) <= 1) and state.shape == (2,)
    env.close()


def test_resume_continues_step_count(tmp_path):
    run_dir = tmp_path / "run"
    common = ["--hp", "n_steps=256", "--hp", "batch_size=128", "--no-final-eval", *SMOKE]
    run(["--total-timesteps", "1500", "--run-dir", str(run_dir), *common])
    steps, *_ = latest_checkpoint(run_dir)
    assert steps >= 1000
    # As if killed: the run's finished model is gone, only checkpoints remain.
    for path in (run_dir / "final").iterdir():
        path.unlink()
    (run_dir / "final").rmdir()
    steps, *_ = latest_checkpoint(run_dir)
    summary = run(["--resume", str(run_dir), "--total-timesteps", "3000", "--no-progress-bar",
                   "--no-final-eval"])
    assert summary["num_timesteps"] >= 3000
    assert summary["steps_this_session"] == summary["num_timesteps"] - steps
    log = read_eval_log(run_dir / "eval_log.csv")["timesteps"]
    assert np.all(np.diff(log) > 0) and log[-1] >= 3000  # one log, no duplicate rows
    assert yaml.safe_load((run_dir / "config.yaml").read_text())["total_timesteps"] == 3000
    assert len(list((run_dir / "tb").iterdir())) == 1  # TensorBoard continues the same run


def test_clock_wrapper_model_runs_on_bare_env(tmp_path):
    run_dir = tmp_path / "clock"
    run(["--total-timesteps", "512", "--run-dir", str(run_dir), "--set", "clock_period=0.5",
         "--hp", "n_steps=256", "--hp", "batch_size=128", "--no-final-eval", *SMOKE])
    env = gym.make(ENV_ID, episode_seconds=1.0)
    policy = load_policy(run_dir / "final", env)
    assert policy.clock_period == 0.5
    summary = evaluate(env, policy, episodes=1).summaries[0]
    assert summary.duration == pytest.approx(1.0)
    env.close()


def test_subproc_vec_env_steps():
    from agents.training.envs import make_vec_env

    venv = make_vec_env(resolve_config("ppo", assignments=["env_kwargs.episode_seconds=0.1"]),
                        n_envs=2, kind="subproc")
    try:
        obs = venv.reset()
        for _ in range(6):  # past the 5-step episode end: auto-reset works
            obs, rewards, dones, infos = venv.step(np.zeros((2, 2), np.float32))
        assert obs.shape == (2, 18) and "x_position" in infos[0]
    finally:
        venv.close()


def test_native_vec_env_matches_dummy_in_training_setup():
    """vec_env='native' is the same MDP as the default 'dummy': with the same seed and
    actions both give identical observations, rewards, dones and episode statistics."""
    from agents.training.envs import make_vec_env

    config = resolve_config("ppo", assignments=["env_kwargs.episode_seconds=0.1"])
    dummy = make_vec_env(config, n_envs=2, kind="dummy")
    native = make_vec_env(config, n_envs=2, kind="native")
    dummy.seed(7)
    native.seed(7)
    assert np.array_equal(dummy.reset(), native.reset())
    rng = np.random.default_rng(0)
    episodes = 0
    for _ in range(12):  # two 5-step episodes each
        actions = rng.uniform(-1, 1, (2, 2)).astype(np.float32)
        a, b = dummy.step(actions), native.step(actions)
        for x, y in zip(a[:3], b[:3], strict=True):
            assert np.array_equal(x, y)
        for info_a, info_b in zip(a[3], b[3], strict=True):
            if "episode" in info_a:
                episodes += 1
                # Monitor rounds the episode return to 6 decimals, VecMonitor does not
                assert info_a["episode"]["r"] == pytest.approx(info_b["episode"]["r"], abs=1e-6)
                assert info_a["episode"]["l"] == info_b["episode"]["l"]
    assert episodes == 4


def test_init_from_starts_at_the_given_policy(tmp_path):
    """Warm start (rl-zoo's --trained-agent): the new model starts with the given policy's
    network weights and observation statistics (its return statistics afresh, for a
    reward that may differ); a folder without a model is refused."""
    import pickle

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.training.run_files import MODEL_FILE
    from agents.training.sb3 import warm_start

    source = tmp_path / "source"
    run(["--total-timesteps", "512", "--run-dir", str(tmp_path / "a"), "--export", str(source),
         "--hp", "n_steps=128", "--hp", "batch_size=64", "--env-id", "duck_env/DuckSwim-v0",
         *SMOKE])
    saved = PPO.load(source / MODEL_FILE)
    with open(source / "vecnormalize.pkl", "rb") as handle:
        stats = pickle.load(handle)
    venv = VecNormalize(_sb3_env(), gamma=0.9999)
    fresh = PPO("MlpPolicy", venv, seed=1)
    warm_start(fresh, venv, source)
    for (name, a), (_, b) in zip(fresh.policy.state_dict().items(),
                                 saved.policy.state_dict().items(), strict=True):
        assert torch.equal(a, b), name
    assert np.array_equal(venv.obs_rms.mean, stats.obs_rms.mean)
    assert venv.ret_rms.count != stats.ret_rms.count  # the return statistics start afresh
    with pytest.raises(ValueError, match="init_from"):
        resolve_config(None, None, {"init_from": str(tmp_path)})


def _sb3_env():
    from stable_baselines3.common.vec_env import DummyVecEnv

    return DummyVecEnv([lambda: gym.make(ENV_ID, episode_seconds=2.0)])


def test_resume_skips_damaged_checkpoints_and_torn_logs(tmp_path):
    """Kill-safety: a checkpoint left empty or truncated by a kill (its model zip, or its
    VecNormalize pickle) is skipped for the newest whole one, with a warning; a torn last
    row of eval_log.csv is ignored; an empty config.yaml raises a ValueError naming it."""
    import pickle
    import zipfile

    from agents.training.run_files import read_config

    folder = tmp_path / "checkpoints"
    folder.mkdir()
    for steps in (1000, 2000, 3000):
        with zipfile.ZipFile(folder / f"rl_model_{steps}_steps.zip", "w") as archive:
            archive.writestr("data", "x" * 100)
        (folder / f"rl_model_vecnormalize_{steps}_steps.pkl").write_bytes(pickle.dumps(steps))
    assert latest_checkpoint(tmp_path)[0] == 3000
    (folder / "rl_model_3000_steps.zip").write_bytes(b"")  # killed while saving the model
    with pytest.warns(UserWarning, match="rl_model_3000_steps.zip is damaged"):
        assert latest_checkpoint(tmp_path)[0] == 2000
    pickled = folder / "rl_model_vecnormalize_2000_steps.pkl"
    pickled.write_bytes(pickled.read_bytes()[:-1])  # killed while saving the statistics
    with pytest.warns(UserWarning, match="damaged"):
        assert latest_checkpoint(tmp_path)[0] == 1000
    log = tmp_path / "eval_log.csv"
    log.write_text("timesteps,mean_return,std_return,mean_distance,std_distance,wall_s\n"
                   "1000,1.0,0.1,0.5,0.01,10.0\n2000,2.0,0.1,")
    assert read_eval_log(log)["timesteps"].tolist() == [1000.0]
    (tmp_path / "config.yaml").write_text("")
    with pytest.raises(ValueError, match="config.yaml holds no settings"):
        read_config(tmp_path / "config.yaml")


def test_runs_killed_at_random_moments_resume_and_keep_their_time(tmp_path):
    """Kill-safety, end to end: a duck-train run SIGKILLed twice at random moments (maybe
    mid-write of a checkpoint or of timing.json) and resumed each time ends as a
    consistent run: the step count only grows, every session (the killed ones too) is in
    timing.json with its time, and the final policy loads and acts."""
    import json
    import signal
    import subprocess
    import sys
    import time

    run_dir = tmp_path / "run"
    base = [sys.executable, "-m", "agents.cli.train", "--total-timesteps", "8000",
            "--hp", "n_steps=256", "--hp", "batch_size=128", "--no-final-eval",
            "--checkpoint-freq", "500", "--eval-freq", "2000", "--eval-episodes", "1",
            "--env", "episode_seconds=2.0", "--vec-env", "dummy", "--no-progress-bar",
            "--n-envs", "2", "--preset", "zoo"]
    rng = np.random.default_rng(0)
    steps_seen = [0]
    for attempt in range(3):
        command = base + (["--run-dir", str(run_dir)] if attempt == 0
                          else ["--resume", str(run_dir)])
        process = subprocess.Popen(command, stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL)
        if attempt < 2:
            deadline = time.time() + 120
            while time.time() < deadline and (latest_checkpoint(run_dir) or (0,))[0] <= \
                    steps_seen[-1]:
                time.sleep(0.2)  # this session has written a checkpoint
            time.sleep(rng.uniform(0.5, 3.0))
            process.send_signal(signal.SIGKILL)
            process.wait()
            checkpoint = latest_checkpoint(run_dir)
            assert checkpoint is not None
            steps_seen.append(checkpoint[0])
        else:
            assert process.wait(timeout=300) == 0
    timing = json.loads((run_dir / "timing.json").read_text())
    sessions = timing["sessions"]
    assert [s["complete"] for s in sessions][-1] is True
    assert len(sessions) == 3, sessions  # both killed sessions kept their record
    steps = [s["num_timesteps"] for s in sessions]
    assert steps == sorted(steps) and steps[-1] >= 8000
    assert steps_seen == sorted(steps_seen)
    assert timing["total_wall_s"] == pytest.approx(
        sum(s["wall_s_this_session"] for s in sessions), abs=0.2)
    policy = load_policy(run_dir / "final", gym.make(ENV_ID, episode_seconds=2.0))
    action, _ = policy.predict(np.zeros(18))
    assert action.shape == (2,) and np.isfinite(action).all()


def test_resume_takes_the_newest_sealed_checkpoint(tmp_path):
    """Kill-safety with manifests: a checkpoint counts only once its manifest (written
    last) is there and every file matches its recorded SHA-256; one killed before its
    seal, or whose file changed after it, is skipped with a warning."""
    import pickle
    import zipfile

    from agents.training.run_files import write_manifest

    folder = tmp_path / "checkpoints"
    folder.mkdir()
    for steps in (1000, 2000, 3000):
        model = folder / f"rl_model_{steps}_steps.zip"
        with zipfile.ZipFile(model, "w") as archive:
            archive.writestr("data", "x" * 100)
        stats = folder / f"rl_model_vecnormalize_{steps}_steps.pkl"
        stats.write_bytes(pickle.dumps(steps))
        if steps < 3000:  # 3000: killed after renaming, before the manifest
            write_manifest(model, steps, [model, stats])
    with pytest.warns(UserWarning, match="rl_model_3000_steps.zip is damaged"):
        assert latest_checkpoint(tmp_path)[0] == 2000
    (folder / "rl_model_vecnormalize_2000_steps.pkl").write_bytes(pickle.dumps("changed"))
    with pytest.warns(UserWarning, match="damaged"):
        assert latest_checkpoint(tmp_path)[0] == 1000
    assert (folder / "rl_model_1000_steps.json").exists()


def test_init_from_a_forward_gait_on_a_task_with_more_inputs_starts_as_that_gait(tmp_path):
    """Transfer contract: a forward gait (18 observation entries) started on DuckHeading-v1
    (20: the heading error's sin and cos appended) gets zero weights on the new entries,
    so before any update it acts exactly as the gait on the shared entries."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agents.training.sb3 import warm_start

    gait = Path(__file__).resolve().parents[1] / "agents" / "pretrained" / "ppo_duckswim_v1"
    venv = VecNormalize(DummyVecEnv([lambda: gym.make("duck_env/DuckHeading-v1")]))
    model = PPO("MlpPolicy", venv, device="cpu", seed=0)
    warm_start(model, venv, gait)
    source = load_policy(gait, gym.make("duck_env/DuckSwim-v1"))
    rng = np.random.default_rng(0)
    obs = np.stack([gym.make("duck_env/DuckSwim-v1").reset(seed=s)[0] for s in range(3)])
    obs = obs + rng.normal(0, 0.2, obs.shape)
    extra = rng.uniform(-1, 1, (3, 2))
    expected, _ = source.predict(obs)
    normalized = venv.normalize_obs(np.concatenate([obs, extra], axis=1))
    actions, _ = model.predict(normalized, deterministic=True)
    np.testing.assert_allclose(actions, expected, atol=1e-6)


def test_init_from_the_onboard_gait_on_the_onboard_heading_task_starts_as_that_gait():
    """Transfer contract with a privileged critic: the onboard forward gait (40 entries: 22
    sensor entries, 18 privileged) started on DuckHeadingOnboard-v1 (its heading error's
    sin and cos appended) keeps its weights, gets zero weights on the new entries and
    the new policy's own actor mask (the privileged entries still hidden), so it acts
    exactly as the gait; a source whose mask hides other entries is refused."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agents.policies.privileged import PrivilegedCriticPolicy, privileged_columns
    from agents.training.sb3 import expand_policy, warm_start

    gait = (Path(__file__).resolve().parents[1] / "agents" / "pretrained" /
            "ppo_duckswimonboard_v1")
    make = lambda: gym.make("duck_env/DuckHeadingOnboard-v1",  # noqa: E731
                            privileged_observation=True)
    probe = make()
    columns = privileged_columns(probe.unwrapped.observation_structure)
    venv = VecNormalize(DummyVecEnv([make]))
    model = PPO(PrivilegedCriticPolicy, venv, device="cpu", seed=0,
                policy_kwargs={"privileged": columns})
    warm_start(model, venv, gait)
    mask = model.policy.pi_features_extractor.mask
    assert columns == (22, 40) and mask[22:40].sum() == 0 and mask[40:].tolist() == [1, 1]
    forward = gym.make("duck_env/DuckSwimOnboard-v1", privileged_observation=True)
    source = load_policy(gait, forward)
    rng = np.random.default_rng(0)
    obs = np.stack([forward.reset(seed=s)[0] for s in range(3)])
    obs = obs + rng.normal(0, 0.2, obs.shape)
    expected, _ = source.predict(obs)
    normalized = venv.normalize_obs(np.concatenate([obs, rng.uniform(-1, 1, (3, 2))], axis=1))
    actions, _ = model.predict(normalized, deterministic=True)
    np.testing.assert_allclose(actions, expected, atol=1e-6)

    shifted = PPO(PrivilegedCriticPolicy, venv, device="cpu", seed=0,
                  policy_kwargs={"privileged": (20, 38)})
    with pytest.raises(ValueError, match="mask of .* differs"):
        expand_policy(shifted, venv, gait)
    assert torch.equal(shifted.policy.pi_features_extractor.mask[20:38], torch.zeros(18))


def test_a_clone_of_the_steering_baseline_acts_as_it_does(tmp_path):
    """Behaviour cloning contract: a PPO policy fitted to the steering baseline's actions
    on DuckHeading-v1 reproduces them on the states it was fitted on (mean error < 0.05
    of the action range) and is written as a policy folder that loads (safe format)."""
    from agents.policies.steering import HeadingController
    from agents.training.cloning import clone, rollout_dataset

    folder = clone("duck_env/DuckHeading-v1", tmp_path / "clone", steps=6000, num_envs=4,
                   epochs=10)
    env = gym.make("duck_env/DuckHeading-v1")
    policy = load_policy(folder, env)
    observations, actions, _ = rollout_dataset("duck_env/DuckHeading-v1", HeadingController,
                                               2000, 4, 0.99, seed=0)
    predicted, _ = policy.predict(observations)
    assert np.abs(predicted - actions).mean() < 0.05
    assert (folder / "policy.pt").exists() and policy.vecnormalize is not None


def test_a_dagger_round_labels_the_clones_own_states_with_the_baselines_actions():
    """DAgger's data (``rollout_dataset(actor=...)``): the actor drives the vehicles while
    the baseline labels each state; with the baseline as the actor the data equal plain
    rollouts bit for bit, with another actor (a constant stroke) the states differ but
    every label is still the baseline's action there (its clock running on)."""
    from agents.policies.steering import HeadingController
    from agents.training.cloning import rollout_dataset

    class Constant:
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            return np.full((len(observation), 2), 0.3), None

    env_id = "duck_env/DuckHeading-v1"
    plain = rollout_dataset(env_id, HeadingController, 800, 4, 0.99, seed=3)

    class Baseline:  # the baseline itself as the actor, with a clock of its own
        def __init__(self, policy):
            self.policy, self.clock, self.start = policy, None, np.ones(4, dtype=bool)

        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            action, self.clock = self.policy.predict(observation, self.clock, self.start)
            self.start = np.zeros(4, dtype=bool)  # (800 steps of 4 vehicles: no reset)
            return action, None

    from agents.training.native_vec_env import DuckSwimSB3VecEnv

    actor = Baseline(HeadingController(DuckSwimSB3VecEnv(4, env_id=env_id)))
    same = rollout_dataset(env_id, HeadingController, 800, 4, 0.99, seed=3, actor=actor)
    for a, b in zip(plain, same, strict=True):
        np.testing.assert_array_equal(a, b)
    other = rollout_dataset(env_id, HeadingController, 800, 4, 0.99, seed=3,
                            actor=Constant())
    assert not np.array_equal(other[0], plain[0])
    assert not np.allclose(other[1], 0.3)  # the labels are the baseline's, not the actor's


def test_dagger_rounds_fit_the_clone_on_the_aggregated_data(tmp_path, capsys):
    """``clone(dagger_rounds=k)``: each round adds ``steps`` states the clone reached,
    labelled by the baseline, and the clone is fitted on all of them; it is written as a
    policy folder that loads."""
    from agents.training.cloning import clone

    folder = clone("duck_env/DuckHeading-v1", tmp_path / "clone", steps=800, num_envs=4,
                   epochs=2, dagger_rounds=2, dagger_epochs=1)
    assert "cloned 2400 baseline steps" in capsys.readouterr().out
    assert load_policy(folder, gym.make("duck_env/DuckHeading-v1")) is not None


def test_a_clone_on_privileged_onboard_observations_hides_them_and_evaluates(tmp_path):
    """Cloning with env options: the steering baseline cloned on DuckHeadingOnboard-v1
    with privileged entries is a PrivilegedCriticPolicy (its actor mask hides the 18
    ground-truth entries) whose config keeps the options, and the task comparison runs
    it on the observation it was fitted on, beside the baseline on the plain one."""
    from agents.evaluation.tasks import compare
    from agents.training.cloning import clone
    from agents.training.config import resolve_config

    config = resolve_config("ppo", overrides={
        "env_id": "duck_env/DuckHeadingOnboard-v1", "seed": 0,
        "env_kwargs": {"privileged_observation": True}})
    folder = clone("duck_env/DuckHeadingOnboard-v1", tmp_path / "clone",
                   steps=2000, num_envs=4, epochs=2, config=config)
    env = gym.make("duck_env/DuckHeadingOnboard-v1", privileged_observation=True)
    policy = load_policy(folder, env)
    mask = policy.model.pi_features_extractor.mask  # the safe format loads the policy
    assert mask.shape == (42,) and mask[22:40].sum() == 0 and mask[:22].all()
    report = compare("duck_env/DuckHeadingOnboard-v1", [str(folder)], episodes=1, paths=0)
    assert len(report["policies"]) == 2
    for result in report["policies"].values():
        assert result["summary"]["episodes"] == 1 and not result["summary"]["diverged"]


def test_a_clone_does_not_depend_on_what_ran_before_it_in_the_process(tmp_path):
    """Reproducibility: a clone's weights are the same whatever torch thread count the
    process had before (a training run sets its config's; torch's sums differ by thread
    count), as they are for two clones of the same seed."""
    import torch

    from agents.training.cloning import clone

    weights = []
    for threads in (2, 1):
        torch.set_num_threads(threads)
        folder = clone("duck_env/DuckHeading-v1", tmp_path / f"clone{threads}", steps=1000,
                       num_envs=4, epochs=2, seed=1)
        weights.append(torch.load(folder / "policy.pt", weights_only=True))
    assert weights[0].keys() == weights[1].keys()
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])


def test_task_envs_get_their_own_hyperparameter_defaults():
    """Config precedence: a task env's defaults (gamma 0.99, gae_lambda 0.95) sit above the
    preset's (the zoo's 0.9999 and 0.98) and below every explicit setting."""
    heading = resolve_config("ppo", overrides={"env_id": "duck_env/DuckHeading-v1"},
                             preset="zoo")
    assert (heading["hyperparams"]["gamma"], heading["hyperparams"]["gae_lambda"]) == (0.99, 0.95)
    assert resolve_config("ppo", preset="zoo")["hyperparams"]["gamma"] == 0.9999
    explicit = resolve_config("ppo", overrides={"env_id": "duck_env/DuckHeading-v1"},
                              assignments=["hyperparams.gamma=0.999"], preset="zoo")
    assert explicit["hyperparams"]["gamma"] == 0.999


def test_a_resume_survives_eval_files_torn_by_a_kill(tmp_path):
    """A run SIGKILLed while SB3 writes evaluations.npz (in place) or while an eval_log.csv
    row is written leaves torn files; the resume keeps the whole rows up to its checkpoint,
    drops the torn one, and warns that the torn .npz's evaluations stay in the CSV only."""
    from types import SimpleNamespace

    from agents.training.run_files import append_eval_log
    from agents.training.sb3 import _rewind_eval_logs

    log = tmp_path / "eval_log.csv"
    for steps, ret in ((1000, 5.0), (2000, 9.0), (3000, 12.0)):
        append_eval_log(log, {"timesteps": steps, "mean_return": ret, "std_return": 0.0,
                              "mean_distance": ret / 50, "std_distance": 0.0, "wall_s": 1.0})
    with log.open("a") as handle:
        handle.write("4000,13.")  # a torn last row
    (tmp_path / "eval_npz").mkdir()
    whole = tmp_path / "eval_npz" / "evaluations.npz"
    np.savez(whole, timesteps=[1000, 2000, 3000], results=[[5.0], [9.0], [12.0]],
             ep_lengths=[[100], [100], [100]])
    whole.write_bytes(whole.read_bytes()[:40])  # torn mid-write
    callback = SimpleNamespace(best_mean_reward=-np.inf, evaluations_timesteps=[],
                               evaluations_results=[], evaluations_length=[])
    with pytest.warns(UserWarning, match="unreadable"):
        _rewind_eval_logs(tmp_path, callback, steps=2500)
    assert read_eval_log(log)["timesteps"].tolist() == [1000, 2000]
    assert callback.best_mean_reward == 9.0 and callback.evaluations_timesteps == []
    # a whole .npz is rewound to the checkpoint
    np.savez(whole, timesteps=[1000, 2000, 3000], results=[[5.0], [9.0], [12.0]],
             ep_lengths=[[100], [100], [100]])
    _rewind_eval_logs(tmp_path, callback, steps=2500)
    assert callback.evaluations_timesteps == [1000, 2000]
    assert callback.evaluations_results == [[5.0], [9.0]]
