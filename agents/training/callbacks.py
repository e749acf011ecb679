"""stable-baselines3 callbacks of ``duck-train``: policy folders on a new best, evaluations
with the distance swum, checkpoints that keep one replay buffer."""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback
from stable_baselines3.common.utils import ConstantSchedule

from agents.policies.mean_action import MeanActionModel
from agents.training.run_files import (
    append_eval_log,
    record_session,
    save_policy_dir,
    write_manifest,
)


class SavePolicyDir(BaseCallback):
    """On a new best evaluation: write model + VecNormalize + config into a folder."""

    def __init__(self, folder: Path, config: dict[str, Any]):
        super().__init__()
        self.folder, self.config = Path(folder), config

    def _on_step(self) -> bool:
        save_policy_dir(self.model, self.folder, self.config)
        return True


def judging_task(venv: Any) -> Any:
    """The task of an evaluation VecEnv if it has a success test of its own (DuckHeading,
    DuckWaypoint: :func:`agents.evaluation.tasks.judged_by_task`), else None."""
    from agents.evaluation.tasks import judged_by_task

    try:
        task = venv.get_attr("task", indices=[0])[0]
    except AttributeError:  # not a duck_env env
        return None
    return task if judged_by_task(task) else None


class EvalEpisodes:
    """Per-episode figures of an SB3 ``evaluate_policy`` run, gathered by its per-step
    ``callback``: the 30-s distance (m; the hull starts at x = 0, the final step's info
    holds its end position), the servos' electrical energy (J: positive power only, as
    the reward counts it; NaN where the env reports no electrical power), the episode's
    duration (s) and its success: the ``task``'s own test where one is given
    (:func:`judging_task`; the episode judged as :func:`agents.evaluation.tasks.
    task_rollout` judges it, from the same step infos), else any ``is_success`` flag."""

    def __init__(self, task: Any = None):
        self.task = task
        self.distances: list[float] = []
        self.energies: list[float] = []
        self.durations: list[float] = []
        self.successes: list[Any] = []
        self._energy: dict[int, float] = {}  # per env index, of the episode under way
        self._time: dict[int, float] = {}
        self._steps: dict[int, list[dict[str, Any]]] = {}  # the task's entries, per step

    def __call__(self, locals_: dict[str, Any], _globals: dict[str, Any]) -> None:
        i, info = locals_["i"], locals_["info"]
        now = float(info["time"])
        power = info.get("electrical_power")
        drawn = math.nan if power is None else float(np.maximum(power, 0.0).sum())
        self._energy[i] = self._energy.get(i, 0.0) + drawn * (now - self._time.get(i, 0.0))
        self._time[i] = now
        if self.task is not None:
            self._steps.setdefault(i, []).append(
                {key: info[key] for key in ("time", "x_position", "y_position", "diverged",
                                            *self.task.episode_info)})
        if locals_["done"]:
            self.distances.append(float(info["x_position"]))
            self.energies.append(self._energy.pop(i))
            self.durations.append(self._time.pop(i))
            if self.task is not None:
                self.successes.append(self._judge(self._steps.pop(i), info))
            elif info.get("is_success") is not None:
                self.successes.append(info["is_success"])

    def _judge(self, steps: list[dict[str, Any]], last: dict[str, Any]) -> bool:
        from agents.evaluation.tasks import judge

        # the path starts at the first step's end: a step's info has no reset position
        # (no task's test reads the path)
        figures = judge(self.task, [step["time"] for step in steps],
                        {key: [step[key] for step in steps] for key in self.task.episode_info},
                        np.array([(step["x_position"], step["y_position"]) for step in steps]),
                        terminated=not last.get("TimeLimit.truncated", False),
                        diverged=any(bool(step["diverged"]) for step in steps))
        return bool(figures["success"])

    @property
    def success_rate(self) -> float:
        """The fraction of episodes that succeeded; NaN where nothing judged them."""
        return float(np.mean(self.successes)) if self.successes else math.nan

    @property
    def cost_of_transport(self) -> float:
        """Electrical energy over distance of all the episodes together (J/m); NaN where
        the env reports no power or the vehicles did not move forward."""
        energy, distance = float(np.sum(self.energies)), float(np.sum(self.distances))
        return energy / distance if np.isfinite(energy) and distance > 0 else math.nan


class DistanceEvalCallback(EvalCallback):
    """EvalCallback that also logs the episodes' distance (``eval/distance_30s``, m),
    where the env reports the servos' power their electrical cost of transport
    (``eval/electrical_cost_of_transport``, J/m) and, on a task with a success test of
    its own, the fraction of episodes it passes (``eval/success_rate``); appends every
    evaluation to ``<run>/eval_log.csv`` and, when the output is not a terminal (a log
    file, CI), prints one line per evaluation, since the progress bar shows nothing
    there."""

    def __init__(self, *args, csv_path: Path, t0: float, **kwargs):
        super().__init__(*args, **kwargs)
        self.csv_path, self.t0 = Path(csv_path), t0
        self.task = judging_task(self.eval_env)  # None: the episodes are judged by distance
        self._episodes = EvalEpisodes(self.task)
        self.last_mean_distance: float | None = None  # m, of the newest evaluation

    def _log_success_callback(self, locals_: dict[str, Any], globals_: dict[str, Any]):
        super()._log_success_callback(locals_, globals_)
        self._episodes(locals_, globals_)
        if locals_["done"]:
            # the parent calls its callback_after_eval before this class sees the
            # evaluation end: keep the figures up to date episode by episode
            self._record(self._episodes)

    def _record(self, episodes: EvalEpisodes) -> None:
        """Log the newest evaluation's figures (and keep its mean distance for the
        callback after it)."""
        self.last_mean_distance = (float(np.mean(episodes.distances)) if episodes.distances
                                   else None)
        if self.last_mean_distance is not None:
            self.logger.record("eval/distance_30s", self.last_mean_distance)
            if math.isfinite(episodes.cost_of_transport):
                self.logger.record("eval/electrical_cost_of_transport",
                                   episodes.cost_of_transport)
        if self.task is not None and episodes.successes:
            self.logger.record("eval/success_rate", episodes.success_rate)

    def _on_step(self) -> bool:
        self._episodes = EvalEpisodes(self.task)
        # The parent evaluates self.model: in its place, the same model with a lean
        # deterministic predict (the same actions; agents.policies.mean_action)
        model, self.model = self.model, MeanActionModel(self.model)
        try:
            keep_going = super()._on_step()
        finally:
            self.model = model
        if self._episodes.distances:
            returns = self.evaluations_results[-1] if self.evaluations_results else [
                self.last_mean_reward]
            self._log_row(self.num_timesteps, returns, self._episodes)
        return keep_going

    def _log_row(self, timesteps: int, returns: list[float], episodes: EvalEpisodes) -> None:
        """Append one evaluation (of the policy at ``timesteps`` env steps) to the CSV, with
        the wall seconds since training started; print it when not on a terminal."""
        row = {
            "timesteps": int(timesteps),
            "mean_return": float(np.mean(returns)),
            "std_return": float(np.std(returns)),
            "mean_distance": float(np.mean(episodes.distances)),
            "std_distance": float(np.std(episodes.distances)),
            "wall_s": round(time.time() - self.t0, 1),
            "cost_of_transport": episodes.cost_of_transport,
            "success_rate": episodes.success_rate,
        }
        append_eval_log(self.csv_path, row)
        if not sys.stdout.isatty():
            success = ("" if math.isnan(row["success_rate"])
                       else f", success {row['success_rate']:.0%}")
            print(f"eval at {row['timesteps']:,} steps ({row['wall_s']:.0f} s): return "
                  f"{row['mean_return']:.1f}, 30-s distance {row['mean_distance']:.3f} m"
                  f"{success}", flush=True)

    def close(self) -> None:
        """Nothing to release (:class:`~agents.training.background_eval.BackgroundDistanceEval`
        stops its worker here)."""


class Checkpoint(CheckpointCallback):
    """CheckpointCallback whose checkpoint (model, VecNormalize, replay buffer) is written
    under temporary names, renamed into place, and sealed by a manifest written last
    (:func:`agents.training.run_files.write_manifest`), so a kill at any moment leaves either a
    whole checkpoint or one ``--resume`` skips; keeps only the newest replay buffer
    (SAC's is hundreds of MB)."""

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq != 0:
            return True
        final = {"model": Path(self._checkpoint_path(extension="zip"))}
        vecnorm = self.model.get_vec_normalize_env()
        if self.save_vecnormalize and vecnorm is not None:
            final["vecnormalize"] = Path(self._checkpoint_path("vecnormalize_", extension="pkl"))
        if self.save_replay_buffer and getattr(self.model, "replay_buffer", None) is not None:
            final["replay_buffer"] = Path(self._checkpoint_path("replay_buffer_",
                                                                extension="pkl"))
        partial = {kind: path.with_name(path.stem + ".partial" + path.suffix)
                   for kind, path in final.items()}
        self.model.save(partial["model"])
        if "vecnormalize" in partial:
            vecnorm.save(str(partial["vecnormalize"]))
        if "replay_buffer" in partial:
            self.model.save_replay_buffer(partial["replay_buffer"])
        for kind, path in partial.items():
            os.replace(path, final[kind])
        write_manifest(final["model"], self.num_timesteps, list(final.values()))
        if self.verbose >= 2:
            print(f"Saving checkpoint {final['model']}")
        if "replay_buffer" in final:
            for old in Path(self.save_path).glob(f"{self.name_prefix}_replay_buffer_*.pkl"):
                if old != final["replay_buffer"]:
                    old.unlink()
        return True


class SessionClock(BaseCallback):
    """At every checkpoint (each ``checkpoint_calls`` calls) and at least every ``every``
    seconds, record the session so far in the run's ``timing.json`` (``complete:
    false``), so a killed run's time is not lost; ``session(complete)`` gives the record."""

    def __init__(self, run_dir: Path, session, checkpoint_calls: int, every: float = 30.0):
        super().__init__()
        self.run_dir, self.session, self.every = Path(run_dir), session, float(every)
        self.checkpoint_calls = max(int(checkpoint_calls), 1)
        self._last = time.time()

    def _on_step(self) -> bool:
        if (self.n_calls % self.checkpoint_calls == 0
                or time.time() - self._last >= self.every):
            record_session(self.run_dir, self.session(False))
            self._last = time.time()
        return True


class KLAdaptiveLearningRate(BaseCallback):
    """rsl_rl's adaptive learning rate for PPO (Rudin et al. 2021, legged_gym): after each
    update, divide the learning rate by ``factor`` if the update's KL divergence (SB3's
    ``train/approx_kl``, the last epoch's mean) exceeded twice ``target_kl``, multiply it by
    ``factor`` if it stayed under half of it; kept within [``min_lr``, ``max_lr``]. The new
    rate holds for the next update (:class:`~stable_baselines3.common.utils.ConstantSchedule`
    replaces the model's schedule)."""

    def __init__(self, target_kl: float, min_lr: float = 1e-5, max_lr: float = 1e-2,
                 factor: float = 1.5):
        super().__init__()
        for name, value in (("target_kl", target_kl), ("min_lr", min_lr),
                            ("max_lr", max_lr)):
            if not (isinstance(value, (int, float)) and value > 0):
                raise ValueError(f"adaptive_lr.{name} must be > 0, got {value!r}")
        if not min_lr <= max_lr:
            raise ValueError(f"adaptive_lr.min_lr ({min_lr}) must be <= max_lr ({max_lr})")
        if not (isinstance(factor, (int, float)) and factor > 1):
            raise ValueError(f"adaptive_lr.factor must be > 1, got {factor!r}")
        self.target_kl, self.min_lr, self.max_lr = float(target_kl), float(min_lr), float(max_lr)
        self.factor = float(factor)

    def _on_rollout_start(self) -> None:
        # SB3 dumps its logger before train(), so the last update's KL is still recorded
        kl = self.model.logger.name_to_value.get("train/approx_kl")
        if kl is None:
            return
        rate = self.model.lr_schedule(self.model._current_progress_remaining)
        if kl > 2.0 * self.target_kl:
            rate /= self.factor
        elif kl < 0.5 * self.target_kl:
            rate *= self.factor
        self.model.lr_schedule = ConstantSchedule(min(max(rate, self.min_lr), self.max_lr))

    def _on_step(self) -> bool:
        return True


class RewardWeightCurriculum(BaseCallback):
    """A reward-weight curriculum on the training env only: each weight ``name`` of the
    task (``energy_cost_weight``, say) goes linearly from ``start`` at env step ``steps[0]``
    to the env's own value (its ``env_kwargs``, read when training starts) at
    ``steps[1]``, and stays there; set at the start of each rollout, through the envs'
    ``set_task_weights``. The evaluation env keeps the env's own value throughout, so the
    best policy is the best under the final reward."""

    def __init__(self, schedule: dict[str, dict[str, Any]]):
        super().__init__()
        self.schedule = {name: (float(item["start"]), int(item["steps"][0]),
                                int(item["steps"][1])) for name, item in schedule.items()}
        self.end: dict[str, float] = {}
        self._applied: dict[str, float] | None = None

    def weights(self, steps: int) -> dict[str, float]:
        """The weights at env step ``steps``."""
        out = {}
        for name, (start, first, last) in self.schedule.items():
            share = 1.0 if steps >= last else max(steps - first, 0) / max(last - first, 1)
            out[name] = start + share * (self.end[name] - start)
        return out

    def _on_training_start(self) -> None:
        task = self.training_env.get_attr("task", indices=[0])[0]
        self.end = {name: float(getattr(task, name)) for name in self.schedule}
        self._apply()

    def _on_rollout_start(self) -> None:
        self._apply()

    def _apply(self) -> None:
        weights = self.weights(self.model.num_timesteps)
        if weights != self._applied:
            self.training_env.env_method("set_task_weights", **weights)
            self._applied = weights
        for name, value in weights.items():
            self.logger.record(f"curriculum/{name}", value)

    def _on_step(self) -> bool:
        return True


class StopOnBudget(BaseCallback):
    """Run after each evaluation (``EvalCallback(callback_after_eval=...)``): stop the run
    once the evaluation's mean 30-s distance reaches ``distance`` (m) or the run has taken
    ``wall_s`` seconds (a wall-time budget, as for SAC and TD3 in the benchmark)."""

    def __init__(self, distance: float | None = None, wall_s: float | None = None):
        super().__init__()
        for name, value in (("distance", distance), ("wall_s", wall_s)):
            if value is not None and not (isinstance(value, (int, float)) and value > 0):
                raise ValueError(f"stop.{name} must be null or > 0, got {value!r}")
        self.distance, self.wall_s = distance, wall_s
        self._start = time.time()

    def _on_training_start(self) -> None:
        self._start = time.time()

    def _on_step(self) -> bool:
        parent = self.parent
        reached = (self.distance is not None and parent is not None
                   and getattr(parent, "last_mean_distance", None) is not None
                   and parent.last_mean_distance >= self.distance)
        spent = self.wall_s is not None and time.time() - self._start >= self.wall_s
        return not (reached or spent)
