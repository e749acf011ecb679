"""duck_env: a Gymnasium/MuJoCo underwater vehicle driven by duck-webbed-foot paddles.

``import duck_env`` registers ``duck_env/DuckSwim-v1`` (the buildable vehicle),
``duck_env/DuckSwim-v2`` (v1 with the fin plate law fitted to measured plates),
``duck_env/DuckSwim-v0`` (the original release, unchanged) and two tasks on the v1
vehicle, ``duck_env/DuckHeading-v1`` and ``duck_env/DuckWaypoint-v1``; ``gymnasium.make(
"duck_env:duck_env/DuckSwim-v1")`` imports this package first, so it needs no prior import.
"""

import os
import sys

# Headless Linux (no X11 or Wayland display): render off-screen with EGL unless the user
# chose a backend (Gymnasium's renderer reads MUJOCO_GL when it is first built).
if (sys.platform.startswith("linux") and "MUJOCO_GL" not in os.environ
        and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))):
    os.environ["MUJOCO_GL"] = "egl"

from gymnasium.envs.registration import load_env_creator, register, registry  # noqa: E402

from duck_env.simulation.sim import DuckSim, SimulationDiverged  # noqa: E402
from duck_env.tasks import HoldHeading, ReachWaypoint, SwimForward, Task  # noqa: E402
from duck_env.vehicle.config import DuckConfig, HullConfig, MechanismConfig, StopConfig  # noqa: E402

__version__ = "0.1.0"

# the current version: v1's vehicle with the fin plate law fitted to measured plates
ENV_ID = "duck_env/DuckSwim-v2"
ENV_ID_V2 = ENV_ID
ENV_ID_V1 = "duck_env/DuckSwim-v1"  # the buildable vehicle of v1 (the committed gaits', tasks')
ENV_ID_V0 = "duck_env/DuckSwim-v0"

# The forward envs' reward_threshold: the return of a 30-s episode at 1.5x the paper's
# drive on that env's vehicle, read off its multi-seed benchmark's evaluations, where the
# return is 49.9 per metre less about 1: DuckSwim-v1 at 8.625 m (docs/benchmark/
# summary.json: return_at_threshold, 429.1), DuckSwim-v0 at 1.868 m (docs/benchmark_v0/,
# 92.5), DuckSwim-v2 at 9.239 m (docs/benchmark_v2/, 459.7); DuckSwimOnboard-v1 shares
# v1's (below). The heading and waypoint tasks' are the
# lowest return at which every in-training evaluation (8 episodes) of the benchmark's PPO
# runs passed the task's success test in >= 90 % of its episodes (docs/benchmark/
# summary.json: return_for_success, 334.7 and 116.9, rounded up): enough to call a gait
# solved, not needed for it (most passing evaluations returned less; docs/envs/)
REWARD_THRESHOLDS = {ENV_ID_V1: 429.0, ENV_ID_V0: 92.5, ENV_ID_V2: 459.7}
TASK_REWARD_THRESHOLDS = {"heading": 335.0, "waypoint": 117.0}

for _id, _env, _vector in ((ENV_ID_V0, "DuckSwimEnv", "DuckSwimVectorEnv"),
                           (ENV_ID_V1, "DuckSwimV1Env", "DuckSwimV1VectorEnv"),
                           (ENV_ID_V2, "DuckSwimV2Env", "DuckSwimV2VectorEnv")):
    if _id not in registry:
        register(
            id=_id,
            entry_point=f"duck_env.envs.duck_swim:{_env}",
            vector_entry_point=f"duck_env.envs.duck_swim_vector:{_vector}",
            # the env's own 30 s of 20-ms steps, so gym.spec tells the horizon (the env
            # also truncates itself at episode_seconds, whatever frame_skip is)
            max_episode_steps=1500,
            reward_threshold=REWARD_THRESHOLDS.get(_id),
        )



# the vehicle versions a task can be registered on: their single and vector entry points
TASK_VEHICLES = {1: ("DuckSwimV1Env", "DuckSwimV1VectorEnv"),
                 2: ("DuckSwimV2Env", "DuckSwimV2VectorEnv")}


def register_task(task: Task, env_id: str | None = None, *,
                  reward_threshold: float | None = None, vehicle: int = 1, **options) -> str:
    """Register ``task`` on the vehicle of env version ``vehicle`` (1, the default, which
    duck_env's own task envs use; or 2, the current forward env's fin law) as a Gymnasium
    env (single and native vector), under ``env_id`` (default: the task's ``env_id``), with
    the task's ``episode_seconds`` and any other env ``options`` (e.g.
    ``observation_mode``); ``max_episode_steps`` is that episode in 20-ms control steps.
    Returns the id. Registering an id again is a no-op, as importing this package twice
    is."""
    env_id = env_id or task.env_id
    if not env_id:
        raise ValueError(f"{type(task).__name__} has no env_id: pass register_task(task, "
                         f"'namespace/Name-v1')")
    if isinstance(vehicle, bool) or vehicle not in TASK_VEHICLES:
        raise ValueError(f"vehicle must be one of {sorted(TASK_VEHICLES)} (an env version), "
                         f"got {vehicle!r}")
    single, vector = TASK_VEHICLES[vehicle]
    entry_point = f"duck_env.envs.duck_swim:{single}"
    if env_id in registry and registry[env_id].entry_point != entry_point:
        raise ValueError(f"{env_id} is registered on {registry[env_id].entry_point}, not on "
                         f"vehicle {vehicle}'s {entry_point}: register the task under "
                         f"another id")
    if env_id not in registry:
        seconds = float(task.episode_seconds)
        register(
            id=env_id,
            entry_point=entry_point,
            vector_entry_point=f"duck_env.envs.duck_swim_vector:{vector}",
            kwargs={"task": task, **({} if seconds == 30.0 else {"episode_seconds": seconds}),
                    **options},
            max_episode_steps=max(1, round(seconds / 0.02)),
            reward_threshold=reward_threshold,
        )
    return env_id


def is_duck_env(env_id: str) -> bool:
    """``env_id`` is registered on one of duck_env's envs (by this package, or by
    :func:`register_task`)."""
    entry_point = registry[env_id].entry_point if env_id in registry else None
    return isinstance(entry_point, str) and entry_point.startswith("duck_env.envs.")


def version_of(env_id: str):
    """The env version (:class:`duck_env.envs.options.EnvVersion`: its number, vehicle and
    options) ``gymnasium.make(env_id)`` builds, read off its registration without building
    the env."""
    import gymnasium

    return load_env_creator(gymnasium.spec(env_id).entry_point).version


def task_of(env_id: str) -> Task:
    """The task ``gymnasium.make(env_id)`` poses (a fresh copy), read off its registration
    without building the env: what the tooling asks of it (baseline, figures, hints)."""
    import gymnasium

    from duck_env.envs.options import EnvOptions

    version = version_of(env_id)
    options = {k: v for k, v in gymnasium.spec(env_id).kwargs.items() if k in version.options}
    return EnvOptions.of(version, **options).make_task()


# Tasks beyond swimming forward, on the v1 vehicle (duck_env.tasks); each task carries its id
HEADING_ENV_ID = register_task(HoldHeading(),
                               reward_threshold=TASK_REWARD_THRESHOLDS["heading"])
WAYPOINT_ENV_ID = register_task(ReachWaypoint(),
                                reward_threshold=TASK_REWARD_THRESHOLDS["waypoint"])

# The same tasks observed through the vehicle's onboard sensors, with 0-40 ms delays
# (duck_env.sensing; docs/onboard.md)
ONBOARD = {"observation_mode": "onboard", "latency": True}
# their rewards are the ground-truth envs' (read off the true state, whatever the
# observation), so their thresholds are too
ONBOARD_ENV_ID = register_task(SwimForward(), "duck_env/DuckSwimOnboard-v1",
                               reward_threshold=REWARD_THRESHOLDS[ENV_ID_V1], **ONBOARD)
ONBOARD_HEADING_ENV_ID = register_task(
    HoldHeading(), "duck_env/DuckHeadingOnboard-v1",
    reward_threshold=TASK_REWARD_THRESHOLDS["heading"], **ONBOARD)
ONBOARD_WAYPOINT_ENV_ID = register_task(
    ReachWaypoint(), "duck_env/DuckWaypointOnboard-v1",
    reward_threshold=TASK_REWARD_THRESHOLDS["waypoint"], **ONBOARD)
ONBOARD_ENV_IDS = (ONBOARD_ENV_ID, ONBOARD_HEADING_ENV_ID, ONBOARD_WAYPOINT_ENV_ID)

# every env duck_env registers
ENV_IDS = (ENV_ID, ENV_ID_V1, ENV_ID_V0, HEADING_ENV_ID, WAYPOINT_ENV_ID, *ONBOARD_ENV_IDS)


def make(env_id: str = ENV_ID, **kwargs):
    """``gymnasium.make(env_id, **kwargs)`` with a ``TimeLimit`` that agrees with the
    ``episode_seconds`` (and ``frame_skip``, ``config``) given: the registry's
    ``max_episode_steps`` is that of the default 30-s (waypoint: 60-s) episode, so a longer
    episode needs a longer limit (``max_episode_steps`` in ``kwargs`` wins)."""
    import gymnasium

    from duck_env.envs.duck_swim import episode_steps

    if "max_episode_steps" not in kwargs and (
            "episode_seconds" in kwargs or "frame_skip" in kwargs or "config" in kwargs):
        kwargs["max_episode_steps"] = episode_steps(env_id, kwargs)
    return gymnasium.make(env_id, **kwargs)

__all__ = [
    "make",
    "is_duck_env",
    "register_task",
    "task_of",
    "version_of",
    "ENV_IDS",
    "HEADING_ENV_ID",
    "WAYPOINT_ENV_ID",
    "ENV_ID",
    "ENV_ID_V0",
    "ENV_ID_V1",
    "ENV_ID_V2",
    "DuckConfig",
    "DuckSim",
    "HullConfig",
    "MechanismConfig",
    "SimulationDiverged",
    "StopConfig",
]
