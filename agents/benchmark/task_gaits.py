"""Task gaits on every seed: the documented chain for the heading and waypoint tasks, run
over seeds and judged by the task's own success test.

Per seed: the task's baseline (the steering controller) is cloned into a PPO policy
(:func:`agents.training.cloning.clone`: 100,000 baseline steps, 15 epochs), ``duck-train``'s
default (``fast``) preset trains from it (:func:`agents.training.sb3.train`, evaluations
of 8 episodes side by side, the best kept), and the best policy and the baseline are
compared over ``episodes`` seeded episodes (:func:`agents.evaluation.tasks.compare`). The
folder gets ``runs.json`` (versions, machine, per seed the success count, the steps and
wall seconds, the comparison) and ``summary.md`` (one row per seed).

PPO from scratch on the fast preset held the heading in 20/20 episodes on seed 0 but in
5/20 on seed 1 (docs/training.md); the clone starts every seed from a policy that
already steers.
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

import duck_env
from agents.benchmark.provenance import machine, versions
from agents.evaluation.tasks import compare, judged_by_task
from agents.training.config import resolve_config
from agents.training.settings import build_env_kwargs

CLONE_STEPS = 100_000  # baseline env steps the clone is fitted on
CLONE_EPOCHS = 15
EVAL_EPISODES = 8  # per in-training evaluation, side by side: one task draw is noisy
PASS_EPISODES = 18  # of 20: the bar for a task gait
# validation episodes' first seed (``select_episodes``): apart from the comparison's
# seeds 0, 1, ... and from the in-training evaluations' stream (seed + 10,000)
VALIDATION_SEED = 1_000


def candidates(run_dir: Path) -> list[tuple[str, Path]]:
    """The policies of a run a selection chooses among: each checkpoint (its model
    ``.zip``, the VecNormalize statistics beside it) by its env steps, then ``best/``."""
    found = []
    for model in (run_dir / "checkpoints").glob("rl_model_*_steps.zip"):
        steps = model.stem.removeprefix("rl_model_").removesuffix("_steps")
        if steps.isdigit():
            found.append((int(steps), model))
    return [(f"{steps:,} steps", model) for steps, model in sorted(found)] + [
        ("best", run_dir / "best")]


def pick(scores: list[dict[str, Any]]) -> dict[str, Any]:
    """The score with the most ``successes``, the higher ``mean_return`` breaking ties and
    the first of equals winning (an earlier policy: a later one must do better)."""
    return max(scores, key=lambda score: (score["successes"], score["mean_return"]))


def select_by_validation(run_dir: Path, env_id: str, episodes: int,
                         env_kwargs: dict[str, Any] | None = None) -> dict[str, Any]:
    """Score every :func:`candidates` policy of ``run_dir`` by the task's success test
    over ``episodes`` validation episodes (seeds :data:`VALIDATION_SEED`, ... : none of them
    is a comparison episode) and copy the one with the most successes, the mean return
    breaking ties, to ``run_dir/selected``. The in-training evaluations keep the best
    *return*, which these tasks' returns do not rank by success (their env pages say how).
    Returns the winner's label and every candidate's successes and mean return."""
    from tqdm import tqdm

    from agents.evaluation.tasks import task_rollout
    from agents.policies.loading import load_policy, policy_files
    from agents.training.run_files import CONFIG_FILE, MODEL_FILE, VECNORM_FILE

    env = duck_env.make(env_id, **(env_kwargs or {}))
    scores = []
    for label, path in tqdm(candidates(run_dir), desc="validation", unit="policy",
                            leave=False):
        policy = load_policy(path, env)
        runs = [task_rollout(env, policy, VALIDATION_SEED + k)[0] for k in range(episodes)]
        scores.append({"policy": label, "path": str(path),
                       "successes": sum(run.success for run in runs),
                       "mean_return": float(np.mean([run.episode_return for run in runs]))})
    env.close()
    winner = pick(scores)
    selected = run_dir / "selected"
    if selected.exists():
        shutil.rmtree(selected)
    source = Path(winner["path"])
    if source.is_dir():
        shutil.copytree(source, selected)
    else:  # a checkpoint: its model, its VecNormalize pair and the run's config
        selected.mkdir()
        for found, name in zip(policy_files(source), (MODEL_FILE, VECNORM_FILE, CONFIG_FILE),
                               strict=True):
            if found is not None:
                shutil.copy2(found, selected / name)
        _write_safe_files(selected)
    return {"episodes": episodes, "first_seed": VALIDATION_SEED,
            "selected": winner["policy"], "scores": scores}


def _write_safe_files(folder: Path) -> None:
    """The safe-format files of the checkpoint copied into ``folder`` (as ``duck-train``
    writes them beside best/ and final/), so a run can start from it (``init_from``, which
    reads them to widen a policy's inputs) and ``load_policy`` reads it without
    unpickling. The pickles read here are the run's own, just written."""
    from agents.policies.loading import load_sb3_files
    from agents.policies.safe_policy import save_safe

    model, vecnormalize, _, _ = load_sb3_files(folder)
    save_safe(model, vecnormalize, folder)


def chain_config(env_id: str, seed: int, clone_dir: Path,
                 assignments: list[str] | None = None,
                 preset: str | None = None) -> dict[str, Any]:
    """The ``duck-train`` config of one seed's PPO run: ``preset`` (default: the default,
    ``fast``) on ``env_id``, started from the policy in ``clone_dir``, evaluations of
    :data:`EVAL_EPISODES`, then ``assignments`` (``a.b=v``, e.g.
    ``env_kwargs.randomize=true``)."""
    return resolve_config("ppo", overrides={
        "env_id": env_id, "seed": seed, "init_from": str(clone_dir),
        "eval": {"episodes": EVAL_EPISODES}}, assignments=assignments, preset=preset)


def clone_baseline(env_id: str, seed: int, clone_dir: Path,
                   assignments: list[str] | None = None, preset: str | None = None,
                   steps: int = CLONE_STEPS, epochs: int = CLONE_EPOCHS) -> Path:
    """Fit a PPO policy to ``env_id``'s scripted baseline in ``clone_dir``
    (:func:`agents.training.cloning.clone`: ``steps`` baseline steps, ``epochs`` epochs),
    its value targets at the discount of the PPO run it starts (``preset`` and
    ``assignments``; their ``env_kwargs.`` entries shape the clone's env too)."""
    from agents.training.cloning import clone, clone_config

    gamma = resolve_config("ppo", overrides={"env_id": env_id}, assignments=assignments,
                           preset=preset)["hyperparams"]["gamma"]
    clone(env_id, clone_dir, steps=steps, epochs=epochs, gamma=gamma, seed=seed,
          config=clone_config(env_id, seed, gamma, [
              a for a in assignments or [] if a.startswith("env_kwargs.")]))
    return clone_dir


def run_task_gaits(env_id: str, seeds: list[int], out: str | Path, *,
                   assignments: list[str] | None = None, episodes: int = 20,
                   randomize: bool = False, clone_steps: int = CLONE_STEPS,
                   clone_epochs: int = CLONE_EPOCHS,
                   start_from: str | Path | None = None,
                   preset: str | None = None,
                   select_episodes: int | None = None) -> dict[str, Any]:
    """Clone, train and judge ``env_id``'s gait for each of ``seeds`` in ``out``
    (``out/clones/seed<k>``, ``out/runs/seed<k>``); ``assignments`` apply to the clone's
    env and the PPO run alike; the comparison runs ``episodes`` seeded episodes, in
    randomized water with ``randomize``; the clone is fitted on ``clone_steps`` baseline
    steps for ``clone_epochs`` epochs. ``start_from``: instead of a clone, each seed starts
    from the gait of the same seed in that earlier output folder (``runs/seed<k>/best``;
    e.g. the waypoint task from the heading gaits, whose bearing entries it shares).
    ``preset``: the PPO runs' (``duck-train --preset``). ``select_episodes``: each seed's
    gait is the policy :func:`select_by_validation` picks over that many validation
    episodes (``runs/seed<k>/selected``), not the best-return one; a seed already run
    gets its selection added. Seeds already in ``runs.json`` are kept."""
    from tqdm import tqdm

    from agents.training.sb3 import train

    if not judged_by_task(duck_env.task_of(env_id)):
        raise ValueError(f"{env_id} has no task figures of its own (a success test); "
                         f"use duck-benchmark for the forward task")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    index_path = out / "runs.json"
    index = (json.loads(index_path.read_text()) if index_path.exists()
             else {"created": time.strftime("%Y-%m-%dT%H:%M:%S"), "runs": []})
    index.update({"env_id": env_id, "assignments": list(assignments or []),
                  "episodes": episodes, "randomize": randomize, "versions": versions(),
                  "machine": machine(resolve_config("ppo")["torch_threads"]),
                  "clone_steps": clone_steps, "clone_epochs": clone_epochs,
                  "start_from": None if start_from is None else str(start_from),
                  "preset": preset or "fast"})
    if select_episodes is not None:
        index["select_episodes"] = select_episodes
    done = {run["seed"] for run in index["runs"]}
    for seed in tqdm(seeds, desc=f"{env_id.split('/')[-1]} seeds", unit="seed"):
        if seed in done:
            run = next(run for run in index["runs"] if run["seed"] == seed)
            if select_episodes is not None and "selection" not in run:
                run["selection"] = _selection(out / "runs" / f"seed{seed}", env_id,
                                              select_episodes, episodes, randomize,
                                              assignments, preset)
                index_path.write_text(json.dumps(index, indent=1))
            continue
        clone_dir, run_dir = out / "clones" / f"seed{seed}", out / "runs" / f"seed{seed}"
        for folder in (clone_dir, run_dir):  # a seed killed before it was indexed
            if folder.exists():
                shutil.rmtree(folder)
        started = time.time()
        if start_from is not None:
            clone_dir = Path(start_from) / "runs" / f"seed{seed}" / "best"
        else:
            clone_baseline(env_id, seed, clone_dir, assignments, preset, clone_steps,
                           clone_epochs)
        clone_wall = time.time() - started
        config = chain_config(env_id, seed, clone_dir, assignments, preset)
        summary = train(config, run_dir, progress_bar=False, final_eval=False)
        result = compare(env_id, [str(run_dir / "best")], episodes=episodes,
                         randomize=randomize, out=run_dir / "eval", names=["PPO (best)"],
                         env_kwargs=build_env_kwargs(config["env_kwargs"], single=True))
        gait, baseline = (result["policies"][name]["summary"] for name in
                          ("PPO (best)", next(iter(result["policies"]))))
        index["runs"].append({
            "seed": seed, "started_from": str(clone_dir), "clone_wall_s": round(clone_wall, 1),
            "env_steps": summary["num_timesteps"],
            "train_wall_s": summary["wall_s_this_session"],
            "env_steps_per_s": summary["fps_this_session"],
            "successes": round(gait["success_rate"] * episodes),
            "baseline_successes": round(baseline["success_rate"] * episodes),
            "gait": gait, "baseline": baseline, "table": result["table"]})
        if select_episodes is not None:
            index["runs"][-1]["selection"] = _selection(run_dir, env_id, select_episodes,
                                                        episodes, randomize, assignments,
                                                        preset)
        index_path.write_text(json.dumps(index, indent=1))
    (out / "summary.md").write_text(summary_page(index))
    return index


def _selection(run_dir: Path, env_id: str, select_episodes: int, episodes: int,
               randomize: bool, assignments: list[str] | None,
               preset: str | None) -> dict[str, Any]:
    """:func:`select_by_validation` on one seed's run, then its pick judged as the gait
    was (the comparison's ``episodes`` seeded episodes)."""
    config = resolve_config("ppo", overrides={"env_id": env_id}, assignments=assignments,
                            preset=preset)
    env_kwargs = build_env_kwargs(config["env_kwargs"], single=True)
    selection = select_by_validation(run_dir, env_id, select_episodes,
                                     {**env_kwargs, **({"randomize": True} if randomize
                                                       else {})})
    result = compare(env_id, [str(run_dir / "selected")], episodes=episodes,
                     randomize=randomize, out=run_dir / "eval_selected",
                     names=["PPO (selected)"], env_kwargs=env_kwargs)
    gait = result["policies"]["PPO (selected)"]["summary"]
    return {**selection, "successes": round(gait["success_rate"] * episodes), "gait": gait,
            "table": result["table"]}


def summary_table(index: dict[str, Any]) -> str:
    """Markdown: one row per seed (successes of the gait and of the baseline, steps, wall
    seconds), then how many seeds pass (≥ 18 of 20, scaled to the episodes run)."""
    episodes = index["episodes"]
    bar = int(np.ceil(PASS_EPISODES / 20 * episodes))
    runs = sorted(index["runs"], key=lambda run: run["seed"])
    selected = any("selection" in run for run in runs)
    lines = [f"| seed | {'best-return gait' if selected else 'gait'}: success | baseline: "
             "success | PPO env steps | clone + PPO wall s "
             "| env steps/s |" + (" selected by validation: success (policy) |" if selected
                                  else ""),
             "|---|---|---|---|---|---|" + ("---|" if selected else "")]
    for run in runs:
        pick = run.get("selection")
        lines.append(f"| {run['seed']} | {run['successes']}/{episodes} | "
                     f"{run['baseline_successes']}/{episodes} | {run['env_steps']:,} | "
                     f"{run['clone_wall_s'] + run['train_wall_s']:.0f} | "
                     f"{run['env_steps_per_s']:,.0f} |"
                     + (f" {pick['successes']}/{episodes} ({pick['selected']}) |" if pick
                        else (" - |" if selected else "")))
    # the gait is the selected policy where there is one
    passed = sum(run.get("selection", run)["successes"] >= bar for run in runs)
    lines.append(f"\n{passed} of {len(runs)} seeds at ≥ {bar}/{episodes} "
                 f"({index['env_id']}{', randomized water' if index['randomize'] else ''}).")
    return "\n".join(lines)


def summary_page(index: dict[str, Any]) -> str:
    """``summary.md``: a title naming the env and the chain, then :func:`summary_table`."""
    start = (f"from the gaits in {index['start_from']}" if index.get("start_from")
             else "from a clone of the steering baseline")
    return (f"# {index['env_id'].split('/')[-1]} gaits on every seed (`scripts/task_gaits.py`)"
            f"\n\nPPO ({index.get('preset', 'fast')} preset) {start}; each gait beside the "
            f"baseline over {index['episodes']} seeded episodes.\n\n{summary_table(index)}\n")
