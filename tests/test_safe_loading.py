"""Loading committed and trained gaits without unpickling (agents.policies.safe_policy)."""

from __future__ import annotations

import pickle
import shutil
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.policies import ActorCriticPolicy

from agents import load_policy
from agents.policies.loading import trained_env
from agents.policies.safe_policy import ARCHITECTURE_FILE, NORMALIZATION_FILE, WEIGHTS_FILE

PRETRAINED = Path(__file__).resolve().parents[1] / "agents" / "pretrained"
GAITS = ("ppo_duckswim_v0", "ppo_duckswim_v1", "ppo_duckswim_v1_energy", "ppo_duckswim_v2",
         "ppo_duckswimonboard_v1", "ppo_duckheadingonboard_v1")


class Payload:
    """A pickle that, when loaded, writes a marker file: what a planted model does."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (Path.write_text, (self.marker, "ran"))


@pytest.mark.parametrize("name", GAITS)
def test_committed_gaits_ship_the_safe_format_and_act_as_their_sb3_models(name):
    """Contract: each committed gait has policy.pt, policy.json and normalization.npz, and
    the policy rebuilt from them gives bit for bit the actions of the SB3 model and its
    VecNormalize pickle on the same observations."""
    folder = PRETRAINED / name
    for file in (WEIGHTS_FILE, ARCHITECTURE_FILE, NORMALIZATION_FILE):
        assert (folder / file).exists(), file
    env_id, options = trained_env(folder)  # (an onboard gait's sensors and privileged entries)
    env = gym.make("duck_env/DuckSwim-v0" if name.endswith("v0") else env_id, **options)
    safe = load_policy(folder, env)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pickled = load_policy(folder, env, safe=False)
    rng = np.random.default_rng(0)
    obs = np.stack([env.reset(seed=s)[0] for s in range(4)])
    obs = obs + rng.normal(0, 0.3, obs.shape)
    actions_safe, _ = safe.predict(obs)
    actions_pickled, _ = pickled.predict(obs)
    assert np.array_equal(actions_safe, actions_pickled)
    assert isinstance(safe.model, ActorCriticPolicy)  # not the SB3 algorithm object


def test_a_planted_pickle_beside_the_safe_files_is_never_loaded(tmp_path):
    """Security: in a folder with the safe format, load_policy reads no pickle, so payloads
    planted in model.zip and vecnormalize.pkl do not run; asking for the pickles
    (safe=False) runs them, with a warning that says so."""
    folder = tmp_path / "gait"
    shutil.copytree(PRETRAINED / "ppo_duckswim_v1", folder)
    marker = tmp_path / "marker"
    (folder / "vecnormalize.pkl").write_bytes(pickle.dumps(Payload(marker)))
    env = gym.make("duck_env/DuckSwim-v1")
    policy = load_policy(folder, env)
    assert not marker.exists()
    assert np.all(np.abs(policy.predict(env.reset(seed=0)[0])[0]) <= 1)
    with pytest.warns(UserWarning, match="unpickles it, which runs any code"), \
            pytest.raises(AttributeError):  # the payload returns no VecNormalize...
        load_policy(folder, env, safe=False)
    assert marker.read_text() == "ran"  # ...but it ran: the threat the safe format avoids


def test_the_committed_gaits_load_as_pickles_without_the_warning(monkeypatch):
    """The pickle warning is for models from elsewhere: a committed gait of the agents
    package (agents/pretrained) loads from its pickles (safe=False) without it."""
    from agents.policies import loading

    monkeypatch.setattr(loading, "_warned", set())  # as if no file had been warned about
    env = gym.make("duck_env/DuckSwim-v1")
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        load_policy(PRETRAINED / "ppo_duckswim_v1", env, safe=False)
    assert not [w for w in record if "unpickles it" in str(w.message)]


def test_a_planted_weights_file_is_refused(tmp_path):
    """Security: policy.pt is read with torch.load(weights_only=True), whose restricted
    unpickler refuses anything but tensors: a payload there raises and does not run."""
    folder = tmp_path / "gait"
    shutil.copytree(PRETRAINED / "ppo_duckswim_v1", folder)
    marker = tmp_path / "marker"
    (folder / WEIGHTS_FILE).write_bytes(pickle.dumps(Payload(marker)))
    with pytest.raises(pickle.UnpicklingError):
        load_policy(folder, gym.make("duck_env/DuckSwim-v1"))
    assert not marker.exists()


def test_safe_format_requested_but_missing_is_a_clear_error(tmp_path):
    folder = tmp_path / "gait"
    folder.mkdir()
    shutil.copy(PRETRAINED / "ppo_duckswim_v1" / "model.zip", folder / "model.zip")
    with pytest.raises(FileNotFoundError, match="safe format"):
        load_policy(folder, safe=True)
