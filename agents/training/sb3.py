"""Train a DuckSwim gait (v1 by default) with stable-baselines3 (PPO by default; SAC, TD3).

:func:`train` runs (or resumes) a run described by one nested config
(:mod:`agents.training.config`) in the VecEnvs of :mod:`agents.training.envs`;
:func:`warm_start` starts it from a policy folder, :func:`final_evaluation` compares its
best policy with the paper's drive, :func:`export_policy` copies it out.
"""

from __future__ import annotations

import copy
import csv
import json
import os
import pickle
import platform
import shutil
import sys
import time
import warnings
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

import duck_env
from agents.policies.safe_policy import (
    ARCHITECTURE_FILE,
    NORMALIZATION_FILE,
    WEIGHTS_FILE,
    has_safe_files,
)
from agents.training.config import algo_kwargs, validate_config
from agents.training.envs import (
    make_eval_env,
    make_vec_env,
    normalize_kwargs,
)
from agents.training.run_files import (
    CONFIG_FILE,
    EVAL_LOG,
    MODEL_FILE,
    VECNORM_FILE,
    append_eval_log,
    complete_eval_row,
    latest_checkpoint,
    read_config,
    read_eval_log,
    record_session,
    save_policy_dir,
    write_config,
)
from agents.training.settings import build_env_kwargs


def algo_class(algo: str):
    """The SB3 class of ``algo`` (ppo, sac, td3)."""
    from stable_baselines3 import PPO, SAC, TD3

    return {"ppo": PPO, "sac": SAC, "td3": TD3}[algo]


def _rewind_eval_logs(run_dir: Path, eval_cb: Any, steps: int) -> None:
    """On resume: drop evaluations made after the checkpoint (a killed run may have some),
    keep the earlier ones in ``eval_log.csv`` and ``evaluations.npz``, and the best score.
    A run killed mid-write leaves a torn last CSV row (dropped) or a torn ``.npz`` (SB3
    writes it in place): its earlier evaluations then stay in ``eval_log.csv`` only, with
    a warning, rather than the resume failing."""
    path = run_dir / EVAL_LOG
    if path.exists():
        with path.open() as handle:
            rows = [r for r in csv.DictReader(handle)
                    if complete_eval_row(r) and float(r["timesteps"]) <= steps]
        partial = path.with_name(path.name + ".partial")
        partial.unlink(missing_ok=True)
        for row in rows:
            append_eval_log(partial, row)
        if rows:
            os.replace(partial, path)  # whole, or the old file stays (a kill here)
            eval_cb.best_mean_reward = max(float(r["mean_return"]) for r in rows)
        else:
            path.unlink()
    npz = run_dir / "eval_npz" / "evaluations.npz"
    if npz.exists():
        try:
            with np.load(npz) as data:
                keep = data["timesteps"] <= steps
                timesteps = data["timesteps"][keep].tolist()
                results = data["results"][keep].tolist()
                lengths = data["ep_lengths"][keep].tolist()
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as error:
            warnings.warn(f"{npz} is unreadable ({error}; a run killed while writing it): "
                          f"its evaluations stay in {EVAL_LOG} only", stacklevel=2)
            return
        eval_cb.evaluations_timesteps = timesteps
        eval_cb.evaluations_results = results
        eval_cb.evaluations_length = lengths


def with_privileged_critic(kwargs: dict[str, Any], config: dict[str, Any]) -> dict[str, Any]:
    """``kwargs`` of the algorithm, with :class:`PrivilegedCriticPolicy` as the policy when
    the run's env observes ground truth for a critic (``privileged_observation``): its
    actor never reads those entries. ``ValueError`` for an algorithm without a state-value
    critic (SAC, TD3) or a policy other than ``MlpPolicy``."""
    from agents.policies.privileged import PrivilegedCriticPolicy, privileged_columns

    probe = duck_env.make(config["env_id"], **build_env_kwargs(config["env_kwargs"],
                                                               single=True))
    columns = privileged_columns(probe.unwrapped.observation_structure)
    probe.close()
    if columns is None:
        return kwargs
    if config["algo"] != "ppo" or kwargs.get("policy", "MlpPolicy") != "MlpPolicy":
        raise ValueError("privileged_observation trains PPO's MlpPolicy with a critic that "
                         f"reads it; got algo={config['algo']!r}, policy="
                         f"{kwargs.get('policy')!r}")
    return {**kwargs, "policy": PrivilegedCriticPolicy,
            "policy_kwargs": {**(kwargs.get("policy_kwargs") or {}), "privileged": columns}}


def train(
    config: dict[str, Any] | None,
    run_dir: str | os.PathLike,
    *,
    resume: bool = False,
    progress_bar: bool = True,
    final_eval: bool = True,
    verbose: int = 0,
    command: str | None = None,
) -> dict[str, Any]:
    """Train (or, with ``resume``, continue) a run in ``run_dir``; returns a summary dict.

    With ``resume`` the run's own ``config.yaml`` is used; ``config`` may then be None or
    ``{"total_timesteps": n}`` to extend the run.

    Writes ``config.yaml`` (resolved), ``checkpoints/`` (model + VecNormalize every
    ``checkpoint_freq`` steps), ``best/`` and ``final/`` (loadable by
    :func:`agents.load_policy`), ``eval_log.csv``, ``tb/`` (TensorBoard), and unless
    ``final_eval`` is False ``eval/`` (table and plots vs the paper's drive at t0 = 1 s)
    and ``learning_curve.png``.
    """
    from agents.training.background_eval import EvaluationWorker

    entered = time.time()
    run_dir = Path(run_dir)
    config_path = run_dir / CONFIG_FILE
    if resume:
        if not config_path.exists():
            raise FileNotFoundError(f"--resume: {config_path} not found")
        saved = read_config(config_path)
        # The run's own settings win; only total_timesteps may be changed (to extend it).
        extra = {} if config is None else config
        config = {**saved, "total_timesteps": extra.get("total_timesteps",
                                                        saved["total_timesteps"])}
        ckpt = latest_checkpoint(run_dir)
        if ckpt is None:
            raise FileNotFoundError(f"--resume: no checkpoint in {run_dir / 'checkpoints'}")
    else:
        if config_path.exists():
            raise FileExistsError(f"{run_dir} already holds a run; use --resume or another dir")
        run_dir.mkdir(parents=True, exist_ok=True)
        ckpt = None
    validate_config(config, starting=not resume)
    config = {**config, "command": command or config.get("command")}
    write_config(config, config_path)

    background = bool(config["eval"].get("background"))
    # The evaluation worker is set-up: it builds its env while this process builds the
    # training envs and the model, and training's clock starts once it is ready.
    worker = EvaluationWorker(config) if background else None
    try:
        return _run(config, run_dir, ckpt, worker, entered, progress_bar=progress_bar,
                    final_eval=final_eval, verbose=verbose)
    finally:  # whatever failed, the worker does not outlive the run
        if worker is not None:
            worker.close()


def _run(config: dict[str, Any], run_dir: Path, ckpt: tuple | None, worker: Any,
         entered: float, *, progress_bar: bool, final_eval: bool,
         verbose: int) -> dict[str, Any]:
    """:func:`train`'s run once its config is settled: build, time and learn; ``worker``:
    the evaluation worker already started (``eval.background``), or None; ``entered``:
    when :func:`train` was called (the set-up's start)."""
    from agents.training.background_eval import BackgroundDistanceEval

    algo, n_envs = config["algo"], config["n_envs"]
    background = worker is not None
    venv, eval_venv, model = _build(config, run_dir, ckpt, verbose)
    if worker is not None:
        worker.attach(model.policy)
        worker.wait_ready()

    from agents.training.callbacks import (
        Checkpoint,
        DistanceEvalCallback,
        KLAdaptiveLearningRate,
        RewardWeightCurriculum,
        SavePolicyDir,
        SessionClock,
        StopOnBudget,
    )

    t0 = time.time()
    start_steps = int(model.num_timesteps)
    started = time.strftime("%Y-%m-%dT%H:%M:%S", time.localtime(t0))

    def session(complete: bool) -> dict[str, Any]:
        steps_run, wall = int(model.num_timesteps) - start_steps, time.time() - t0
        return {
            "run_dir": str(run_dir), "algo": algo, "started": started, "complete": complete,
            "num_timesteps": int(model.num_timesteps), "steps_this_session": steps_run,
            "wall_s_this_session": round(wall, 1),
            # before the clock: envs, model, evaluation worker
            "setup_s_this_session": round(t0 - entered, 1),
            "fps_this_session": round(steps_run / wall, 1) if wall > 0 else None,
            "machine": f"{platform.node()} ({os.cpu_count()} cpus), "
                       f"python {sys.version.split()[0]}",
        }

    eval_class = BackgroundDistanceEval if background else DistanceEvalCallback
    eval_cb = eval_class(
        eval_venv,
        n_eval_episodes=config["eval"]["episodes"],
        eval_freq=max(config["eval"]["freq"] // n_envs, 1),
        log_path=str(run_dir / "eval_npz"),
        best_model_save_path=None,
        callback_on_new_best=SavePolicyDir(run_dir / "best", config),
        deterministic=True,
        verbose=verbose,
        csv_path=run_dir / EVAL_LOG,
        t0=t0,
        callback_after_eval=StopOnBudget(**config["stop"]) if config.get("stop") else None,
        **({"config": config, "worker": worker} if background else {}),
    )
    if ckpt is not None:
        _rewind_eval_logs(run_dir, eval_cb, int(model.num_timesteps))
    checkpoint_cb = Checkpoint(
        save_freq=max(config["checkpoint_freq"] // n_envs, 1),
        save_path=str(run_dir / "checkpoints"),
        name_prefix="rl_model",
        save_vecnormalize=True,
        save_replay_buffer=hasattr(model, "replay_buffer"),
    )
    remaining = config["total_timesteps"] - start_steps
    record_session(run_dir, session(False))  # a run killed from here on keeps a record
    try:
        if remaining > 0:
            model.learn(
                total_timesteps=remaining,
                callback=[checkpoint_cb, eval_cb,
                          SessionClock(run_dir, session, checkpoint_cb.save_freq),
                          *([KLAdaptiveLearningRate(**config["adaptive_lr"])]
                            if config.get("adaptive_lr") else []),
                          *([RewardWeightCurriculum(config["curriculum"])]
                            if config.get("curriculum") else [])],
                tb_log_name=algo.upper(),
                reset_num_timesteps=ckpt is None,
                progress_bar=progress_bar,
            )
    finally:
        eval_cb.close()
    summary = session(True)
    save_policy_dir(model, run_dir / "final", config)
    if not (run_dir / "best" / MODEL_FILE).exists():
        save_policy_dir(model, run_dir / "best", config)
    venv.close()
    eval_venv.close()
    record_session(run_dir, summary)
    if final_eval:
        summary["eval"] = final_evaluation(run_dir, config)
    return summary


def _build(config: dict[str, Any], run_dir: Path, ckpt: tuple | None,
           verbose: int) -> tuple[Any, Any, Any]:
    """The training VecEnv, the evaluation VecEnv and the model of a run: new, or loaded
    from the checkpoint ``ckpt`` (:func:`agents.training.run_files.latest_checkpoint`)."""
    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(config["torch_threads"])
    algo = config["algo"]
    norm = normalize_kwargs(config)
    use_norm = norm is not None

    venv = make_vec_env(config, stagger=config.get("stagger_episodes", False))
    eval_venv = make_eval_env(config)
    algo_cls = algo_class(algo)
    if ckpt is not None:
        _, model_path, vecnorm_path, buffer_path = ckpt
        if use_norm:
            if vecnorm_path is None:
                raise FileNotFoundError(f"--resume: no VecNormalize stats beside {model_path}")
            venv = VecNormalize.load(str(vecnorm_path), venv)
        model = algo_cls.load(model_path, env=venv, device=config["device"],
                              tensorboard_log=str(run_dir / "tb"))
        if buffer_path is not None and hasattr(model, "load_replay_buffer"):
            model.load_replay_buffer(buffer_path)
        print(f"Resuming {run_dir} from {model_path.name} ({model.num_timesteps} steps)")
    else:
        if use_norm:
            venv = VecNormalize(venv, **norm)
        model = algo_cls(env=venv, seed=config["seed"], device=config["device"],
                         tensorboard_log=str(run_dir / "tb"), verbose=verbose,
                         **with_privileged_critic(
                             algo_kwargs(config, action_dim=venv.action_space.shape[0]),
                             config))
        if config.get("init_from") is not None:
            warm_start(model, venv if use_norm else None, Path(config["init_from"]))

    return venv, eval_venv, model


def warm_start(model: Any, venv: Any, folder: Path) -> None:
    """Start ``model`` from the policy in ``folder``: its network weights (SB3's
    ``set_parameters``) and, for a ``VecNormalize`` ``venv``, its observation statistics.
    The return statistics start afresh: the new run's reward may differ (an energy term).

    A policy with fewer observation entries (a forward gait started on a task that appends
    a heading or a target to the observation) is expanded (:func:`expand_policy`)."""
    from stable_baselines3.common.vec_env import VecNormalize

    folder = Path(folder)
    architecture = folder / ARCHITECTURE_FILE
    if architecture.exists():
        shape = json.loads(architecture.read_text())["observation_shape"]
        if tuple(shape) != model.observation_space.shape:
            expand_policy(model, venv, folder)
            print(f"Starting from the policy in {folder} (observation {shape[0]} -> "
                  f"{model.observation_space.shape[0]} entries, the new ones at zero weight)")
            return
    model.set_parameters(str(folder / MODEL_FILE), exact_match=True, device=model.device)
    if venv is not None:
        stats = folder / VECNORM_FILE
        if not stats.exists():
            raise FileNotFoundError(f"init_from: no {VECNORM_FILE} in {folder}")
        with open(stats, "rb") as handle:
            saved: VecNormalize = pickle.load(handle)
        venv.obs_rms = copy.deepcopy(saved.obs_rms)
    print(f"Starting from the policy in {folder}")


def expand_policy(model: Any, venv: Any, folder: Path) -> None:
    """Load the safe-format policy in ``folder`` (:mod:`agents.policies.safe_policy`, no
    unpickling) into ``model`` whose observation has the same entries plus more at the
    end: the input layers' weights for the new entries start at zero, so the policy and
    value function start as the given ones; the VecNormalize statistics of the old
    entries are kept, the new ones start at mean 0, variance 1. ``ValueError`` for
    networks that differ in anything else."""
    import torch

    if not has_safe_files(folder):
        raise FileNotFoundError(f"init_from: {folder} has no {WEIGHTS_FILE} (the safe format "
                                f"duck-train writes), needed to expand its inputs")
    source = torch.load(folder / WEIGHTS_FILE, map_location=model.device, weights_only=True)
    target = model.policy.state_dict()
    # buffers are read off the observation space, not learned (the privileged critic's
    # actor mask): the new policy keeps its own, which must agree on the old entries
    buffers = {name for name, _ in model.policy.named_buffers(remove_duplicate=False)}
    for name, weights in source.items():
        if name not in target:
            raise ValueError(f"init_from: {folder} has {name}, the new policy does not")
        new = target[name]
        if name in buffers and new.ndim == 1 and new.shape[0] > weights.shape[0]:
            if not torch.equal(new[: weights.shape[0]], weights):
                raise ValueError(f"init_from: {name} of {folder} differs from the new "
                                 f"policy's on the entries they share")
        elif new.shape == weights.shape:
            target[name] = weights
        elif (new.ndim == 2 and new.shape[0] == weights.shape[0]
              and new.shape[1] > weights.shape[1]):  # an input layer: pad with zeros
            padded = torch.zeros_like(new)
            padded[:, : weights.shape[1]] = weights
            target[name] = padded
        else:
            raise ValueError(f"init_from: {name} is {tuple(weights.shape)} in {folder} but "
                             f"{tuple(new.shape)} here")
    model.policy.load_state_dict(target)
    stats = folder / NORMALIZATION_FILE
    if venv is not None and stats.exists():
        with np.load(stats, allow_pickle=False) as saved:
            known = len(saved["mean"])
            venv.obs_rms.mean[:known] = saved["mean"]
            venv.obs_rms.var[:known] = saved["var"]
            venv.obs_rms.mean[known:], venv.obs_rms.var[known:] = 0.0, 1.0
            if "count" in saved:
                venv.obs_rms.count = float(saved["count"])


def final_evaluation(run_dir: Path, config: dict[str, Any]) -> dict[str, Any]:
    """Compare ``best/`` with the paper's drive at t0 = 1 s (on a task with figures of its
    own, such as heading or waypoint: with the baseline it names, by its figures,
    :func:`agents.evaluation.tasks.compare`); write ``eval/``
    and the learning curve. Uses the training env (its ``env_kwargs``), reset noise as trained."""
    from agents.evaluation.plots import plot_learning_curve
    from agents.evaluation.report import evaluate_and_report
    from agents.evaluation.tasks import judged_by_task

    run_dir = Path(run_dir)
    if judged_by_task(duck_env.task_of(config["env_id"])):
        from agents.evaluation.tasks import compare

        results = compare(config["env_id"], [str(run_dir / "best")],
                          episodes=config["eval"]["final_episodes"], out=run_dir / "eval",
                          names=[f"{config['algo'].upper()} (best)"],
                          env_kwargs=build_env_kwargs(config["env_kwargs"], single=True))
        plot_learning_curve(read_eval_log(run_dir / EVAL_LOG), run_dir / "learning_curve.png",
                            title=f"{config['algo'].upper()} on "
                                  f"{config['env_id'].split('/')[-1]}, seed {config['seed']}")
        return results
    specs = [f"model:{run_dir / 'best'}", "baseline:period=1.0,amplitude=60"]
    results = evaluate_and_report(
        specs, episodes=config["eval"]["final_episodes"], seed=0, out=run_dir / "eval",
        env_kwargs=build_env_kwargs(config["env_kwargs"], single=True), env_id=config["env_id"],
        names=[f"{config['algo'].upper()} (best)", None],
    )
    results["resolution"] = _resolution(run_dir, config)
    baseline = results["policies"][1]["stats"]["distance"]["mean"]
    plot_learning_curve(read_eval_log(run_dir / EVAL_LOG), run_dir / "learning_curve.png",
                        baseline_distance=baseline,
                        title=f"{config['algo'].upper()} on {config['env_id'].split('/')[-1]}, "
                              f"seed {config['seed']}")
    return results


def _resolution(run_dir: Path, config: dict[str, Any]) -> dict[str, Any]:
    """The gait's change per halving of the physics step over one episode
    (:func:`agents.evaluation.resolution.check_resolution`), printed and added to
    ``eval/results.md`` and ``results.json``: a gait can be rewarded for an integration
    error, and this says so before anyone quotes its distance."""
    from agents.evaluation.report import json_safe
    from agents.evaluation.resolution import check_resolution
    from agents.policies.loading import load_policy

    env_kwargs = build_env_kwargs(config["env_kwargs"], single=True)
    env = duck_env.make(config["env_id"], **env_kwargs)
    policy = load_policy(run_dir / "best", env)
    env.close()
    resolution = check_resolution(config["env_id"], policy, env_kwargs)
    print(f"\n{resolution.describe()}")
    out = run_dir / "eval"
    with open(out / "results.md", "a") as handle:
        handle.write(f"\n{resolution.describe()}\n")
    saved = json.loads((out / "results.json").read_text())
    saved["resolution"] = resolution.as_dict()
    (out / "results.json").write_text(json.dumps(json_safe(saved), indent=2))
    return resolution.as_dict()


def export_policy(run_dir: Path, dest: Path) -> None:
    """Copy ``best/`` (model, VecNormalize, config) plus the eval table, plots, eval log
    and timing of a run into ``dest`` (e.g. ``agents/pretrained/ppo_duckswim_v1``)."""
    run_dir, dest = Path(run_dir), Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    for name in (MODEL_FILE, VECNORM_FILE, CONFIG_FILE, WEIGHTS_FILE, ARCHITECTURE_FILE,
                 NORMALIZATION_FILE):
        if (run_dir / "best" / name).exists():
            shutil.copy2(run_dir / "best" / name, dest / name)
    for name in (EVAL_LOG, "timing.json", "learning_curve.png"):
        if (run_dir / name).exists():
            shutil.copy2(run_dir / name, dest / name)
    if (run_dir / "eval").exists():
        shutil.copytree(run_dir / "eval", dest / "eval", dirs_exist_ok=True)
