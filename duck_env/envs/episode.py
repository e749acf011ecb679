"""The control loop of the DuckSwim envs, written once for a batch of vehicles.

:class:`EpisodeCore` resets a vehicle (start-state draws, the episode's water, the task's
draws) and steps all of them (advance, observe, divergence, velocity, power, the task's
rewards, terminations and ``info``). The single env is its batch of one and the native
vector env its batch of N: both are thin Gymnasium faces over it (``duck_swim.py`` and
``duck_swim_vector.py``), so the two cannot drift apart, and the vector env reproduces N
single envs bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np
from gymnasium import spaces

from duck_env.envs.observation import UNITS, observation_space, observation_structure
from duck_env.envs.options import EnvOptions, EnvVersion
from duck_env.envs.readout import Readout
from duck_env.physics.servo import electrical_power
from duck_env.sensing.onboard import OnboardSensors
from duck_env.sensing.truth import SensedTruth
from duck_env.simulation.stepping import Stepper
from duck_env.tasks import StepResult, Task, with_task_entries
from duck_env.vehicle.config import DuckConfig, MechanismConfig
from duck_env.vehicle.model import ModelIndex, enable_sensors
from duck_env.vehicle.randomization import Randomization, episode_water, water_info

# advance(ids or None for all, actions (N, 2)): one control step of the simulations;
# returns (substeps each completed, at least 1: an int or (N, 1); mean shaft power (N, 2)
# (W) over them; whether any diverged), which a single sim has as Python scalars
Advance = Callable[[np.ndarray | None, np.ndarray], tuple[Any, np.ndarray, bool]]


def noisy_start(
    config: DuckConfig, index: ModelIndex, rest_qpos: np.ndarray, nv: int, scale: float,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """Initial (qpos, qvel): uniform noise of ``scale`` on the shaft angles and on all joint
    velocities; the fins' noise is signed to keep them inside their stops. The draws'
    order is part of the seeding contract shared by the single and vector envs."""
    qpos = rest_qpos.copy()
    qpos[index.shaft_qpos] += rng.uniform(-scale, scale, 2)
    fin_noise = np.abs(rng.uniform(-scale, scale, 2))
    if config.fin_mode == "locked_open":
        fin_noise = -fin_noise  # resting on the limit bar: open no further
    qpos[index.fin_a_qpos] += fin_noise
    qpos[index.fin_b_qpos] += fin_noise
    return qpos, rng.uniform(-scale, scale, nv)


class Transition(NamedTuple):
    """One control step of the batch: ``observation`` ((N, D); a single env's (D,)),
    ``rewards``, ``terminated`` and ``truncated`` (N,), and ``info`` as
    :meth:`Readout.info` gives it for the core's rows."""

    observation: np.ndarray
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    info: dict[str, Any]


class EpisodeCore:
    """Episodes of ``num_envs`` vehicles recorded by one ``stepper``.

    Args:
        options: the env's checked options; ``version``: its version record.
        stepper: what steps the vehicles (its ``outputs`` are the one source of state).
        index, rest_qpos, nv: the model's index, rest pose and velocity size.
        advance: one control step of the simulations (the env's: it may run callbacks).
        num_envs: the batch size; ``single``: read observations and ``info`` as one
            vehicle's (a (D,) observation, Python scalars in ``info``).
        mechanisms: each vehicle's mechanism, when the vehicles have servos of their own
            (the electrical power reads their no-load speed); default: the config's.
    """

    def __init__(self, options: EnvOptions, version: EnvVersion, stepper: Stepper,
                 index: ModelIndex, rest_qpos: np.ndarray, nv: int, advance: Advance,
                 num_envs: int = 1, single: bool = False,
                 mechanisms: Sequence[MechanismConfig] | None = None):
        self.options, self.version = options, version
        self.config, self.dt = options.config, options.dt
        self._mechanisms = self.config.mechanism if mechanisms is None else tuple(mechanisms)
        self.episode_seconds = float(options.episode_seconds)
        self.stepper, self.outputs, self.index = stepper, stepper.outputs, index
        self.rest_qpos, self.nv, self.num_envs = rest_qpos, nv, int(num_envs)
        self._advance = advance
        self.rows: int | slice = 0 if single else slice(None)
        self.readout = Readout(self.outputs, index, version.info_names, version.planar_info,
                               options.include_position)
        self.randomization = options.make_randomization()
        self.task: Task = options.make_task()
        self.task.bind(self.num_envs)
        self.onboard: OnboardSensors | None = None
        self.sensed_truth: SensedTruth | None = None
        self._privileged: slice | None = None
        if options.onboard:
            for model, _, _ in stepper.vehicles:
                enable_sensors(model)
            self.onboard = OnboardSensors(
                options.make_sensors(), options.make_latency(), stepper.model, index,
                self.outputs, stepper.parameters, self.config, self.task, self.num_envs,
                self.dt, compiled=stepper.backend == "c",
                history=options.observation_history,
                noise_factors=options.sensor_noise_span())
            self.observation_space = self.onboard.observation_space
            self.observation_structure = self.onboard.structure()
            self.observation_units = self.onboard.units()
            if options.privileged_observation:  # the ground truth, for a critic
                self._add_privileged(observation_space(False, self.episode_seconds))
        else:
            self.observation_space = with_task_entries(
                observation_space(options.include_position, self.episode_seconds), self.task)
            self.observation_structure = observation_structure(options.include_position)
            self.observation_units = {name: UNITS[name] for name in self.observation_structure}
            if options.sensed:  # sensed_truth
                self.sensed_truth = SensedTruth(
                    options.make_sensors(), options.make_latency(),
                    self.observation_structure, self.task, self.num_envs, self.dt,
                    noise_factors=options.sensor_noise_span())
        self._high = self.observation_space.high
        self.last_observation = np.zeros(
            self.observation_space.shape if single else
            (self.num_envs,) + self.observation_space.shape)
        self._reading = self.readout.read(self.rows)
        self._none_diverged = np.zeros(self.num_envs, dtype=bool)
        # truncated once the clock reaches episode_seconds to half a physics step (so
        # rounding of the accumulated clock cannot add a step)
        self._truncation_time = self.episode_seconds - 0.5 * self.config.timestep

    def set_task_weights(self, **weights: float) -> None:
        """Change the task's reward weights (its ``*_weight`` fields, e.g.
        ``energy_cost_weight``) from the next step on, keeping its state: a reward
        curriculum. ``ValueError`` naming a weight the task does not have or refuses."""
        self.task = self.task.with_weights(**weights)

    def _add_privileged(self, truth: spaces.Box) -> None:
        """Put the ground-truth observation ``truth`` into the onboard one, before the
        task's entries (which stay last, where the tooling finds them)."""
        space, tail = self.observation_space, self.task.observation_size
        start = space.shape[0] - tail
        self._privileged = slice(start, start + truth.shape[0])
        self.observation_structure = {**self.observation_structure,
                                      "privileged": self._privileged}
        self.observation_units = {**self.observation_units, "privileged": (
            "the ground-truth observation (hull_quat … fin_velocity, their units), for a "
            "critic only")}
        self.observation_space = spaces.Box(
            np.concatenate([space.low[:start], truth.low, space.low[start:]]),
            np.concatenate([space.high[:start], truth.high, space.high[start:]]),
            dtype=np.float64)

    def keep(self, observation: np.ndarray) -> None:
        """Keep a copy of the observation returned last (what a vehicle that diverged
        outside the bounds returns again); a copy, so a caller editing the array it got
        cannot change it."""
        self.last_observation = np.array(observation)

    def reset_one(self, i: int, rng: np.random.Generator) -> dict[str, Any]:
        """Reset vehicle ``i`` from ``rng``: its start state, then its episode's water,
        then the task's draws (the seeding contract's order); the reset ``info`` they add."""
        qpos, qvel = noisy_start(self.config, self.index, self.rest_qpos, self.nv,
                                 self.options.reset_noise_scale, rng)
        self.stepper.reset(i, qpos, qvel)
        water = episode_water(self.config, self.randomization, self.task, i, rng)
        self.stepper.parameters[i] = water.row()
        task_info = self.task.reset(i, rng)
        if self.onboard is not None:  # after the task's draws: its entries read them
            task_info = {**task_info, **self.onboard.reset(i, rng)}
        elif self.sensed_truth is not None:
            truth = np.array(self.readout.read(i).observation)
            task_info = {**task_info, **self.sensed_truth.reset(
                i, rng, truth, self.outputs.xpos[i, self.index.hull_body],
                float(self.outputs.time[i]))}
        if self.version.reports_water:
            return {**water_info(water, self.config.rho), **task_info}
        return task_info

    def observe(self) -> np.ndarray:
        """The observation of the state the last call reached (the records), then the
        task's entries; keeps the reading for :meth:`reset_info` and :meth:`step`."""
        self._reading = self.readout.read(self.rows)
        if self.onboard is not None:
            observation = self.onboard.observation()
            if self._privileged is not None:
                start = self._privileged.start
                truth = self._reading.observation
                truth = truth[None] if truth.ndim == 1 else truth
                observation = np.concatenate([observation[:, :start], truth,
                                              observation[:, start:]], axis=-1)
            return observation[self.rows]
        if self.sensed_truth is not None:
            return self.sensed_truth.observation()[self.rows]
        observation = self._reading.observation
        if self.task.observation_size:
            extra = self.task.observation(self.outputs, self.index)
            observation = np.concatenate([observation, extra[self.rows]], axis=-1)
        return observation

    def reset_info(self) -> dict[str, Any]:
        """The ``info`` of a step that moved nothing and drew no power, read off the
        records as the last :meth:`observe` read them (what a reset reports)."""
        n = self.num_envs
        electrical = np.zeros((n, 2)) if self.version.reports_electrical_power else None
        zeros = np.zeros(n)
        step = StepResult(zeros, np.zeros((n, 2)), electrical, self.outputs, self.index,
                          np.zeros(n), self.dt)
        _, terms = self.task.rewards(step)
        return self.readout.info(self._reading, x_velocity=zeros, power=np.zeros((n, 2)),
                                 terms={**terms, **self.task.info(step)},
                                 electrical=electrical)

    def step(self, actions: np.ndarray, resetting: np.ndarray | None = None) -> Transition:
        """Advance every vehicle one control step with ``actions`` (N, 2) (checked,
        clipped), except those of the bool mask ``resetting`` (reset in this call: they
        stay put, pay nothing and neither terminate nor truncate)."""
        out, hull = self.outputs, self.index.hull_body
        running = None if resetting is None else np.flatnonzero(~resetting)
        xy_before = out.xpos[:, hull, :2].copy()
        applied = actions
        sensing = self.onboard if self.onboard is not None else self.sensed_truth
        if sensing is not None:  # the servos get each command its delay later
            applied = sensing.delayed_commands(running, actions)
        completed, power, any_diverged = self._advance(running, applied)
        electrical = None
        if self.version.reports_electrical_power:
            electrical = electrical_power(out.command_torque_sum / completed, power,
                                          self._mechanisms)
        if self.onboard is not None:
            self.onboard.record(running, electrical)
        elif self.sensed_truth is not None:
            self.sensed_truth.record(running, self.readout.read().observation,
                                     out.xpos[:, hull], out.time)
        observation = self.observe()
        velocity = (out.xpos[:, hull, :2] - xy_before) / self.dt
        diverged = self._none_diverged
        if any_diverged:
            diverged = out.status.astype(bool)
            # a diverged vehicle is frozen in the state its failing substep started from;
            # one already outside the observation bounds (set by hand) keeps its last one
            inside = (np.abs(observation) <= self._high).all(axis=-1)
            broken = diverged[self.rows] & ~inside
            observation = np.where(np.expand_dims(broken, -1), self.last_observation,
                                   observation)
            velocity[diverged] = 0.0
        if resetting is not None:  # reset in this call: they did not move or draw power
            velocity[resetting] = 0.0
            if electrical is not None:
                electrical[resetting] = 0.0
        x_velocity, y_velocity = velocity[:, 0], velocity[:, 1]
        step = StepResult(x_velocity, actions, electrical, out, self.index, y_velocity,
                          self.dt)
        rewards, terms = self.task.rewards(step)
        if resetting is not None:  # Gymnasium's next-step autoreset: the reset step pays 0
            rewards = np.where(resetting, 0.0, rewards)
            terms = {name: np.where(resetting, 0.0, value) for name, value in terms.items()}
        terms = {**terms, **self.task.info(step)}
        # (a copy: a task may return its own state, which a same-step reset would change)
        terminated = np.array(self.task.terminated(step), dtype=bool)
        if any_diverged:
            terminated |= diverged
        truncated = out.time >= self._truncation_time
        if resetting is not None:
            terminated = terminated & ~resetting
            truncated &= ~resetting
        if np.count_nonzero(terminated):  # (count_nonzero: a reduction's wrapper costs µs)
            truncated &= ~terminated
        info = self.readout.info(self._reading, x_velocity=x_velocity, power=power,
                                 terms=terms, electrical=electrical, y_velocity=y_velocity)
        self.keep(observation)
        return Transition(observation, rewards, terminated, truncated, info)


class EpisodeViews:
    """What the single and the vector env show of their :class:`EpisodeCore` (``_core``)
    and their checked ``options``, written once for both."""

    _core: EpisodeCore
    options: EnvOptions

    @property
    def observation_units(self) -> dict[str, str]:
        """What each entry of ``observation_structure`` is, with its unit (the task's
        entries, which follow them, are ``task.observation_entries``)."""
        return self._core.observation_units

    @property
    def config(self) -> DuckConfig:
        """The vehicle (of a vector env with ``configs=``: the first sub-env's;
        ``get_attr("config")`` gives each one's)."""
        return self.options.config

    @property
    def frame_skip(self) -> int:
        """Physics substeps per control step."""
        return int(self.options.frame_skip)

    @property
    def dt(self) -> float:
        """Control step (s): ``frame_skip`` × ``config.timestep`` (the model's step)."""
        return self._core.dt

    @property
    def episode_seconds(self) -> float:
        """Simulated time (s) after which an episode is truncated."""
        return self._core.episode_seconds

    @property
    def reset_noise_scale(self) -> float:
        """Start noise on the shaft angles (rad) and joint velocities (m/s or rad/s)."""
        return self.options.reset_noise_scale

    @property
    def task(self) -> Task:
        """The env's own task (its state serves this env's vehicles)."""
        return self._core.task

    @property
    def randomization(self) -> Randomization | None:
        """The episodes' domain randomization, or ``None``."""
        return self._core.randomization

    def set_task_weights(self, **weights: float) -> None:
        """Change the task's reward weights (its ``*_weight`` fields, e.g.
        ``energy_cost_weight``) from the next step on, keeping its state: a reward
        curriculum. ``ValueError`` naming a weight the task does not have or refuses."""
        self._core.set_task_weights(**weights)
