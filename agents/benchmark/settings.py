"""What the benchmark trains: its settings (algorithm, preset, start, env) and the goal each
setting's runs are judged by.

A setting on the forward task is judged by the 30-s distance (m) against 1.5 × the paper's
drive on its env's vehicle (:func:`threshold_of`); the energy setting by the distance at a
bounded electrical cost of transport; a task with a success test of its own (heading,
waypoint) by the fraction of episodes that pass it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import duck_env
from agents.evaluation.tasks import judged_by_task

# the paper's faster drive on v1 (t0 = 1 s: 5.75 m in 30 s, README); 1.5 × it is v1's goal
PAPER_DRIVE_DISTANCE = 5.75  # m
# the paper's drive at t0 = 1 s on each env version's vehicle (m in 30 s): v0's swims
# 1.245 m (docs/v0.md, duck-evaluate --env-id duck_env/DuckSwim-v0), v2's 6.159 m
# (agents.paper.experiment.run_torque(1.0, config=DuckConfig.v2()); tested)
PAPER_DRIVE_DISTANCES = {0: 1.245, 1: PAPER_DRIVE_DISTANCE, 2: 6.159}
TASK_PASS_RATE = 0.9  # a task gait passes 18 of 20 episodes (the training issue's bar)
TASK_EVAL_EPISODES = 8  # per in-training evaluation of a task run: one draw is noisy


def threshold_of(env_id: str) -> float:
    """The gait criterion on ``env_id`` (m in 30 s): 1.5 × the paper's drive at t0 = 1 s
    on that env's vehicle (its version's: v0's is not v1's)."""
    return 1.5 * PAPER_DRIVE_DISTANCES[duck_env.version_of(env_id).number]


@dataclass(frozen=True)
class Goal:
    """What a run must reach at one evaluation: ``metric`` at least ``at_least`` (in the
    metric's unit) and, where given, an electrical cost of transport at most
    ``max_cost_of_transport`` (J/m) at the same evaluation."""

    metric: str
    unit: str
    at_least: float
    max_cost_of_transport: float | None = None

    def met(self, metric: float, cost_of_transport: float) -> bool:
        """Whether an evaluation (or a gait) with these figures meets the goal; a NaN cost
        of transport never meets a bound on it."""
        if not metric >= self.at_least:
            return False
        bound = self.max_cost_of_transport
        return bound is None or cost_of_transport <= bound

    def describe(self) -> str:
        text = (f"{self.metric} ≥ {self.at_least:g} {self.unit}" if self.unit == "m"
                else f"{self.metric} ≥ {self.at_least:g} ({self.unit})")
        if self.max_cost_of_transport is not None:
            text += f" at ≤ {self.max_cost_of_transport:g} J/m electrical cost of transport"
        return text


@dataclass(frozen=True)
class Setting:
    """One trained configuration: a label, the algorithm, its preset and any ``a.b=v``
    assignments (as ``duck-train --set``). ``env_id``: the env it is for (None: every env
    of the benchmark's ``--env-ids``); ``task``: its section of the results (default: the
    env's name); ``goal``: what its runs must reach (default :func:`goal_of` the env);
    ``start``: ``"clone"`` (a clone of the task's scripted baseline) or another setting's
    name (its run of the same seed's gait), else from scratch; ``select_episodes``: the
    gait is the checkpoint with the most successes over that many validation episodes
    (:func:`agents.benchmark.task_gaits.select_by_validation`), not the best return;
    ``stop_at_goal``: each run stops once an evaluation reaches its env's goal distance."""

    label: str
    algo: str = "ppo"
    preset: str | None = None
    assignments: tuple[str, ...] = field(default_factory=tuple)
    env_id: str | None = None
    task: str | None = None
    goal: Goal | None = None
    start: str | None = None
    select_episodes: int | None = None
    stop_at_goal: bool = False


def goal_of(env_id: str) -> Goal:
    """The default goal on ``env_id``: 1.5 × the paper's drive on the forward task, a pass
    rate of :data:`TASK_PASS_RATE` where the task has its own success test."""
    if judged_by_task(duck_env.task_of(env_id)):
        return Goal("success rate", "fraction of episodes", TASK_PASS_RATE)
    return Goal("30-s distance", "m", threshold_of(env_id))


def task_name(setting: Setting, env_id: str) -> str:
    """The results section a setting's runs on ``env_id`` belong to."""
    return setting.task or env_id.split("/")[-1]


OFF_POLICY_BUDGET = ("stop.wall_s=150", "eval.freq=5000")

SETTINGS: dict[str, Setting] = {
    "ppo-fast": Setting("PPO fast", "ppo", "fast"),
    # the zoo's settings are timed to the threshold only: they need 1 M steps to finish
    # (at most 450k steps: the slowest of five seeds needed 420k)
    "ppo-zoo": Setting("PPO zoo (to the threshold)", "ppo", "zoo",
                       ("total_timesteps=450000",), stop_at_goal=True),
    # off-policy: one gradient step per vector step is out of reach of PPO's step budget
    # here, so each gets the same wall-time budget (evaluated often enough to stop near it)
    "sac": Setting("SAC (zoo MuJoCo settings, 150 s)", "sac", None, OFF_POLICY_BUDGET),
    "td3": Setting("TD3 (zoo MuJoCo settings, 150 s)", "td3", None, OFF_POLICY_BUDGET),
    # the energy task's documented command (duck-train --preset energy), from scratch
    "ppo-energy": Setting(
        "PPO energy preset", "ppo", "energy", env_id=duck_env.ENV_ID_V1,
        task="energy (DuckSwim-v1, energy_cost_weight 0.05)",
        goal=Goal("30-s distance", "m", 9.0, max_cost_of_transport=6.5)),
    # the task chain of scripts/task_gaits.py: the fast preset from a clone of the
    # steering controller; then the zoo preset at half its learning rate on the waypoint
    # task from each seed's heading gait (docs/training.md#task-gaits-on-every-seed). 500k
    # waypoint steps, not the documented chain's 1 M: on every seed of that chain a
    # checkpoint at or before 500k passed >= 19 of 20 validation episodes
    # (docs/task_gaits/waypoint/seed<k>.json)
    "ppo-heading": Setting(
        "PPO fast from a clone of the steering controller", "ppo", "fast",
        (f"eval.episodes={TASK_EVAL_EPISODES}",), env_id=duck_env.HEADING_ENV_ID,
        start="clone", select_episodes=20),
    "ppo-waypoint": Setting(
        "PPO zoo (learning rate 3e-4) from the heading gait, 500k steps", "ppo", "zoo",
        (f"eval.episodes={TASK_EVAL_EPISODES}", "hyperparams.learning_rate=3e-4",
         "total_timesteps=500000"),
        env_id=duck_env.WAYPOINT_ENV_ID, start="ppo-heading", select_episodes=20),
}
