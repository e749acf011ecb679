"""The options of every DuckSwim env, written once: :class:`EnvOptions`, and what each
version of the env (:class:`EnvVersion`) takes and defaults to.

The single env, the native vector env, ``duck_env.make``, ``EzPickle`` and the docs' env
pages all read these, so an option is added, defaulted and checked in one place. A
version's differences (its default vehicle, reset noise, info names, what it reports)
are data in its :class:`EnvVersion`, not branches in the control loop.
"""

from __future__ import annotations

import copy
import dataclasses
import inspect
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from duck_env.sensing import Latency, SensorSuite
from duck_env.tasks import SwimForward, Task
from duck_env.vehicle.config import DuckConfig
from duck_env.vehicle.randomization import Randomization

CONTROL_STEP = 0.02  # s: v1's control period, whatever the physics step
MAX_FRAME_SKIP = 2**31 - 1  # substeps per call: a C int in the kernel
MAX_RESET_NOISE = 1.0  # beyond 1 rad the shafts could start past their stops
RENDER_MODES = ("human", "rgb_array")


def control_frame_skip(config: DuckConfig) -> int:
    """Substeps per 20-ms control step at ``config.timestep`` (at least 1)."""
    if not isinstance(config, DuckConfig):
        raise ValueError(f"config must be a DuckConfig, got {type(config).__name__}")
    return max(1, round(CONTROL_STEP / config.timestep))


@dataclass(frozen=True)
class EnvVersion:
    """What one version of the env takes, defaults to and reports.

    Attributes:
        number: 0, 1 or 2, as in the env id.
        default_config: the vehicle when ``config`` is not given.
        default_frame_skip: substeps per control step of a config, when ``frame_skip``
            is not given.
        default_reset_noise_scale: reset noise (rad, and m/s or rad/s) when not given.
        options: the :class:`EnvOptions` fields this version accepts.
        reports_electrical_power: ``info["electrical_power"]`` (W) and the energy cost.
        reports_water: the reset ``info`` reports the episode's water and supply.
        info_names: the names of the recorded ``info`` entries (``"v0"``: ``fin_force``,
            ``stop_force``; ``"v1"`` (also v2's): ``fin_thrust``, ``stop_torque``, the
            servo's).
        planar_info: ``info`` also has ``y_velocity`` and ``distance_from_origin``.
    """

    number: int
    default_config: Callable[[], DuckConfig]
    default_frame_skip: Callable[[DuckConfig], int]
    default_reset_noise_scale: float
    options: frozenset[str]
    reports_electrical_power: bool
    reports_water: bool
    info_names: str
    planar_info: bool


_V1_ONLY = frozenset({"energy_cost_weight", "task", "task_weights", "randomize",
                      "observation_mode",
                      "sensors", "latency", "observation_history",
                      "privileged_observation"})
OBSERVATION_MODES = ("ground_truth", "onboard", "sensed_truth")


@dataclass(frozen=True)
class EnvOptions:
    """The options of a DuckSwim env, as ``gymnasium.make(env_id, **options)`` takes them.

    Build with :meth:`of`, which fills a version's defaults and checks every field. The
    vector env takes the same options plus ``num_envs``, ``num_threads``,
    ``max_episode_steps`` and ``autoreset_mode``.

    Attributes:
        config: the vehicle (:class:`~duck_env.vehicle.config.DuckConfig`, or a nested dict
            of the fields to change on the version's vehicle, as a YAML file gives);
            default: the version's.
        frame_skip: physics substeps per control step (1 to 2³¹−1); default: v0 4, v1 and v2
            as many as make a 20-ms control step.
        episode_seconds: simulated time (s, > 0) after which the episode is truncated.
        forward_reward_weight: reward per m/s of the hull along world x (finite).
        ctrl_cost_weight: cost per Σ action² (finite).
        energy_cost_weight: cost per W of the servos' electrical power (≥ 0; not v0).
        reset_noise_scale: uniform start noise on the shaft angles (rad) and all joint
            velocities (m/s or rad/s), in [0, 1]; default v0 0.01, v1 and v2 1e-3.
        exclude_current_positions_from_observation: leave the hull's x, y, z out of the
            observation.
        task: a :class:`~duck_env.tasks.Task` (not v0; default: ``SwimForward`` of the
            three weights, which must then stay at their defaults).
        task_weights: the task's reward weights to change (not v0): a mapping of its
            ``*_weight`` fields to values, e.g. ``{"heading_weight": 3.0}`` on the heading
            task, checked as the task checks them (``Task.with_weights``); a config file
            or ``duck-train --env task_weights.heading_weight=3`` can give it.
        randomize: domain randomization (not v0): ``True``, a dict of
            :class:`~duck_env.vehicle.randomization.Randomization` fields, or one.
        backend: ``"c"``, ``"numpy"`` or ``"auto"``; default ``DUCK_ENV_BACKEND``.
        render_mode: ``None``, ``"human"`` or ``"rgb_array"`` (single env only).
        width, height: rendered frame size (pixels, ≥ 1).
        camera_name: a camera of the model, or ``None`` for the tracking camera.
        observation_mode: ``"ground_truth"`` (the simulator's state), ``"onboard"``
            (not v0: what the vehicle's sensors read, with their noise; no linear
            velocity, no fin angles, no position; see ``docs/onboard.md``) or
            ``"sensed_truth"`` (not v0: the ground-truth entries through the onboard
            sensors' errors and delays, for running a ground-truth gait as on a vehicle).
        sensors: the onboard sensors (onboard and sensed_truth): a
            :class:`~duck_env.sensing.SensorSuite`, a dict of its fields, or ``None`` for
            the datasheet defaults.
        latency: observation and action delays (onboard and sensed_truth): ``True`` for
            0-40 ms each, drawn per episode; a :class:`~duck_env.sensing.Latency` or a dict of its
            fields (a number is a fixed delay, s); ``None``/``False``: none.
        observation_history: frames in the onboard observation, 1 to 50 (a frame stack:
            the newest and the ones before it, for a feed-forward policy to read rates
            and delays off).
        privileged_observation: the onboard observation also holds the ground-truth one
            (``privileged``, before the task's entries), for a critic that reads ground
            truth; an actor must not (agents' ``PrivilegedCriticPolicy`` masks it).
    """

    config: DuckConfig
    frame_skip: int
    episode_seconds: float = 30.0
    forward_reward_weight: float = 1.0
    ctrl_cost_weight: float = 1e-3
    energy_cost_weight: float = 0.0
    reset_noise_scale: float = 1e-3
    exclude_current_positions_from_observation: bool = True
    task: Task | None = None
    task_weights: Mapping[str, float] | None = None
    randomize: bool | dict | Randomization | None = None
    backend: str | None = None
    render_mode: str | None = None
    width: int = 480
    height: int = 480
    camera_name: str | None = None
    observation_mode: str = "ground_truth"
    sensors: SensorSuite | dict | None = None
    latency: bool | dict | Latency | None = None
    observation_history: int = 1
    privileged_observation: bool = False

    @classmethod
    def of(cls, version: EnvVersion, **given: Any) -> EnvOptions:
        """The options ``given`` with ``version``'s defaults for the rest, checked:
        ``TypeError`` for a name the version does not take, ``ValueError`` naming the
        first invalid value and its allowed range."""
        unknown = sorted(set(given) - version.options)
        if unknown:
            raise TypeError(f"DuckSwim-v{version.number} got unexpected option(s) {unknown}; "
                            f"it takes {sorted(version.options)}")
        values = dict(given)
        config = values.get("config")
        if config is None:
            config = version.default_config()
        elif isinstance(config, Mapping):  # fields changed on the version's own vehicle
            config = DuckConfig.from_dict(dict(config), base=version.default_config())
        if not isinstance(config, DuckConfig):
            raise ValueError(f"config must be a DuckConfig, got {type(config).__name__}")
        values["config"] = config
        if values.get("frame_skip") is None:
            values["frame_skip"] = version.default_frame_skip(config)
        values.setdefault("reset_noise_scale", version.default_reset_noise_scale)
        options = cls(**values)
        options.check()
        return options

    def check(self) -> None:
        """Raise ``ValueError`` naming the first invalid option and its allowed range (the
        reward weights are the task's to check: :class:`~duck_env.tasks.SwimForward`)."""
        skip = self.frame_skip
        if isinstance(skip, bool) or not _is_integer(skip) or not 1 <= skip <= MAX_FRAME_SKIP:
            raise ValueError(f"frame_skip must be an integer in [1, {MAX_FRAME_SKIP}], got "
                             f"{skip!r}")
        if not (_is_real(self.episode_seconds) and math.isfinite(self.episode_seconds)
                and self.episode_seconds > 0):
            raise ValueError(f"episode_seconds must be a finite number > 0, got "
                             f"{self.episode_seconds!r}")
        if not (_is_real(self.reset_noise_scale)
                and 0 <= self.reset_noise_scale <= MAX_RESET_NOISE):
            raise ValueError(f"reset_noise_scale must be a number in [0, {MAX_RESET_NOISE}] "
                             f"(rad and m/s or rad/s), got {self.reset_noise_scale!r}")
        if self.render_mode is not None and self.render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode={self.render_mode!r} is not one of "
                             f"{list(RENDER_MODES)}")
        for name in ("width", "height"):
            size = getattr(self, name)
            if isinstance(size, bool) or not _is_integer(size) or size < 1:
                raise ValueError(f"{name} must be an integer >= 1 (pixels), got {size!r}")
        if self.observation_mode not in OBSERVATION_MODES:
            raise ValueError(f"observation_mode={self.observation_mode!r} is not one of "
                             f"{list(OBSERVATION_MODES)}")
        if self.sensed:
            if self.include_position:
                raise ValueError(f"observation_mode={self.observation_mode!r} observes no "
                                 f"position: keep "
                                 f"exclude_current_positions_from_observation=True")
            self.make_sensors()
            Latency.of(self.latency)
        elif self.sensors is not None or self.latency not in (None, False):
            raise ValueError("sensors and latency apply to observation_mode='onboard' or "
                             "'sensed_truth' only")
        randomization = self.make_randomization()
        if randomization is not None and randomization.randomizes_sensors and not self.sensed:
            raise ValueError("randomize.sensor_noise applies to observation_mode='onboard' or "
                             "'sensed_truth' only (the ground truth has no sensors)")
        if not self.onboard and (self.observation_history != 1
                                 or self.privileged_observation):
            raise ValueError("observation_history and privileged_observation apply to "
                             "observation_mode='onboard' only")
        history = self.observation_history
        if isinstance(history, bool) or not _is_integer(history) or not 1 <= history <= 50:
            raise ValueError(f"observation_history must be an integer in [1, 50] (frames), "
                             f"got {history!r}")
        if self.task_weights is not None:
            if not isinstance(self.task_weights, Mapping):
                raise ValueError(f"task_weights must be a mapping of the task's reward "
                                 f"weights to numbers, got {self.task_weights!r}")
            self.make_task()  # names a weight the task lacks, or a value it refuses

    @property
    def onboard(self) -> bool:
        """The observation is the onboard sensors' (``observation_mode="onboard"``)."""
        return self.observation_mode == "onboard"

    @property
    def sensed(self) -> bool:
        """The observation passes through the sensors' errors (onboard or sensed_truth)."""
        return self.observation_mode != "ground_truth"

    def make_sensors(self) -> SensorSuite:
        """The onboard sensors (``sensors``), checked."""
        return SensorSuite.of(self.sensors)

    def make_latency(self) -> Latency | None:
        """The onboard delays (``latency``), or ``None``."""
        return Latency.of(self.latency)

    def make_task(self) -> Task:
        """The env's own task: a copy of ``task`` (each env keeps its own state), or
        ``SwimForward`` of the three weights (which checks them), with ``task_weights``
        changed; ``TypeError`` for what is not a :class:`~duck_env.tasks.Task`."""
        task = self._task()
        return task.with_weights(**dict(self.task_weights)) if self.task_weights else task

    def _task(self) -> Task:
        default = SwimForward(self.forward_reward_weight, self.ctrl_cost_weight,
                              self.energy_cost_weight)
        if self.task is None:
            return default
        if not isinstance(self.task, Task):
            raise TypeError(f"task must be a duck_env.tasks.Task, got "
                            f"{type(self.task).__name__}")
        if default != SwimForward():
            raise ValueError("forward_reward_weight, ctrl_cost_weight and energy_cost_weight "
                             "set the default SwimForward task; with task=... set them on "
                             "the task")
        return copy.deepcopy(self.task)

    def make_randomization(self) -> Randomization | None:
        """The episodes' domain randomization (``randomize``), or ``None``."""
        return Randomization.of(self.randomize)

    def sensor_noise_span(self) -> tuple[float, float] | None:
        """The range of the sensors' per-episode noise factors (``randomize.sensor_noise``),
        or ``None`` when they keep their figures."""
        randomization = self.make_randomization()
        if randomization is None or not randomization.randomizes_sensors:
            return None
        return randomization.sensor_noise

    @property
    def include_position(self) -> bool:
        """The observation starts with the hull's position."""
        return not self.exclude_current_positions_from_observation

    @property
    def dt(self) -> float:
        """Control step (s): ``frame_skip`` × ``config.timestep``."""
        return self.config.timestep * self.frame_skip


def _is_integer(value: Any) -> bool:
    return isinstance(value, (int, np.integer))


def _is_real(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(
        value, (int, float, np.integer, np.floating))


def option_help() -> dict[str, str]:
    """Each option's description, read off :class:`EnvOptions`' docstring (its one
    source), for the docs' env pages."""
    help_text: dict[str, str] = {}
    lines = inspect.cleandoc(EnvOptions.__doc__ or "").splitlines()
    start = lines.index("Attributes:") + 1
    names: list[str] = []
    for line in lines[start:]:
        if line.startswith("    ") and not line.startswith("        "):
            head, _, text = line.strip().partition(": ")
            names = [name.strip() for name in head.split(",")]
            for name in names:
                help_text[name] = text
        elif line.startswith("        "):
            for name in names:
                help_text[name] += " " + line.strip()
    return help_text


ALL_OPTIONS = frozenset(field.name for field in dataclasses.fields(EnvOptions))
# options of the native vector env alone: how a batch is computed, not the MDP (a
# training run's env_kwargs may hold one; a single env of that run refuses it)
VECTOR_ONLY_OPTIONS = ("num_threads",)

V0 = EnvVersion(
    number=0, default_config=DuckConfig.v0, default_frame_skip=lambda config: 4,
    default_reset_noise_scale=0.01, options=ALL_OPTIONS - _V1_ONLY,
    reports_electrical_power=False, reports_water=False, info_names="v0", planar_info=False,
)
V1 = EnvVersion(
    number=1, default_config=DuckConfig, default_frame_skip=control_frame_skip,
    default_reset_noise_scale=1e-3, options=ALL_OPTIONS,
    reports_electrical_power=True, reports_water=True, info_names="v1", planar_info=True,
)
# v2: v1 with the fin's plate law fitted to measured plates (DuckConfig.v2); all else v1's
V2 = dataclasses.replace(V1, number=2, default_config=DuckConfig.v2)
