"""Run a multi-seed training benchmark: every setting × env × seed as one duck-train run,
its evaluations written as raw CSVs.

Each run trains with :func:`agents.training.sb3.train` (no end-of-run comparison), from
scratch or from the start its setting names (a clone of the task's baseline, another
setting's gait of the same seed). Its gait (the best evaluation's policy, or the
checkpoint a validation picks where the setting says so) is then scored over seeded
episodes (:mod:`agents.benchmark.scoring`): on the forward task the 30-s distance, depth
change, lateral drift and electrical cost of transport over 10 episodes (seeds 0-9, as
``duck-train``'s own comparison); on a task with its own success test the fraction of 20
episodes that pass it. The folder gets ``runs.json`` (what ran, on what machine, with
which package versions and threads; per run its goal, figures and throughput) and
``raw/<run>.csv`` (``env_steps, wall_s, return, metric, cost_of_transport``: one row per
evaluation during training; the metric is the 30-s distance, or the success rate).
"""

from __future__ import annotations

import csv
import json
import shutil
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import duck_env
from agents.benchmark.provenance import cpu_model, machine, versions
from agents.benchmark.scoring import gait_figures, score_baselines, task_figures
from agents.benchmark.settings import SETTINGS, Setting, goal_of, task_name
from agents.evaluation.tasks import judged_by_task
from agents.training.config import resolve_config
from agents.training.run_files import EVAL_LOG, read_eval_log
from agents.training.sb3 import train
from agents.training.settings import build_env_kwargs


def write_raw_csv(eval_log: Path, path: Path, metric: str = "mean_distance") -> int:
    """``eval_log.csv`` of a run as the benchmark's raw rows, the log's ``metric`` column
    as the metric (NaN where an older log lacks it); returns their count."""
    log = read_eval_log(eval_log)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["env_steps", "wall_s", "return", "metric", "cost_of_transport"])
        for row in zip(log["timesteps"].astype(int), log["wall_s"], log["mean_return"],
                       log[metric], log["cost_of_transport"], strict=True):
            writer.writerow(row)
    return len(log["timesteps"])


def cases(settings: list[str], env_ids: list[str], seeds: list[int]) -> list[tuple[str, str, int]]:
    """(setting, env, seed) of every run, a setting's own env in place of ``env_ids``; a
    setting that starts from another's gait comes after it. ``ValueError`` for an unknown
    setting or a start that is not among ``settings``."""
    for name in settings:
        if name not in SETTINGS:
            raise ValueError(f"setting {name!r} is not one of {sorted(SETTINGS)}")
        start = SETTINGS[name].start
        if start not in (None, "clone") and start not in settings:
            raise ValueError(f"setting {name!r} starts from {start!r}'s gaits: add "
                             f"{start!r} to the settings (its runs already in --out are kept)")
    order = sorted(settings, key=lambda name: SETTINGS[name].start in settings)
    return [(name, env_id, seed) for name in order
            for env_id in ([SETTINGS[name].env_id] if SETTINGS[name].env_id else env_ids)
            for seed in seeds]


def run_name(setting_name: str, env_id: str, seed: int) -> str:
    return f"{setting_name}_{env_id.split('/')[-1]}_seed{seed}"


def starting_policy(setting: Setting, env_id: str, seed: int, out: Path,
                    assignments: list[str], index: dict[str, Any],
                    clone_steps: int | None = None) -> Path | None:
    """Where a run of ``setting`` starts: None (from scratch), a fresh clone of the task's
    baseline (``out/clones/<run>``, fitted on ``clone_steps`` baseline steps, default
    :data:`~agents.benchmark.task_gaits.CLONE_STEPS`) or the gait of ``setting.start``'s
    run of the same seed in ``index``."""
    from agents.benchmark.task_gaits import CLONE_STEPS, clone_baseline

    if setting.start is None:
        return None
    if setting.start == "clone":
        clone_dir = out / "clones" / run_name("clone", env_id, seed)
        if clone_dir.exists():
            shutil.rmtree(clone_dir)
        return clone_baseline(env_id, seed, clone_dir, assignments, setting.preset,
                              steps=clone_steps or CLONE_STEPS)
    source = next((run for run in index["runs"] if run["setting"] == setting.start
                   and run["seed"] == seed), None)
    if source is None:
        raise ValueError(f"no {setting.start!r} run of seed {seed} to start from")
    return out / source["gait"]


def run_benchmark(settings: list[str], env_ids: list[str], seeds: list[int], out: str | Path,
                  *, assignments: list[str] | None = None, final_episodes: int = 10,
                  clone_steps: int | None = None,
                  select_episodes: int | None = None) -> dict[str, Any]:
    """Train every setting × env × seed in ``out`` (each run in ``out/runs/<name>``) and
    write ``out/runs.json`` and ``out/raw/<name>.csv``; ``assignments`` (``a.b=v``) apply
    to every run after the setting's own; gaits are scored over ``final_episodes`` seeded
    episodes (twice as many on a task with its own success test); ``clone_steps`` and
    ``select_episodes`` replace the settings' own (a tiny test's); then the references
    (:func:`~agents.benchmark.scoring.score_baselines`). Runs and baselines already in
    ``runs.json`` are kept, not re-run, so a killed benchmark continues where it
    stopped."""
    from tqdm import tqdm

    from agents.benchmark.task_gaits import select_by_validation

    out = Path(out)
    todo = cases(settings, env_ids, seeds)
    out.mkdir(parents=True, exist_ok=True)
    index_path = out / "runs.json"
    index = (json.loads(index_path.read_text()) if index_path.exists()
             else {"created": time.strftime("%Y-%m-%dT%H:%M:%S"), "runs": []})
    threads = resolve_config("ppo")["torch_threads"]
    index.update({"versions": versions(), "machine": machine(threads)})
    index.pop("threshold", None)  # each run carries its own goal
    done = {run["name"] for run in index["runs"]}
    for setting_name, env_id, seed in tqdm(todo, desc="benchmark runs", unit="run"):
        setting = SETTINGS[setting_name]
        name = run_name(setting_name, env_id, seed)
        if name in done:
            continue
        goal = setting.goal or goal_of(env_id)
        # timed to this env's goal distance (a setting that stops at the goal)
        extra = [f"stop.distance={goal.at_least}"] if setting.stop_at_goal \
            and goal.unit == "m" else []
        extra += list(assignments or [])
        run_assignments = [*setting.assignments, *extra]
        run_dir = out / "runs" / name
        if run_dir.exists():  # a run killed before it was indexed: start it again
            shutil.rmtree(run_dir)
        started = time.time()
        start = starting_policy(setting, env_id, seed, out, run_assignments, index,
                                clone_steps)
        start_wall = time.time() - started
        overrides = {"env_id": env_id, "seed": seed,
                     **({"init_from": str(start)} if start is not None else {})}
        config = resolve_config(setting.algo, overrides=overrides,
                                assignments=run_assignments, preset=setting.preset)
        summary = train(config, run_dir, progress_bar=False, final_eval=False)
        process_wall = time.time() - started
        judged = judged_by_task(duck_env.task_of(env_id))
        raw = Path("raw") / f"{name}.csv"
        write_raw_csv(run_dir / EVAL_LOG, out / raw,
                      metric="success_rate" if judged else "mean_distance")
        figures = task_figures if judged else gait_figures
        episodes = final_episodes * (2 if judged else 1)
        gait, selection = run_dir / "best", None
        if setting.select_episodes:
            selection = select_by_validation(run_dir, env_id,
                                             select_episodes or setting.select_episodes,
                                             build_env_kwargs(config["env_kwargs"],
                                                              single=True))
            gait = run_dir / "selected"
        final = figures(env_id, gait, config["env_kwargs"], episodes)
        record = {
            "name": name, "setting": setting_name, "label": setting.label,
            "task": task_name(setting, env_id),
            "algo": setting.algo, "preset": config.get("preset"), "env_id": env_id,
            "seed": seed, "setting_assignments": list(setting.assignments),
            "assignments": extra,
            "metric": goal.metric, "metric_unit": goal.unit, "threshold": goal.at_least,
            "max_cost_of_transport": goal.max_cost_of_transport, "goal": goal.describe(),
            "raw_csv": str(raw), "env_steps": summary["num_timesteps"],
            "train_wall_s": summary["wall_s_this_session"],
            "setup_s": summary["setup_s_this_session"],
            "start_wall_s": round(start_wall, 1), "run_wall_s": round(process_wall, 1),
            "env_steps_per_s": summary["fps_this_session"],
            "started_from": None if start is None else str(start),
            "cpu": cpu_model(), "date": time.strftime("%Y-%m-%dT%H:%M:%S"),
            # the run's delivered gait, and its last policy
            "gait": str(gait.relative_to(out)),
            "final": {**final, "goal_met": goal.met(final["metric"],
                                                    final["cost_of_transport"])},
            "last": figures(env_id, run_dir / "final", config["env_kwargs"], episodes),
            "setting_detail": asdict(setting),
        }
        if selection is not None:
            record["selection"] = selection
            record["best_return"] = figures(env_id, run_dir / "best", config["env_kwargs"],
                                            episodes)
        index["runs"].append(record)
        index_path.write_text(json.dumps(index, indent=1))
    # as the runs: references already scored in runs.json are kept
    envs = list(dict.fromkeys(env_id for _, env_id, _ in todo))
    index["baselines"] = score_baselines(envs, final_episodes, index.get("baselines"))
    index_path.write_text(json.dumps(index, indent=1))
    return index
