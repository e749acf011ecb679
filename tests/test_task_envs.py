"""DuckHeading-v1, DuckWaypoint-v1, domain randomization and the steering baseline."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import duck_env
from agents.evaluation.tasks import task_rollout
from agents.policies.steering import HeadingController
from duck_env.envs.duck_swim_vector import DuckSwimV1VectorEnv
from duck_env.tasks import HoldHeading, ReachWaypoint
from duck_env.tasks.base import hull_heading, wrap_angle
from duck_env.vehicle.randomization import Randomization

HEADING, WAYPOINT = duck_env.HEADING_ENV_ID, duck_env.WAYPOINT_ENV_ID


def test_task_envs_are_registered_with_their_tasks_and_pass_the_checkers():
    """Registration contract: ``gym.make`` gives each task on the v1 vehicle; Gymnasium's
    and stable-baselines3's env checkers accept both."""
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    for env_id, task, seconds, size in ((HEADING, HoldHeading, 30.0, 20),
                                        (WAYPOINT, ReachWaypoint, 60.0, 21)):
        env = gym.make(f"duck_env:{env_id}")
        assert isinstance(env.unwrapped.task, task)
        assert env.unwrapped.episode_seconds == seconds
        assert env.observation_space.shape == (size,)
        check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(gym.make(env_id), warn=False)


@pytest.mark.parametrize("env_id", [HEADING, WAYPOINT])
def test_task_native_vector_env_matches_single_envs(env_id):
    """One code path: ``gymnasium.make_vec`` (the native vector env, with the registered
    task) reproduces single envs of seeds 11, 12 bit for bit: draws, observations,
    rewards and the task's info."""
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
    obs, info = venv.reset(seed=11)
    envs = [gym.make(env_id) for _ in range(2)]
    rng = np.random.default_rng(2)
    for i, env in enumerate(envs):
        single_obs, single_info = env.reset(seed=11 + i)
        assert np.array_equal(single_obs, obs[i])
        assert np.array_equal(single_info["water_current"], info["water_current"][i])
    key = "heading_error" if env_id == HEADING else "distance_to_target"
    for _ in range(20):
        actions = rng.uniform(-1, 1, (2, 2))
        obs, rewards, _, _, info = venv.step(actions)
        for i, env in enumerate(envs):
            single_obs, reward, _, _, single_info = env.step(actions[i])
            assert np.array_equal(single_obs, obs[i]) and reward == rewards[i]
            assert single_info[key] == info[key][i]


def test_heading_observation_and_reward_follow_the_heading_error():
    """Geometry: the observed (sin e, cos e) is the wrapped difference of the commanded
    heading and the hull's (from its rotation matrix); the heading term is
    −w |e| / π, the forward term the velocity along the commanded heading."""
    env = gym.make(HEADING)
    task = env.unwrapped.task
    rng = np.random.default_rng(0)
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        assert -math.pi <= info["target_heading"] <= math.pi
        for _ in range(40):
            obs, reward, _, _, info = env.step(rng.uniform(-1, 1, 2))
        out, index = env.unwrapped.sim.stepper.outputs, env.unwrapped.sim.index
        error = wrap_angle(task.target - hull_heading(out, index))[0]
        assert info["heading_error"] == pytest.approx(error, abs=1e-12)
        assert obs[18:] == pytest.approx([math.sin(error), math.cos(error)], abs=1e-12)
        assert info["reward_heading"] == pytest.approx(-abs(error) / math.pi)
        psi = task.target[0]
        along = info["x_velocity"] * math.cos(psi) + info["y_velocity"] * math.sin(psi)
        assert info["reward_forward"] == pytest.approx(along, rel=1e-12, abs=1e-15)
        assert reward == pytest.approx(info["reward_heading"] + info["reward_forward"]
                                       + info["reward_ctrl"])


def test_waypoint_observation_is_the_bearing_error_and_the_distance():
    """Geometry: the observed (sin e, cos e, d) has e the target's bearing from the hull
    origin minus the hull's heading (wrapped) and d the horizontal distance, both from the
    recorded pose; for a hull yawed to face the target, e = 0."""
    env = gym.make(WAYPOINT)
    task, base = env.unwrapped.task, env.unwrapped
    rng = np.random.default_rng(1)
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        target = np.array([info["target_x"], info["target_y"]])
        assert obs[20] == pytest.approx(np.hypot(*target), abs=1e-9)  # starts at the origin
        for _ in range(40):
            obs, _, _, _, info = env.step(rng.uniform(-1, 1, 2))
        out, index = base.sim.stepper.outputs, base.sim.index
        offset = target - out.xpos[0, index.hull_body, :2]
        error = wrap_angle(math.atan2(offset[1], offset[0]) - hull_heading(out, index)[0])
        assert obs[18:] == pytest.approx([math.sin(error), math.cos(error),
                                          math.hypot(*offset)], abs=1e-12)
        assert obs[20] == pytest.approx(info["distance_to_target"], abs=1e-12)
    qpos = base.init_qpos
    bearing = math.atan2(task.target[0, 1], task.target[0, 0])
    qpos[3:7] = [math.cos(bearing / 2), 0.0, 0.0, math.sin(bearing / 2)]
    base.set_state(qpos, base.init_qvel)
    assert base._get_obs()[18:20] == pytest.approx([0.0, 1.0], abs=1e-12)


def test_hull_heading_of_a_yawed_hull():
    """Geometry: a hull yawed by ψ about world z reports heading ψ."""
    env = gym.make(duck_env.ENV_ID)
    env.reset(seed=0)
    base = env.unwrapped
    for psi in (0.3, -2.0, 3.0):
        qpos, qvel = base.init_qpos, base.init_qvel
        qpos[3:7] = [math.cos(psi / 2), 0.0, 0.0, math.sin(psi / 2)]
        base.set_state(qpos, qvel)
        assert hull_heading(base.sim.stepper.outputs, base.sim.index)[0] == pytest.approx(psi)


def test_steering_baseline_turns_to_and_holds_the_heading():
    """The baseline's claim: stroke-amplitude steering on the paper's drive reaches within
    10° of a commanded heading and holds it (seeds 0-1: 131° and -132°)."""
    env = gym.make(HEADING)
    controller = HeadingController(env)
    for seed in (0, 1):
        run, path = task_rollout(env, controller, seed)
        assert run.success and run.time_to_goal < 25.0 and run.hold_error_deg < 8.0
        assert run.path_length > 3.0 and not run.diverged


def test_waypoint_progress_reward_and_termination_on_arrival():
    """Task laws: the progress term is the decrease of the distance to the target over the
    step / dt; an episode with the target within reach ends, terminated, on arrival inside
    the radius with the bonus; the reset info gives the target and the current drawn."""
    task = ReachWaypoint(distance_range=(0.5, 0.5), current_speed=(0.0, 0.0))
    env = gym.make(WAYPOINT, task=task)
    obs, info = env.reset(seed=0)
    assert math.hypot(info["target_x"], info["target_y"]) == pytest.approx(0.5)
    assert np.array_equal(info["water_current"], np.zeros(3))
    controller = HeadingController(env)
    state, previous, done, terminated = None, info["distance_to_target"], False, False
    while not done:
        action, state = controller.predict(obs, state)
        obs, reward, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        progress = (previous - info["distance_to_target"]) / env.unwrapped.dt
        assert info["reward_progress"] == pytest.approx(progress, rel=1e-9, abs=1e-12)
        previous = info["distance_to_target"]
    assert terminated and info["distance_to_target"] < 0.2
    assert info["reward_arrival"] == 10.0 and info["time"] < 60.0


def test_waypoint_current_is_drawn_per_episode_within_its_range():
    """Task contract: each episode's current is horizontal with a speed inside
    ``current_speed``; it is the current the physics uses."""
    env = gym.make(WAYPOINT)
    speeds = []
    for seed in range(12):
        _, info = env.reset(seed=seed)
        current = info["water_current"]
        assert current[2] == 0.0
        speeds.append(math.hypot(current[0], current[1]))
        assert np.array_equal(env.unwrapped.sim.stepper.parameters[0, :3], current)
    assert 0.0 <= min(speeds) and max(speeds) <= 0.05 and np.std(speeds) > 0.005


def test_randomization_draws_within_ranges_reproducibly_and_per_vehicle():
    """Randomization contract: draws fall inside the documented ranges, reach the physics
    and the reset info, repeat under the same seed, and differ per sub-env of the native
    vector env, each sub-env matching the single env of its seed bit for bit."""
    ranges = Randomization()
    env = gym.make(duck_env.ENV_ID_V1, randomize=True)
    first = env.reset(seed=3)[1]
    again = env.reset(seed=3)[1]
    for key in ("water_density", "drag_scale", "added_mass_scale", "supply_voltage",
                "fin_mass_scale"):
        assert first[key] == again[key]
        low, high = getattr(ranges, key)
        assert low <= first[key] <= high
    assert np.hypot(*first["water_current"][:2]) <= ranges.current_speed[1]
    row = env.unwrapped.sim.stepper.parameters[0]
    assert row[3] * env.unwrapped.config.rho == pytest.approx(first["water_density"])
    assert row[7] == first["fin_mass_scale"] != 1.0
    venv = DuckSwimV1VectorEnv(num_envs=3, randomize=True)
    obs, info = venv.reset(seed=7)
    assert len(set(info["drag_scale"].tolist())) == 3
    actions = np.full((3, 2), 0.6)
    for _ in range(5):
        obs, *_ = venv.step(actions)
    for i in range(3):
        single = gym.make(duck_env.ENV_ID_V1, randomize=True)
        _, single_info = single.reset(seed=7 + i)
        assert single_info["drag_scale"] == info["drag_scale"][i]
        for _ in range(5):
            single_obs, *_ = single.step(actions[i])
        assert np.array_equal(single_obs, obs[i])


def test_randomization_off_draws_nothing_and_reports_nominal_water():
    """Seeding contract: without ``randomize`` the reset draws only the start state, so
    DuckSwim-v1's seeded episodes are those of before (the frozen trajectory test), and
    the reset info reports the nominal water."""
    env = gym.make(duck_env.ENV_ID)
    _, info = env.reset(seed=0)
    assert np.array_equal(info["water_current"], np.zeros(3))
    assert info["water_density"] == 1000.0
    assert (info["drag_scale"], info["added_mass_scale"], info["supply_voltage"],
            info["fin_mass_scale"]) == (1, 1, 1, 1)


@pytest.mark.parametrize("bad, message", [
    ({"drag_scale": (1.3, 0.8)}, r"randomize.drag_scale=.* must satisfy"),
    ({"supply_voltage": (0.9, 1.1)}, r"randomize.supply_voltage"),
    ({"wind": (0, 1)}, r"unknown randomize fields: \['wind'\]"),
])
def test_bad_randomization_names_the_field(bad, message):
    """Bad input: a clear error naming the field and its range."""
    with pytest.raises(ValueError, match=message):
        gym.make(duck_env.ENV_ID, randomize=bad)


def test_bad_task_settings_name_the_field():
    with pytest.raises(ValueError, match=r"heading_range"):
        HoldHeading(heading_range=4.0)
    with pytest.raises(ValueError, match=r"distance_range"):
        ReachWaypoint(distance_range=(3.0, 1.0))
    with pytest.raises(ValueError, match="HeadingController steers on"):
        HeadingController(gym.make(duck_env.ENV_ID))


@pytest.mark.parametrize("env_id, gait, kwargs", [
    (HEADING, "ppo_duckheading_v1", {}), (WAYPOINT, "ppo_duckwaypoint_v1", {}),
    (HEADING, "ppo_duckheading_v1_randomized", {"randomize": True})])
def test_committed_task_gaits_reproduce_their_reported_runs(env_id, gait, kwargs):
    """The committed DuckHeading-v1 and DuckWaypoint-v1 gaits (and the heading gait
    trained in randomized water, in randomized water): seeded episodes reproduce the time
    to the goal (within 10° of the heading; at the target) and the path their evaluation
    reports (same code, same seed: to 1e-6), and the claim holds on them: they get there
    sooner than the steering baseline."""
    import json
    from pathlib import Path

    from agents import load_policy

    folder = Path(__file__).resolve().parents[1] / "agents" / "pretrained" / gait
    reported = json.loads((folder / "eval" / "results.json").read_text())["policies"]
    gait_runs = next(value for key, value in reported.items() if key.startswith("PPO"))["runs"]
    baseline_runs = reported["steering baseline (paper's drive, t0 = 1 s)"]["runs"]
    env = gym.make(env_id, **kwargs)
    policy = load_policy(folder, env)
    for seed in (0, 1):
        run, _ = task_rollout(env, policy, seed)
        assert run.success and gait_runs[seed]["success"]
        assert run.time_to_goal == pytest.approx(gait_runs[seed]["time_to_goal"], rel=1e-6)
        assert run.path_length == pytest.approx(gait_runs[seed]["path_length"], rel=1e-6)
        assert run.time_to_goal < baseline_runs[seed]["time_to_goal"]
