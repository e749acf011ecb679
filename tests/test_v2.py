"""DuckSwim-v2: v1 with the fin plate law fitted to measured plates, and nothing else.

What the version claims is checked here against its definition and against physics; the
law itself is checked against the plates in ``tests/test_post_stall.py`` and the tank, and
the version's results are frozen in ``tests/test_frozen_versions.py``.
"""

from __future__ import annotations

import dataclasses
import json

import gymnasium as gym
import numpy as np
import pytest

import duck_env
from duck_env import DuckConfig


def _differences(a, b, prefix: str = "") -> dict[str, tuple]:
    """The fields (dotted) where two configs differ, with both values."""
    out = {}
    for field in dataclasses.fields(a):
        x, y = getattr(a, field.name), getattr(b, field.name)
        if dataclasses.is_dataclass(x):
            out.update(_differences(x, y, f"{prefix}{field.name}."))
        elif x != y:
            out[prefix + field.name] = (x, y)
    return out


def test_v2_is_the_current_version():
    """``duck_env.ENV_ID`` (duck-train's, duck-evaluate's, ``duck_env.make``'s default) is
    v2, the highest registered DuckSwim version (Gymnasium points v1's users to it)."""
    assert duck_env.make().unwrapped.options.config == DuckConfig.v2()
    assert gym.make("duck_env/DuckSwim-v2").unwrapped.options.config == DuckConfig.v2()
    from agents.training.config import resolve_config

    assert resolve_config()["env_id"] == "duck_env/DuckSwim-v2"


def test_v2s_vehicle_is_v1s_with_the_fitted_plate_law_only():
    """Version contract: the v2 vehicle differs from v1's in the three fields of the fitted
    plate law, set to its values, and in nothing else (every other coefficient, the
    step, the stops, the servo are v1's). v1 keeps its law: the stall angle's default
    is the fitted 16°, unused under v1's broadside cap, so two fields differ."""
    changed = _differences(DuckConfig(), DuckConfig.v2())
    assert set(changed) == {"mechanism.fin_lift_slope", "mechanism.fin_stall_law"}
    assert DuckConfig().mechanism.fin_stall_law == "cap"
    assert DuckConfig.v2().mechanism.fin_lift_slope == 2.63  # the fit's numbers
    assert DuckConfig.v2().mechanism.fin_stall_angle == 16.0
    env = gym.make(duck_env.ENV_ID_V2)
    assert env.unwrapped.options.config == DuckConfig.v2()
    assert env.unwrapped.dt == pytest.approx(0.02)
    env.close()


def test_v2_takes_v1s_options_and_answers_with_v1s_spaces_and_info():
    """Interface contract: code written for DuckSwim-v1 runs unchanged on v2. The same
    options, the same spaces and observation layout, the same info keys; v1's registry
    entry (horizon) too; and Gymnasium's own env checker passes."""
    from gymnasium.utils.env_checker import check_env

    v1, v2 = gym.make(duck_env.ENV_ID_V1), gym.make(duck_env.ENV_ID_V2)
    assert duck_env.version_of(duck_env.ENV_ID_V2).options == \
        duck_env.version_of(duck_env.ENV_ID_V1).options
    assert v1.observation_space == v2.observation_space
    assert v1.action_space == v2.action_space
    assert v1.unwrapped.observation_structure == v2.unwrapped.observation_structure
    assert gym.spec(duck_env.ENV_ID_V2).max_episode_steps == \
        gym.spec(duck_env.ENV_ID_V1).max_episode_steps
    infos = []
    for env in (v1, v2):
        env.reset(seed=0)
        infos.append(env.step(np.ones(2, np.float32))[-1])
    assert set(infos[0]) == set(infos[1])
    check_env(v2.unwrapped, skip_render_check=True)
    v1.close()
    v2.close()


def test_a_task_on_v2_gets_v2s_vehicle():
    """``task=`` on v2 keeps v2's fin law (the option is the version's, not v1's)."""
    env = gym.make(duck_env.ENV_ID_V2, task=duck_env.HoldHeading())
    assert env.unwrapped.options.config == DuckConfig.v2()
    env.reset(seed=0)
    env.step(np.zeros(2, np.float32))
    env.close()


def test_the_paper_drive_on_v2_swims_the_recorded_distance_and_further_than_on_v1():
    """The baseline's figure the v2 goal is built on (1.5 x the paper's drive at t0 = 1 s,
    ``agents.benchmark.settings.PAPER_DRIVE_DISTANCES[2]``) is what the drive swims on
    v2's vehicle, torque-driven through the servo for 30 s. The fitted law's circulation
    is weaker but its post-stall force lower only where the recovery stroke's trailing
    fins meet the flow at large angles, so the drive swims further than on v1 (5.75 m):
    the paddle's drag-based power stroke, at 60-90°, keeps its force."""
    from agents.benchmark.settings import PAPER_DRIVE_DISTANCES, threshold_of
    from agents.paper.experiment import run_metrics, run_torque

    metrics = run_metrics(run_torque(1.0, config=DuckConfig.v2()), 1.0, DuckConfig.v2())
    assert metrics.distance == pytest.approx(PAPER_DRIVE_DISTANCES[2], abs=1e-3)
    assert metrics.distance > PAPER_DRIVE_DISTANCES[1]
    assert threshold_of(duck_env.ENV_ID_V2) == pytest.approx(1.5 * PAPER_DRIVE_DISTANCES[2])
    # the paper's claim that the passive fins fold on the recovery holds on v2 as on v1
    assert metrics.recovery_folded_fraction >= 0.8


def test_register_task_puts_a_task_on_the_vehicle_asked_for():
    """``register_task(..., vehicle=2)`` builds the task on v2's vehicle; the default stays
    v1's (duck_env's own task envs); another value is refused, naming the allowed ones."""
    from duck_env.tasks import HoldHeading

    on_v2 = duck_env.register_task(HoldHeading(), "test_v2/HeadingOnV2-v0", vehicle=2)
    on_v1 = duck_env.register_task(HoldHeading(), "test_v2/HeadingOnV1-v0")
    assert duck_env.version_of(on_v2).default_config() == DuckConfig.v2()
    assert duck_env.version_of(on_v1).default_config() == DuckConfig()
    assert duck_env.version_of(duck_env.HEADING_ENV_ID).default_config() == DuckConfig()
    with pytest.raises(ValueError, match=r"vehicle must be one of \[1, 2\]"):
        duck_env.register_task(HoldHeading(), "test_v2/Bad-v0", vehicle=3)


def test_the_fast_presets_budget_is_1m_steps_on_v2_and_400k_elsewhere():
    """The default preset's budget follows the vehicle (agents.training.presets.
    VERSION_BUDGETS: v2's fin law needs 1 M steps where v1's needed 400k, docs/benchmark_v2),
    below a flag: ``--total-timesteps`` still wins, and the other presets keep theirs."""
    from agents.training.config import resolve_config

    assert resolve_config()["total_timesteps"] == 1_000_000  # the default env is v2
    for env_id in (duck_env.ENV_ID_V1, duck_env.HEADING_ENV_ID):
        assert resolve_config(overrides={"env_id": env_id})["total_timesteps"] == 400_000
    assert resolve_config(overrides={"total_timesteps": 5000})["total_timesteps"] == 5000
    assert resolve_config(preset="energy")["total_timesteps"] == 2_400_000


def test_the_committed_v2_gait_reproduces_its_run_stays_inside_the_vehicle_and_converges():
    """``agents/pretrained/ppo_duckswim_v2`` (seed 1 of the v2 benchmark): one seeded
    episode reproduces its reported distance (same code and seed: to 1e-6) and reaches the
    v2 goal, 1.5x the paper's drive; at every substep of 30 s its fins stay within 3° of
    their stops, its shafts within 3° of theirs, no fin point enters the hull and the
    servo stays on its torque-speed line; and halving the physics step moves its 30-s
    distance by at most 2 % (the convergence bound a reported gait must meet)."""
    from pathlib import Path

    from agents import load_policy
    from agents.benchmark.settings import threshold_of
    from agents.evaluation.limits import run_limits
    from agents.evaluation.rollouts import evaluate
    from agents.paper.convergence import distance_at

    folder = Path(__file__).resolve().parents[1] / "agents" / "pretrained" / "ppo_duckswim_v2"
    reported = json.loads((folder / "eval" / "results.json").read_text())
    trained = reported["policies"][0]
    env = gym.make(duck_env.ENV_ID_V2,
                   reset_noise_scale=reported["settings"]["reset_noise_scale"])
    run = evaluate(env, load_policy(folder, env), episodes=1,
                   seed=trained["seeds"][0]).summaries[0]
    assert run.distance == pytest.approx(trained["runs"][0]["distance"], rel=1e-6)
    assert run.distance >= threshold_of(duck_env.ENV_ID_V2)
    env.close()

    env = gym.make(duck_env.ENV_ID_V2, reset_noise_scale=0.0)
    limits = run_limits(env, load_policy(folder, env))
    env.close()
    assert limits.fin_below_buffer_deg <= 3.0 and limits.fin_past_bar_deg <= 3.0
    assert limits.shaft_past_stop_deg <= 3.0 and limits.fin_penetration_mm < 0.0
    torque = DuckConfig.v2().mechanism.torque_limit
    assert limits.max_torque <= torque * (1 + 1e-12)
    assert limits.max_power <= limits.peak_power_limit * (1 + 1e-9)

    config = DuckConfig.v2()
    coarse = distance_at("model", str(folder), config)
    fine = distance_at("model", str(folder), dataclasses.replace(config,
                                                                 timestep=config.timestep / 2))
    assert abs(coarse - fine) / abs(fine) <= 0.02


def test_a_dict_config_changes_the_versions_own_vehicle():
    """``config={...}`` (what a YAML file or ``--env config.*`` gives) changes the named
    fields of the version's vehicle: on v2 the fitted fin law stays; on v1 v1's; through
    duck-train's assignments too."""
    from agents.training.config import resolve_config
    from agents.training.settings import build_env_kwargs

    changes = {"mechanism": {"torque_limit": 1.5}}
    for env_id, base in ((duck_env.ENV_ID_V2, DuckConfig.v2()), (duck_env.ENV_ID_V1, DuckConfig())):
        env = duck_env.make(env_id, config=changes)
        expected = dataclasses.replace(base, mechanism=dataclasses.replace(
            base.mechanism, torque_limit=1.5))
        assert env.unwrapped.options.config == expected
        env.close()
    config = resolve_config(assignments=["env_kwargs.config.mechanism.torque_limit=1.5"])
    env = duck_env.make(config["env_id"], **build_env_kwargs(config["env_kwargs"], single=True))
    assert env.unwrapped.options.config.mechanism.fin_stall_law == "viterna"
    env.close()
    with pytest.raises(ValueError, match="bogus"):
        build_env_kwargs({"config": {"mechanism": {"bogus": 1.0}}})


def test_the_checks_run_the_vehicle_the_models_were_trained_on(tmp_path):
    """scripts/check_vehicle.py and convergence_study.py (``models_vehicle``): a v2 gait on
    v2's vehicle, a v1 gait and a stroke searched on v1 on v1's, the v0 gait on v0's, a
    named version over the models' own, and mixed vehicles refused; ``--env`` changes
    apply to that vehicle."""
    from pathlib import Path

    from agents.training.settings import models_vehicle, vehicle_from_assignments

    pretrained = Path(__file__).resolve().parents[1] / "agents" / "pretrained"
    assert models_vehicle([str(pretrained / "ppo_duckswim_v2")]) == DuckConfig.v2()
    assert models_vehicle([str(pretrained / "ppo_duckswim_v1"),
                           str(pretrained / "cma_stroke_duckswim_v1")]) == DuckConfig()
    assert models_vehicle([str(pretrained / "ppo_duckswim_v0")]) == DuckConfig.v0()
    assert models_vehicle([]) == DuckConfig()
    assert models_vehicle([str(pretrained / "ppo_duckswim_v1")], "v2") == DuckConfig.v2()
    with pytest.raises(ValueError, match="different vehicles"):
        models_vehicle([str(pretrained / "ppo_duckswim_v1"), str(pretrained / "ppo_duckswim_v2")])
    changed = vehicle_from_assignments(["config.mechanism.torque_limit=2.0"], DuckConfig.v2())
    assert changed.mechanism.torque_limit == 2.0
    assert changed.mechanism.fin_stall_law == "viterna"


def test_a_file_or_a_flag_beats_the_vehicles_budget(tmp_path):
    """The per-vehicle budget is the env's default: a YAML file's total_timesteps wins."""
    from agents.training.config import resolve_config

    path = tmp_path / "run.yaml"
    path.write_text("total_timesteps: 12345\n")
    assert resolve_config(yaml_path=path)["total_timesteps"] == 12345
    path.write_text("env_id: duck_env/DuckSwim-v1\n")
    assert resolve_config(yaml_path=path)["total_timesteps"] == 400_000


def test_register_task_refuses_an_id_already_on_another_vehicle():
    """Registering a task id again on another vehicle raises instead of silently keeping
    the first registration; the same call again is a no-op."""
    from duck_env.tasks import HoldHeading

    assert duck_env.register_task(HoldHeading()) == duck_env.HEADING_ENV_ID
    with pytest.raises(ValueError, match="registered on"):
        duck_env.register_task(HoldHeading(), vehicle=2)


def test_duck_evaluate_runs_the_models_on_the_env_they_were_trained_on():
    """``duck-evaluate --model ...`` without ``--env-id``: the models' own forward env when
    they agree (the v1 gaits' table is v1's), the current env otherwise."""
    from pathlib import Path

    from agents.cli.evaluate import models_env

    pretrained = Path(__file__).resolve().parents[1] / "agents" / "pretrained"
    assert models_env([str(pretrained / "ppo_duckswim_v1"),
                       str(pretrained / "ppo_duckswim_v1_energy")]) == duck_env.ENV_ID_V1
    assert models_env([str(pretrained / "ppo_duckswim_v2")]) == duck_env.ENV_ID_V2
    assert models_env([]) == duck_env.ENV_ID
    assert models_env([str(pretrained / "ppo_duckswim_v1"),
                       str(pretrained / "ppo_duckswim_v2")]) == duck_env.ENV_ID


def test_a_checkpoint_names_the_env_of_its_run(tmp_path):
    """``trained_env`` (duck-evaluate's and duck-view's default env, the checks' vehicle)
    finds a checkpoint's run config as ``load_policy`` does, one folder up; a folder that
    records no env is not taken for a v1 gait by duck-evaluate."""
    from agents.cli.evaluate import models_env
    from agents.policies.loading import trained_env

    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    (run / "config.yaml").write_text("env_id: duck_env/DuckSwim-v2\n")
    checkpoint = run / "checkpoints" / "rl_model_1_steps.zip"
    checkpoint.write_bytes(b"")
    assert trained_env(checkpoint)[0] == duck_env.ENV_ID_V2
    assert models_env([str(checkpoint)]) == duck_env.ENV_ID_V2
    bare = tmp_path / "bare"
    bare.mkdir()
    (bare / "model.zip").write_bytes(b"")
    assert models_env([str(bare)]) == duck_env.ENV_ID


def test_the_committed_v2_gait_does_not_hang_on_where_it_starts():
    """Sensitivity to the initial state (scripts/start_sensitivity.py): a start perturbed
    by 1e-7 (rad, m/s) moves the committed v2 gait's 30-s distance by under 0.5 %, so its
    resolved figure is a property of the gait, not of one start (the two unresolved v2
    benchmark seeds move by 3.6-4.9 %)."""
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(root / "scripts"))
    try:
        from start_sensitivity import distances
    finally:
        sys.path.remove(str(root / "scripts"))
    base, perturbed = distances(str(root / "agents" / "pretrained" / "ppo_duckswim_v2"),
                                (0.0, 1e-7))
    assert base > 9.0 and abs(perturbed / base - 1.0) < 0.005


def test_the_v2_open_loop_stroke_reproduces_its_score_and_is_the_step_error_it_is_said_to_be():
    """``agents/pretrained/cma_stroke_duckswim_v2``: scored as the search scored it (10
    seeded episodes on v2) it gives its recorded distance; halving the physics step costs
    it over 10 % while a perturbed start changes nothing (an open-loop stroke has no
    feedback to tip), which is how README and its own page tell an integration error from
    sensitivity."""
    import sys
    from pathlib import Path

    from agents.benchmark.scoring import gait_figures
    from agents.paper.convergence import distance_at
    from agents.policies.loading import trained_env

    root = Path(__file__).resolve().parents[1]
    folder = root / "agents" / "pretrained" / "cma_stroke_duckswim_v2"
    recorded = json.loads((folder / "stroke.json").read_text())["info"]["score"]
    assert trained_env(folder)[0] == duck_env.ENV_ID_V2
    scored = gait_figures(duck_env.ENV_ID_V2, folder, {}, episodes=10)
    assert scored["metric"] == pytest.approx(recorded["metric"], rel=1e-9)
    config = DuckConfig.v2()
    coarse = distance_at("model", str(folder), config)
    fine = distance_at("model", str(folder), dataclasses.replace(config,
                                                                 timestep=config.timestep / 2))
    assert fine / coarse - 1.0 < -0.10
    sys.path.insert(0, str(root / "scripts"))
    try:
        from start_sensitivity import distances
    finally:
        sys.path.remove(str(root / "scripts"))
    base, perturbed = distances(str(folder), (0.0, 1e-5))
    assert abs(perturbed / base - 1.0) < 1e-3
