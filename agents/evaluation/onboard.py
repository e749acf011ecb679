"""How gaits do under the onboard sensors' noise and latency: each gait on its own task and
water, exactly observed, with the sensors' errors, with the errors and 0-40 ms delays, and
with those delays and every sensor's errors scaled by a factor drawn per episode from
0.5-2 (``randomize.sensor_noise``: a unit other than the datasheet's typical one).

A ground-truth gait cannot read onboard observations, so it runs on
``observation_mode="sensed_truth"``: the same errors and delays applied to its own inputs
(:mod:`duck_env.sensing.truth`; its hull velocity and fin entries have no sensor and stay
exact, so this is its best case). An onboard gait runs on its own env, its "exact"
condition with the sensors' errors off. Forward gaits are judged by the mean 30-s distance,
task gaits by their task's success test.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

import duck_env
from agents.evaluation.rollouts import rollout
from agents.evaluation.tasks import judged_by_task, task_rollout
from agents.policies.loading import trained_env
from duck_env.envs.options import VECTOR_ONLY_OPTIONS
from duck_env.sensing import SensorSuite
from duck_env.vehicle.randomization import Randomization

CONDITIONS = ("exact", "sensor noise", "noise + 0-40 ms latency",
              "noise ×0.5-2 + latency")
SENSOR_SPREAD = (0.5, 2.0)  # the last condition's range of factors on the sensors' errors
BASELINE = "baseline"


@dataclasses.dataclass(frozen=True)
class Gait:
    """A gait to judge: a policy folder (or :data:`BASELINE`: the task's baseline) on
    ``env_id`` with ``env_kwargs`` (its training env's)."""

    name: str
    policy: str
    env_id: str
    env_kwargs: dict[str, Any] = dataclasses.field(default_factory=dict)


def gait_of(folder: str | Path) -> Gait:
    """A committed or trained policy folder with the env its ``config.yaml`` names (an
    open-loop stroke without one swims DuckSwim-v1)."""
    folder = Path(folder)
    config_file = folder / "config.yaml"
    config = yaml.safe_load(config_file.read_text()) if config_file.exists() else {}
    name = folder.name if folder.name not in ("best", "final") else \
        f"{folder.parent.name}/{folder.name}"
    # the run's vector-env options (num_threads) do not apply to the single envs here
    kwargs = {key: value for key, value in (config.get("env_kwargs") or {}).items()
              if key not in VECTOR_ONLY_OPTIONS}
    return Gait(name, str(folder), trained_env(folder)[0], kwargs)


def condition_kwargs(env_kwargs: dict[str, Any], env_id: str, condition: str,
                     ) -> dict[str, Any]:
    """The env options of ``condition`` (one of :data:`CONDITIONS`) for a gait trained on
    ``env_id`` with ``env_kwargs``."""
    if condition not in CONDITIONS:
        raise ValueError(f"condition must be one of {list(CONDITIONS)}, got {condition!r}")
    registered = gym.spec(env_id).kwargs
    onboard = env_kwargs.get("observation_mode",
                             registered.get("observation_mode")) == "onboard"
    out = dict(env_kwargs)
    if not onboard:
        out.pop("observation_mode", None)
        if condition != "exact":
            out["observation_mode"] = "sensed_truth"
    if condition == "exact":
        out.update(latency=False)
        if onboard:
            out["sensors"] = SensorSuite.clean()
        else:
            out.pop("latency")
    else:
        out["latency"] = condition != "sensor noise"
    if condition == CONDITIONS[3]:
        water = Randomization.of(out.get("randomize"))
        if water is not None:
            out["randomize"] = dataclasses.replace(water, sensor_noise=SENSOR_SPREAD)
        else:  # nominal water at the vehicle's own density
            probe = duck_env.make(env_id, **{k: v for k, v in env_kwargs.items()
                                             if k == "config"})
            out["randomize"] = Randomization.sensors_only(SENSOR_SPREAD,
                                                          probe.unwrapped.config.rho)
            probe.close()
    return out


def judge(gait: Gait, condition: str, episodes: int) -> dict[str, Any]:
    """``episodes`` seeded episodes (seeds 0, 1, ...) of ``gait`` under ``condition``: the
    mean and range of the distance (forward) or the success count (a task's)."""
    from agents.policies.baseline import baseline_policy
    from agents.policies.loading import load_policy

    env = duck_env.make(gait.env_id, **condition_kwargs(gait.env_kwargs, gait.env_id,
                                                        condition))
    policy = (baseline_policy(env) if gait.policy == BASELINE
              else load_policy(gait.policy, env))
    try:
        if judged_by_task(env.unwrapped.task):
            runs = [task_rollout(env, policy, seed)[0] for seed in range(episodes)]
            return {"success": sum(run.success for run in runs), "episodes": episodes,
                    "diverged": any(run.diverged for run in runs)}
        runs = [rollout(env, policy, seed)[0] for seed in range(episodes)]
        distance = np.array([run.distance for run in runs])
        return {"distance_mean": float(distance.mean()), "distance_min": float(distance.min()),
                "distance_max": float(distance.max()), "episodes": episodes,
                "diverged": any(run.diverged for run in runs)}
    finally:
        env.close()


def cell(result: dict[str, Any]) -> str:
    """A table cell: ``mean (min-max) m`` or ``k/n``; a diverged run is marked."""
    mark = " (diverged)" if result["diverged"] else ""
    if "success" in result:
        return f"{result['success']}/{result['episodes']}{mark}"
    return (f"{result['distance_mean']:.2f} ({result['distance_min']:.2f}-"
            f"{result['distance_max']:.2f}) m{mark}")


def markdown_table(rows: list[tuple[Gait, dict[str, dict[str, Any]]]]) -> str:
    """One row per gait: its env, its water, and a cell per condition."""
    lines = ["| gait | env | water | " + " | ".join(CONDITIONS) + " |",
             "|---|---|---|" + "---|" * len(CONDITIONS)]
    for gait, results in rows:
        water = "randomized" if gait.env_kwargs.get("randomize") else "nominal"
        lines.append(f"| {gait.name} | {gait.env_id.split('/')[-1]} | {water} | "
                     + " | ".join(cell(results[c]) for c in CONDITIONS) + " |")
    return "\n".join(lines)


def table(gaits: list[Gait], episodes: dict[bool, int]) -> tuple[str, list]:
    """Judge every gait under every condition (``episodes[judged_by_task]`` episodes
    each), with a progress bar; returns the markdown table and the raw results."""
    from tqdm import tqdm

    rows = []
    with tqdm(total=len(gaits) * len(CONDITIONS), desc="gaits × conditions") as bar:
        for gait in gaits:
            by_task = duck_env.task_of(gait.env_id).metric_columns is not None
            results = {}
            for condition in CONDITIONS:
                results[condition] = judge(gait, condition, episodes[by_task])
                bar.update()
            rows.append((gait, results))
    return markdown_table(rows), [
        {"gait": dataclasses.asdict(gait), "results": results} for gait, results in rows]


