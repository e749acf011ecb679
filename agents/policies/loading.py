"""``load_policy``: a trained SB3 model with its normalization, as a baseline-like policy."""

from __future__ import annotations

import json
import os
import pickle
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import yaml

import duck_env
from agents.policies.env_access import batch_and_clock, env_attribute
from agents.policies.mean_action import MeanActionModel
from agents.policies.safe_policy import ARCHITECTURE_FILE, WEIGHTS_FILE, has_safe_files, load_safe
from agents.policies.stroke import STROKE_FILE, FourierStroke
from agents.policies.wrappers import clock_features

MODEL_FILE = "model.zip"
VECNORM_FILE = "vecnormalize.pkl"
CONFIG_FILE = "config.yaml"


class TrainedPolicy:
    """A stable-baselines3 model that acts on raw DuckSwim observations.

    ``predict`` has the signature of :class:`agents.SinusoidalPolicy` (and SB3's): it
    takes an observation (obs_dim,) or a batch (n, obs_dim), applies the training run's
    VecNormalize observation statistics (frozen), appends the clock features if the model
    was trained with :class:`agents.policies.wrappers.ClockObservation`, and returns the action(s)
    and the new state: each episode's clock (s since reset), as the baseline's.
    """

    def __init__(self, model: Any, vecnormalize: Any | None, dt: float,
                 clock_period: float | None = None, config: dict[str, Any] | None = None,
                 path: str | None = None):
        self.model = model
        self._predictor = MeanActionModel(model)  # the same actions, leaner when deterministic
        self.vecnormalize = vecnormalize
        self.dt = float(dt)
        self.clock_period = clock_period
        self.config = config or {}
        self.path = path

    def predict(
        self,
        observation: np.ndarray,
        state: np.ndarray | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        obs, batched, clock = batch_and_clock(observation, state, episode_start)
        if self.clock_period is not None:
            obs = np.concatenate([obs, clock_features(clock, self.clock_period)], axis=1)
        if self.vecnormalize is not None:
            obs = self.vecnormalize.normalize_obs(obs)
        action, _ = self._predictor.predict(obs, deterministic=deterministic)
        action = np.asarray(action, dtype=np.float32)
        return (action if batched else action[0]), clock + self.dt


def policy_files(path: Path) -> tuple[Path, Path | None, Path | None]:
    """(model zip, VecNormalize pkl or None, config yaml or None) for a folder or a zip
    (a checkpoint's: its VecNormalize pair, the run folder's config)."""
    if path.is_dir():
        model = path / MODEL_FILE
        if not model.exists():
            zips = sorted(path.glob("*.zip"))
            if len(zips) != 1:
                raise FileNotFoundError(f"{path}: expected {MODEL_FILE} (or exactly one .zip)")
            model = zips[0]
        folder = path
    else:
        model = path if path.suffix == ".zip" else path.with_suffix(".zip")
        if not model.exists():
            raise FileNotFoundError(f"no model at {path}")
        folder = model.parent
    # duck-train's layout, then rl-baselines3-zoo's (<run>/<env name>/vecnormalize.pkl)
    candidates = [folder / VECNORM_FILE, folder / model.stem / VECNORM_FILE]
    # A CheckpointCallback pair: rl_model_1000_steps.zip + rl_model_vecnormalize_1000_steps.pkl
    if model.name.startswith("rl_model_"):
        candidates.insert(0, folder / model.name.replace("rl_model_", "rl_model_vecnormalize_")
                          .replace(".zip", ".pkl"))
    vecnorm = next((c for c in candidates if c.exists()), None)
    return model, vecnorm, _config_beside(folder)


def _config_beside(folder: Path) -> Path | None:
    """The run config of a policy in ``folder``: its own, or the run folder's a level up
    (a checkpoint's); None if neither exists."""
    return next((c for c in (folder / CONFIG_FILE, folder.parent / CONFIG_FILE)
                 if c.exists()), None)


_PACKAGE = Path(__file__).resolve().parents[1]  # agents/: its committed gaits are trusted
_warned: set[Path] = set()


def _warn_pickle(model_path: Path) -> None:
    """Warn once per file that a model outside this package is being unpickled."""
    resolved = model_path.resolve()
    if resolved.is_relative_to(_PACKAGE) or resolved in _warned:
        return
    _warned.add(resolved)
    warnings.warn(f"loading {model_path} unpickles it, which runs any code it holds: load only "
                  "models you trust (folders in the safe format load without unpickling: "
                  "agents.policies.safe_policy)", UserWarning, stacklevel=3)


class _ZooLoader(yaml.SafeLoader):
    """Safe YAML loader that reads rl-baselines3-zoo's ``config.yml`` (an OrderedDict
    dumped with a Python tag) as a plain dict, constructing nothing else."""


_ZooLoader.add_constructor(
    "tag:yaml.org,2002:python/object/apply:collections.OrderedDict",
    lambda loader, node: dict(loader.construct_sequence(node.value[0], deep=True))
    if node.value else {})


def _trained_normalized(model_path: Path, config: dict) -> bool:
    """The run normalized observations (duck-train's config.yaml, or the zoo's
    ``<run>/<env name>/config.yml``), so its policy needs the statistics."""
    normalize = (config or {}).get("normalize")
    if isinstance(normalize, dict) and (normalize.get("norm_obs") or normalize.get("norm_reward")):
        return True
    zoo_config = model_path.parent / model_path.stem / "config.yml"
    if zoo_config.exists():
        zoo = yaml.load(zoo_config.read_text(), Loader=_ZooLoader) or {}
        value = zoo.get("normalize", False)
        return bool(value) and str(value).lower() not in ("false", "none")
    return False


def _warn_if_other_env(path: Any, config: dict, env: Any) -> None:
    """Warn when ``env`` is not the registered env the model was trained on (configs
    without ``env_id`` predate v1 and name DuckSwim-v0)."""
    spec = getattr(getattr(env, "unwrapped", env), "spec", None) or getattr(env, "spec", None)
    if spec is None or not str(spec.id).startswith("duck_env/"):
        return
    trained_on = config.get("env_id", "duck_env/DuckSwim-v0") if config else None
    if trained_on and trained_on != spec.id:
        warnings.warn(f"{path} was trained on {trained_on} but is loaded into {spec.id}; its "
                      "figures will not be the reported ones", UserWarning, stacklevel=3)


def load_policy(path: str | os.PathLike, env: Any = None, device: str = "cpu",
                safe: bool | None = None) -> TrainedPolicy | FourierStroke:
    """Load a trained model with its VecNormalize statistics (or an open-loop stroke).

    **Security.** SB3's ``model.zip`` and the VecNormalize ``.pkl`` are Python pickles,
    and unpickling executes whatever the file's author put in it; a planted model runs
    with your rights and can leave the evaluation looking normal. A folder that also holds
    the safe format (``policy.pt``, ``policy.json``, ``normalization.npz``:
    :mod:`agents.policies.safe_policy`, written by ``duck-train`` and shipped with the committed
    gaits) is loaded from those files without unpickling anything; that is the default.
    Loading pickles warns once per file outside this package: load only models from people
    you trust.

    Args:
        path: a policy folder (``model.zip``, ``vecnormalize.pkl``, ``config.yaml``, as
            written by ``duck-train`` into ``<run>/best``, ``<run>/final`` and
            ``agents/pretrained/ppo_duckswim_v1``), or a model ``.zip`` (a checkpoint's
            ``rl_model_vecnormalize_<n>_steps.pkl`` or a ``vecnormalize.pkl`` beside it is
            used).
        env: the env it will act in (a DuckSwim env, wrapper or vector env); gives the
            control step for the clock and is checked against the model's observation
            size. ``None``: the config's frame_skip × 5 ms.
        device: torch device.
        safe: ``None`` (default): the safe files where the folder has them, else the
            pickles; ``True``: the safe files or ``FileNotFoundError``; ``False``: the
            pickles (the SB3 model itself, e.g. to keep training it).

    Returns:
        a :class:`TrainedPolicy` with ``predict(obs, state, episode_start, deterministic)``;
        for a folder holding ``stroke.json``, that open-loop stroke
        (:class:`agents.policies.stroke.FourierStroke`, plain JSON, nothing unpickled).
    """
    folder = Path(path) if Path(path).is_dir() else Path(path).parent
    if (folder / STROKE_FILE).exists() and Path(path).is_dir():
        return FourierStroke.load(folder, env)
    if safe is None:
        safe = has_safe_files(folder) and Path(path).is_dir()
    if safe:
        if not has_safe_files(folder):
            raise FileNotFoundError(f"{folder}: no {WEIGHTS_FILE} + {ARCHITECTURE_FILE} (the "
                                    "safe format, agents.policies.safe_policy)")
        config_path = folder / CONFIG_FILE
        config = yaml.safe_load(config_path.read_text()) if config_path.exists() else {}
        model, vecnormalize = load_safe(folder, device)
        return _policy(model, vecnormalize, config, env, folder / WEIGHTS_FILE, path)
    model, vecnormalize, config, model_path = load_sb3_files(Path(path), device)
    return _policy(model, vecnormalize, config, env, model_path, path)


def load_sb3_files(path: Path, device: str = "cpu") -> tuple[Any, Any, dict, Path]:
    """The SB3 model, its VecNormalize statistics (None if it was not normalized; not
    training) and its run config that :func:`policy_files` finds for ``path`` (a policy
    folder or a checkpoint ``.zip``), and the model file: unpickled, with the warning
    that says so. ``FileNotFoundError`` if a normalized model's statistics are missing."""
    from stable_baselines3 import PPO, SAC, TD3

    model_path, vecnorm_path, config_path = policy_files(Path(path))
    _warn_pickle(model_path)
    config = yaml.safe_load(config_path.read_text()) if config_path else {}
    algo = str(config.get("algo", "")).lower()
    classes = {"ppo": PPO, "sac": SAC, "td3": TD3}
    order = [classes[algo]] if algo in classes else [PPO, SAC, TD3]
    model, error = None, None
    for cls in order:
        try:
            model = cls.load(model_path, device=device)
            break
        except Exception as exc:  # a SAC zip does not load as PPO, and so on
            error = exc
    if model is None:
        raise ValueError(f"{model_path}: not a PPO, SAC or TD3 model ({error})")
    vecnormalize = None
    if vecnorm_path is None and _trained_normalized(model_path, config):
        raise FileNotFoundError(
            f"{model_path} was trained with VecNormalize but its statistics are not beside "
            f"it (looked for {VECNORM_FILE} in {model_path.parent} and in "
            f"{model_path.parent / model_path.stem}); without them it acts on unnormalized "
            "observations and its results mean nothing")
    if vecnorm_path is not None:
        with open(vecnorm_path, "rb") as handle:
            vecnormalize = pickle.load(handle)
        vecnormalize.training = False
    return model, vecnormalize, config, model_path


def _policy(model: Any, vecnormalize: Any, config: dict, env: Any, model_path: Path,
            path: Any) -> TrainedPolicy:
    """The :class:`TrainedPolicy`, its observation size checked against ``env``."""
    clock_period = config.get("clock_period")
    n_model = model.observation_space.shape[0]
    if env is not None:
        _warn_if_other_env(path, config, env)
        dt = float(env_attribute(env, "dt"))
        n_env = int(np.prod(env_attribute(env, "observation_space").shape))
        expected = n_env + (2 if clock_period is not None else 0)
        if expected != n_model:
            raise ValueError(
                f"{model_path} takes {n_model} observations, the env gives {n_env}"
                + (" (+2 clock features)" if clock_period is not None else "")
            )
    else:
        env_kwargs = config.get("env_kwargs") or {}
        timestep = (env_kwargs.get("config") or {}).get("timestep", 0.005)
        dt = env_kwargs.get("frame_skip", 4) * timestep
    return TrainedPolicy(model, vecnormalize, dt, clock_period, config, str(path))


# the env options that shape what a policy reads (the rest, e.g. the water, may change)
OBSERVATION_OPTIONS = ("observation_mode", "sensors", "latency", "observation_history",
                       "privileged_observation")


def trained_env(folder: str | Path) -> tuple[str, dict]:
    """The env a policy folder (or model file) was trained on and the options of its
    ``env_kwargs`` that shape its observation (an onboard gait's), as
    :func:`recorded_env` reads them; DuckSwim-v1 for a folder that records none."""
    return recorded_env(folder) or (duck_env.ENV_ID_V1, {})


def recorded_env(folder: str | Path) -> tuple[str, dict] | None:
    """What a policy folder or model file records of its env: its run config's
    ``env_id`` (found as :func:`policy_files` finds it; a config without one predates v1
    and names DuckSwim-v0) and observation options, or an open-loop stroke's search env;
    None if it records neither."""
    path = Path(folder)
    if path.with_suffix(".zip").exists():  # a model file: its folder holds the record
        path = path.with_suffix(".zip").parent
    config = _config_beside(path)
    if config is None:
        stroke = path / STROKE_FILE
        if not stroke.exists():
            return None
        search = json.loads(stroke.read_text()).get("info", {}).get("search", {})
        return search.get("env_id", duck_env.ENV_ID_V1), {}
    loaded = yaml.safe_load(config.read_text()) or {}
    kwargs = loaded.get("env_kwargs") or {}
    # a config without env_id predates v1 and names DuckSwim-v0 (as _warn_if_other_env)
    return (loaded.get("env_id", duck_env.ENV_ID_V0),
            {key: kwargs[key] for key in OBSERVATION_OPTIONS if key in kwargs})
