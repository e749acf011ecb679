"""The native vector env against N single envs: same physics, seeds and autoreset."""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import pytest
from conftest import ENV_ID

import duck_env
from duck_env.envs.duck_swim_vector import (
    DuckSwimV1VectorEnv,
    DuckSwimV2VectorEnv,
    DuckSwimVectorEnv,
)
from duck_env.tasks import ReachWaypoint, Task

INFO_KEYS = ("fin_thrust", "stop_torque", "power", "hull_drag", "x_position", "time", "fin_angle",
             "reward_energy", "shaft_stop_torque", "electrical_power",
             "shaft_torque", "shaft_speed", "servo_command")


def _single_envs(n: int, **kwargs):
    return [gym.make(ENV_ID, **kwargs) for _ in range(n)]


@pytest.mark.parametrize(("env_id", "kind"), [("duck_env/DuckSwim-v1", DuckSwimV1VectorEnv),
                                              ("duck_env/DuckSwim-v0", DuckSwimVectorEnv),
                                              ("duck_env/DuckSwim-v2", DuckSwimV2VectorEnv)])
def test_make_vec_returns_native_vector_env(env_id, kind):
    """Registration contract: vector_entry_point gives the batched VectorEnv."""
    venv = gym.make_vec(env_id, num_envs=4, vectorization_mode="vector_entry_point")
    assert type(venv.unwrapped) is kind
    assert venv.observation_space.shape == (4, 18)
    assert venv.action_space.shape == (4, 2)
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    venv.close()


def test_trajectories_equal_single_envs_bitwise_through_autoreset():
    """Determinism across implementations: with seeds s+i and the same actions, every
    observation, reward, flag and info entry equals that of N single envs bit for bit,
    through two next-step autoresets (episode 0.5 s)."""
    n, seed = 3, 10
    venv = DuckSwimV1VectorEnv(num_envs=n, episode_seconds=0.5, energy_cost_weight=0.05)
    envs = _single_envs(n, episode_seconds=0.5, energy_cost_weight=0.05)
    obs, _ = venv.reset(seed=seed)
    assert np.array_equal(obs, np.stack([e.reset(seed=seed + i)[0] for i, e in enumerate(envs)]))
    rng = np.random.default_rng(0)
    pending = [False] * n
    resets = 0
    for _ in range(60):
        actions = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        obs, rewards, terminated, truncated, info = venv.step(actions)
        for i, env in enumerate(envs):
            if pending[i]:
                single_obs, single_info = env.reset()
                reward, term, trunc, pending[i] = 0.0, False, False, False
                resets += 1
            else:
                single_obs, reward, term, trunc, single_info = env.step(actions[i])
                pending[i] = term or trunc
            assert np.array_equal(obs[i], single_obs)
            assert (rewards[i], terminated[i], truncated[i]) == (reward, term, trunc)
            for key in INFO_KEYS:
                assert np.array_equal(info[key][i], single_info[key]), key
                assert info[f"_{key}"][i]
    assert resets == 2 * n


def test_per_env_seeds_differ_and_repeat():
    """Seeding: reset(seed=s) gives sub-env i the stream of seed s+i, so sub-envs differ
    from each other and the same seed repeats exactly."""
    venv = DuckSwimV1VectorEnv(num_envs=2)
    first, _ = venv.reset(seed=5)
    again, _ = venv.reset(seed=5)
    assert np.array_equal(first, again)
    assert not np.array_equal(first[0], first[1])


def test_bad_action_raises_and_out_of_range_clips():
    """Input contract: NaN in any sub-env's action raises; 5.0 acts as 1.0."""
    venv = DuckSwimV1VectorEnv(num_envs=2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        venv.step(np.array([[0.0, np.nan], [0.0, 0.0]]))
    a, b = DuckSwimV1VectorEnv(num_envs=2), DuckSwimV1VectorEnv(num_envs=2)
    a.reset(seed=0)
    b.reset(seed=0)
    assert np.array_equal(a.step(np.full((2, 2), 5.0))[0], b.step(np.ones((2, 2)))[0])


def test_diverged_sub_env_terminates_alone():
    """Divergence contract: one blown-up vehicle ends its own episode with
    info['diverged'] and a finite observation; the others keep swimming."""
    venv = DuckSwimV1VectorEnv(num_envs=2)
    venv.reset(seed=0)
    venv.batch.datas[1].qvel[6] = 1e6
    obs, _, terminated, truncated, info = venv.step(np.zeros((2, 2)))
    assert terminated.tolist() == [False, True]
    assert info["diverged"].tolist() == [False, True]
    assert np.isfinite(obs).all()
    obs, rewards, terminated, truncated, _ = venv.step(np.zeros((2, 2)))  # autoreset of 1
    assert not terminated.any() and rewards[1] == 0.0 and np.isfinite(obs).all()


def test_sb3_adapter_matches_dummy_vec_env():
    """SB3 semantics (same-step reset, terminal_observation, TimeLimit.truncated): the
    adapter over the native env equals SB3's DummyVecEnv of single envs bit for bit."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from agents.training.native_vec_env import DuckSwimSB3VecEnv

    n = 3
    reference = DummyVecEnv([lambda: gym.make(duck_env.ENV_ID, episode_seconds=0.5)] * n)
    native = DuckSwimSB3VecEnv(n, episode_seconds=0.5)
    reference.seed(3)
    native.seed(3)
    assert np.array_equal(reference.reset(), native.reset())
    rng = np.random.default_rng(1)
    finished = 0
    for _ in range(60):
        actions = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        ref, nat = reference.step(actions), native.step(actions)
        for a, b in zip(ref[:3], nat[:3], strict=True):
            assert np.array_equal(a, b)
        for i in np.flatnonzero(ref[2]):
            finished += 1
            assert np.array_equal(ref[3][i]["terminal_observation"],
                                  nat[3][i]["terminal_observation"])
            assert nat[3][i]["TimeLimit.truncated"] is True
    assert finished == 2 * n


def test_sb3_ppo_learns_on_adapter():
    """Integration: PPO with VecNormalize runs 2,048 steps on the adapter and its policy
    outputs finite actions."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from agents.training.native_vec_env import DuckSwimSB3VecEnv

    env = VecNormalize(DuckSwimSB3VecEnv(4, episode_seconds=2.0))
    model = PPO("MlpPolicy", env, n_steps=256, batch_size=256, n_epochs=2, seed=0, verbose=0)
    model.learn(2048)
    assert model.num_timesteps == 2048
    actions, _ = model.predict(env.reset(), deterministic=True)
    assert actions.shape == (4, 2) and np.isfinite(actions).all()


def test_cgroup_quotas_cap_the_default_thread_count(tmp_path):
    """Resource contract: the cgroup v2 CPU quotas on the path from the process's cgroup
    to the root are all read ("max" is no limit), so a container's 1.5-CPU quota caps
    the default thread count, not the host's core count."""
    from duck_env.simulation.cpus import _cgroup_cpu_quotas

    root = tmp_path / "cgroup"
    leaf = root / "kubepods" / "pod1"
    leaf.mkdir(parents=True)
    (root / "cpu.max").write_text("max 100000\n")
    (root / "kubepods" / "cpu.max").write_text("400000 100000\n")
    (leaf / "cpu.max").write_text("150000 100000\n")
    membership = tmp_path / "cgroup_membership"
    membership.write_text("1:cpu:/\n0::/kubepods/pod1\n")
    quotas = _cgroup_cpu_quotas(root, membership)
    assert sorted(quotas) == [1.5, 4.0]  # available_cpus takes ceil(min) = 2


def test_vector_env_names_its_arguments():
    """API contract: a misspelt argument raises TypeError (as the single env does) instead
    of passing silently; the autoreset mode is exposed and an unknown one is refused;
    ``max_episode_steps`` (what make_vec passes from a registry spec) ends the episode
    after that many steps, as TimeLimit does on the single env."""
    with pytest.raises(TypeError, match="energy_cost_weigth"):
        DuckSwimV1VectorEnv(num_envs=1, energy_cost_weigth=0.1)
    with pytest.raises(TypeError):
        gym.make(ENV_ID, energy_cost_weigth=0.1)
    venv = DuckSwimV1VectorEnv(num_envs=2, autoreset_mode="NextStep")
    assert venv.autoreset_mode is gym.vector.AutoresetMode.NEXT_STEP
    with pytest.raises(ValueError, match="autoreset_mode"):
        DuckSwimV1VectorEnv(num_envs=1, autoreset_mode="bogus")
    venv = DuckSwimV1VectorEnv(num_envs=2, max_episode_steps=5)
    venv.reset(seed=0)
    truncations = [venv.step(np.zeros((2, 2)))[3].copy() for _ in range(5)]
    assert not np.any(truncations[:4]) and truncations[4].all()
    with pytest.raises(ValueError, match="max_episode_steps"):
        DuckSwimV1VectorEnv(num_envs=1, max_episode_steps=0)


def test_disabled_autoreset_leaves_resets_to_the_caller():
    """Gymnasium's DISABLED autoreset (TorchRL's preferred mode): a finished sub-env keeps
    running until ``reset(options={"reset_mask": ...})`` resets it, and only it; the reset
    sub-env then matches a single env of its seed bit for bit, the other is untouched."""
    venv = DuckSwimV1VectorEnv(num_envs=2, autoreset_mode="Disabled", episode_seconds=0.1)
    assert venv.metadata["autoreset_mode"] is gym.vector.AutoresetMode.DISABLED
    assert DuckSwimV1VectorEnv(num_envs=1).autoreset_mode is gym.vector.AutoresetMode.NEXT_STEP
    venv.reset(seed=[3, 4])
    for _ in range(5):
        *_, truncated, info = venv.step(np.full((2, 2), 0.5))
    assert truncated.all()
    last, _, _, truncated, info = venv.step(np.full((2, 2), 0.5))  # no reset by itself
    assert truncated.all() and info["time"] == pytest.approx([0.12, 0.12])
    kept = venv.batch.outputs.qpos[1].copy()
    obs, info = venv.reset(seed=[7, 99], options={"reset_mask": np.array([True, False])})
    assert info["time"][0] == 0.0 and info["_time"].tolist() == [True, False]
    assert np.array_equal(venv.batch.outputs.qpos[1], kept)
    assert np.array_equal(obs[1], last[1])  # the sub-env not reset keeps its observation
    single = gym.make(ENV_ID, episode_seconds=0.1)
    single_obs, _ = single.reset(seed=7)
    assert np.array_equal(obs[0], single_obs)
    obs, *_ = venv.step(np.full((2, 2), -0.3))
    assert np.array_equal(obs[0], single.step(np.full(2, -0.3))[0])
    for mask in (np.array([False, False]), np.array([1, 0]), np.array([True])):
        with pytest.raises(ValueError, match="reset_mask"):
            venv.reset(options={"reset_mask": mask})


def test_bad_batches_are_rejected_before_anything_changes():
    """Input contract: a transposed (2, N) action batch raises instead of scrambling the
    sub-envs' actions; reset_at with an id out of range raises before resetting any
    sub-env; a frame_skip the kernel's C int cannot hold is refused."""
    venv = DuckSwimV1VectorEnv(num_envs=3)
    venv.reset(seed=0)
    venv.step(np.full((3, 2), 0.5))
    with pytest.raises(ValueError, match=r"shape \(3, 2\)"):
        venv.step(np.zeros((2, 3)))
    before = venv.batch.outputs.qpos.copy()
    with pytest.raises(IndexError, match="reset_at"):
        venv.reset_at(np.array([2, -1]))
    assert np.array_equal(venv.batch.outputs.qpos, before)
    with pytest.raises(ValueError, match="frame_skip"):
        DuckSwimV1VectorEnv(num_envs=1, frame_skip=2**31)


def test_an_env_refuses_use_after_close_and_from_two_threads():
    """Safety contract: step() after close() raises instead of stepping on; a vector env
    stepped from a second thread while a step runs raises a RuntimeError in that thread
    (it used to corrupt MuJoCo's data or crash), and the first thread's steps are
    unaffected."""
    import threading

    venv = DuckSwimV1VectorEnv(num_envs=64, num_threads=1)
    venv.reset(seed=0)
    errors, done = [], threading.Event()

    def hammer():
        while not done.is_set():
            try:
                venv.step(np.zeros((64, 2)))
            except RuntimeError as error:
                errors.append(str(error))

    other = threading.Thread(target=hammer)
    other.start()
    try:
        for _ in range(30):
            try:
                venv.step(np.zeros((64, 2)))
            except RuntimeError as error:
                errors.append(str(error))
    finally:
        done.set()
        other.join()
    assert errors and all("one thread at a time" in e for e in errors)
    assert np.isfinite(venv.batch.outputs.qpos).all()
    venv.close()
    with pytest.raises(RuntimeError, match="after close"):
        venv.step(np.zeros((64, 2)))
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    env.close()
    with pytest.raises(RuntimeError, match="after close"):
        env.step(np.zeros(2))


def _assert_same_info(native: dict, sync: dict, path: str = "info") -> None:
    """Two vector infos hold the same keys, masks and values (bit for bit)."""
    assert set(native) == set(sync), (path, set(native) ^ set(sync))
    for key, value in sync.items():
        mine = native[key]
        if isinstance(value, dict):
            _assert_same_info(mine, value, f"{path}[{key!r}]")
        elif value.dtype == object:  # final_obs: one array (or None) per sub-env
            for a, b in zip(mine, value, strict=True):
                assert (a is None and b is None) or np.array_equal(a, b), (path, key)
        else:
            assert mine.dtype == value.dtype and np.array_equal(mine, value), (path, key)


@pytest.mark.parametrize(("env_id", "task"), [
    ("duck_env/DuckSwim-v1", None), ("duck_env/DuckHeading-v1", None),
    ("duck_env/DuckWaypoint-v1", ReachWaypoint(distance_range=(0.0, 0.25))),
    ("duck_env/DuckHeadingOnboard-v1", None),
    ("duck_env/DuckWaypointOnboard-v1", ReachWaypoint(distance_range=(0.0, 0.25)))])
def test_same_step_autoreset_matches_gymnasiums_sync_vector_env(env_id, task):
    """Gymnasium's SAME_STEP autoreset: the step that finishes a sub-env resets it and
    returns the reset's observation and info rows, with the finished ones under
    final_obs / final_info; observations, rewards, flags and every info entry (masks,
    the reset's water and target draws, the nested final_info) equal those of
    Gymnasium's own SyncVectorEnv of single envs bit for bit, through time-limit resets
    (episodes of 0.3 s, randomized water), a divergence's reset and, on the waypoint task
    with targets within 0.25 m, arrivals (its reset draws new targets); also on onboard
    observations, whose noise and 0-40 ms delays are drawn per episode."""
    n, seed = 3, 4
    kwargs = {"episode_seconds": 0.3, "randomize": True, **({"task": task} if task else {})}
    native = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point",
                          autoreset_mode=gym.vector.AutoresetMode.SAME_STEP, **kwargs)
    sync = gym.vector.SyncVectorEnv([lambda: gym.make(env_id, **kwargs)] * n,
                                    autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    assert native.metadata["autoreset_mode"] is gym.vector.AutoresetMode.SAME_STEP
    obs, info = native.reset(seed=seed)
    sync_obs, sync_info = sync.reset(seed=seed)
    assert np.array_equal(obs, sync_obs)
    _assert_same_info(info, sync_info)
    rng = np.random.default_rng(0)
    finished = arrived = 0
    for k in range(40):
        actions = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        if k == 7:  # one sub-env diverges and is reset in the same step
            native.unwrapped.batch.datas[1].qvel[0] = 1e4
            sync.envs[1].unwrapped.data.qvel[0] = 1e4
        obs, rewards, terminated, truncated, info = native.step(actions)
        sync_obs, sync_rewards, sync_terminated, sync_truncated, sync_info = sync.step(actions)
        assert np.array_equal(obs, sync_obs)
        assert np.array_equal(rewards, sync_rewards)
        assert np.array_equal(terminated, sync_terminated)
        assert np.array_equal(truncated, sync_truncated)
        _assert_same_info(info, sync_info)
        finished += int((terminated | truncated).sum())
        if terminated.any():  # the finished rows' own flags are in final_info now
            arrived += int((terminated & ~info["final_info"]["diverged"]).sum())
    assert finished >= 2 * n + 1  # every sub-env reset more than once, one by divergence
    assert arrived > 0 if task is not None else arrived == 0


def test_sb3_adapter_refuses_an_autoreset_mode_of_its_own():
    """The SB3 adapter resets finished sub-envs itself (SB3's same-step reset, through
    reset_at), so it needs the env's next-step mode and names the argument otherwise."""
    from agents.training.native_vec_env import DuckSwimSB3VecEnv

    with pytest.raises(ValueError, match="autoreset_mode must be NextStep"):
        DuckSwimSB3VecEnv(2, autoreset_mode="SameStep")
    assert DuckSwimSB3VecEnv(2, autoreset_mode="NextStep").num_envs == 2


@dataclass(frozen=True)
class _EndsAfterFiveSteps(Task):
    """A task whose ``terminated`` returns its own state array (allowed by the seam)."""

    def bind(self, num_envs):
        super().bind(num_envs)
        object.__setattr__(self, "count", np.zeros(num_envs, int))
        object.__setattr__(self, "done", np.zeros(num_envs, bool))

    def reset(self, i, rng):
        self.count[i], self.done[i] = 0, False
        return {}

    def rewards(self, step):
        self.count[:] += 1
        self.done[:] = self.count >= 5
        return np.zeros(len(step.x_velocity)), {}

    def terminated(self, step):
        return self.done


@pytest.mark.parametrize("mode", ["SameStep", "NextStep"])
def test_returned_arrays_are_the_callers_own(mode):
    """Gymnasium's contract, as SyncVectorEnv keeps it: what a step returns is not changed
    by the env afterwards (a same-step reset, the next step), and a caller editing it
    does not change the env (its last observation, returned again for a sub-env not
    reset or one that diverged outside the bounds)."""
    venv = DuckSwimV1VectorEnv(num_envs=2, task=_EndsAfterFiveSteps(), autoreset_mode=mode)
    venv.reset(seed=0)
    for _ in range(10):  # (the task counts its reset's reward call too)
        obs, _, kept, _, info = venv.step(np.zeros((2, 2)))
        if kept.any():
            break
    assert kept.tolist() == [True, True]
    if mode == "SameStep":
        assert "final_obs" in info
    venv.step(np.zeros((2, 2)))
    assert kept.tolist() == [True, True]  # not overwritten by the next step

    obs, _ = venv.reset(seed=1)
    truth = obs.copy()
    obs[:] = 7.0  # the caller's edit
    again, _ = venv.reset(options={"reset_mask": np.array([True, False])})
    assert np.array_equal(again[1], truth[1])
