"""``DuckSwim-v0``: an underwater vehicle propelled by two duck-webbed-foot paddles."""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces, utils
from gymnasium.envs.registration import load_env_creator

from duck_env.envs.episode import EpisodeCore, EpisodeViews
from duck_env.envs.guard import CallGuard
from duck_env.envs.options import (  # noqa: F401 (CONTROL_STEP: its import path before)
    CONTROL_STEP,
    RENDER_MODES,
    V0,
    V1,
    V2,
    EnvOptions,
    EnvVersion,
)
from duck_env.simulation.sim import DuckSim

DEFAULT_CAMERA_CONFIG = {
    "trackbodyid": 1,
    "distance": 0.9,
    "elevation": -12.0,
    "azimuth": 140.0,
    "lookat": np.array([0.0, 0.0, -0.08]),
}


def check_can_render(render_mode: str) -> None:
    """``RuntimeError`` naming the fix where ``human`` rendering would abort the process
    (GLFW asserts without a display, killing Python with no catchable error)."""
    if render_mode != "human" or not sys.platform.startswith("linux"):
        return
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise RuntimeError(
            "render_mode='human' needs a display (DISPLAY or WAYLAND_DISPLAY is unset). "
            "Headless: use render_mode='rgb_array' (MUJOCO_GL=egl) or run under Xvfb "
            "(xvfb-run python ...)")
    if os.environ.get("MUJOCO_GL", "glfw") != "glfw":
        raise RuntimeError(
            f"render_mode='human' opens a GLFW window, but MUJOCO_GL="
            f"{os.environ['MUJOCO_GL']!r}; unset it (or set MUJOCO_GL=glfw) for a window")


def check_action(action: np.ndarray) -> np.ndarray:
    """The action as float64 (2,) clipped to [-1, 1]; ``ValueError`` if NaN, inf or misshaped."""
    try:
        action = np.asarray(action, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"action must be 2 real numbers (allowed range [-1, 1]), got "
                         f"{action!r}") from None
    if action.shape != (2,):
        raise ValueError(f"action must have shape (2,), got {action.shape}")
    # two Python floats: cheaper than NumPy calls on a 2-vector, once per env step
    left, right = action.tolist()
    if not (math.isfinite(left) and math.isfinite(right)):
        raise ValueError(f"action must be finite (allowed range [-1, 1]), got {action}")
    return np.array([min(max(left, -1.0), 1.0), min(max(right, -1.0), 1.0)])


class DuckSwimEnv(EpisodeViews, gym.Env, utils.EzPickle):
    r"""
    ## Description
    A slender, neutrally buoyant underwater vehicle swims forward by swinging two
    paddles under its stern, after "Design of a New Propulsion Mechanism of Imitating
    Duck's Webbed-feet" (TELKOMNIKA 11(8), 2013). Each paddle is a servo-driven
    swaying shaft carrying two gear-coupled fins; water opens the fins on the power
    stroke (foot moving aft) up to a limit bar and folds them on the recovery stroke
    down to a buffer block. The agent applies the two shaft torques. Water acts through
    Morison drag and implicit added mass on the hull, shafts and fins, and buoyancy at
    a centre of buoyancy above the centre of mass (see ``duck_env.physics.hydro``).

    ## Action Space
    ``Box(-1, 1, (2,), float32)``: shaft torque of each servo as a fraction of
    ``config.mechanism.torque_limit`` (N·m). Finite out-of-range values are clipped;
    NaN or inf raises ``ValueError``.

    | Num | Action                          | Min | Max | Joint       | Unit              |
    |-----|---------------------------------|-----|-----|-------------|-------------------|
    | 0   | torque on the left shaft hinge  | -1  | 1   | shaft_left  | × torque_limit N·m|
    | 1   | torque on the right shaft hinge | -1  | 1   | shaft_right | × torque_limit N·m|

    Positive torque swings the foot aft (the power stroke).

    ## Observation Space
    ``Box(low, high, (18,), float64)`` (finite bounds: the divergence check caps every
    speed at 1000 m/s or rad/s), or (21,) with
    ``exclude_current_positions_from_observation=False`` (the hull's x, y, z first).

    | Num   | Observation                                        | Unit  |
    |-------|----------------------------------------------------|-------|
    | 0-3   | hull orientation quaternion (w, x, y, z), world    | -     |
    | 4-6   | hull linear velocity in the hull frame (fwd, left, up) | m/s |
    | 7-9   | hull angular velocity in the hull frame            | rad/s |
    | 10-11 | shaft angle φ, left and right (+ = foot aft)       | rad   |
    | 12-13 | shaft angular velocity, left and right             | rad/s |
    | 14-15 | fin opening angle θ, left and right (0 = folded flat, π/2 = open) | rad |
    | 16-17 | fin opening velocity, left and right               | rad/s |

    On the bollard rig (``config.hull_fixed=True``) the hull entries are the constant
    rest values. Observation and ``info`` describe the state the step reached: after the
    last substep the body poses are recomputed (``mj_kinematics``), which ``mj_step``
    alone leaves one substep behind.

    ## Rewards
    ``reward = forward_reward - ctrl_cost`` with ``forward_reward =
    forward_reward_weight * x_velocity`` (m/s of the hull along world x over the
    control step) and ``ctrl_cost = ctrl_cost_weight * sum(action²)``; both are in
    ``info`` as ``reward_forward`` and ``reward_ctrl`` (the latter ≤ 0). The env's
    ``task`` (:class:`duck_env.tasks.SwimForward`) computes them from the stepper's
    records, as the vector env's does.

    ## Starting State
    Hull at the origin, level and at rest; shafts vertical; fins folded at the buffer
    block. Uniform noise in ``[-reset_noise_scale, reset_noise_scale]`` is added to the
    shaft angles (rad) and to all joint velocities; the fins' noise is made
    non-negative so they start inside their stops.

    ## Episode End
    Truncation after ``episode_seconds`` of simulated time (the paper's 30 s),
    whatever ``frame_skip`` is. The registry's ``max_episode_steps`` (1500: 30 s of 20-ms
    steps; ``gym.spec(...)`` shows it) adds Gymnasium's ``TimeLimit``, which agrees with
    the defaults; for longer episodes pass both, e.g. ``episode_seconds=60,
    max_episode_steps=3000``. Termination only if the simulation diverges: then
    ``info["diverged"]`` is True and the last finite observation is returned.

    ## Info
    Every step: ``time`` (s), ``x_position``, ``y_position`` (m), ``x_velocity`` (m/s),
    ``reward_forward``, ``reward_ctrl``, ``diverged``, and per mechanism (left, right):
    ``shaft_angle`` (rad), ``fin_angle`` (rad), ``fin_force`` (N, hydrodynamic force on
    the fin pair along the hull's forward axis: thrust), ``stop_force`` (N·m, the
    limit-bar plus buffer-block constraint torque on the pair), ``power`` (W, shaft
    mechanical power, mean over the control step); and ``hull_drag`` (N, hydrodynamic
    drag on the hull along its axis, negative when resisting forward motion).

    ## Arguments
    ``gymnasium.make("duck_env/DuckSwim-v0", config=DuckConfig(...), frame_skip=4,
    episode_seconds=30.0, forward_reward_weight=1.0, ctrl_cost_weight=1e-3,
    reset_noise_scale=0.01, exclude_current_positions_from_observation=True,
    render_mode=None, width=480, height=480, camera_name=None, backend=None)``.
    ``backend`` picks what steps the physics: ``"c"`` (the compiled kernel of
    ``duck_env.physics.kernel``, built on first use), ``"numpy"`` (the pure-Python reference) or
    ``"auto"`` (C if it builds, else NumPy with a warning); default: the
    ``DUCK_ENV_BACKEND`` environment variable, else ``auto``. The two agree to rounding.

    ## Version History
    * v1: a buildable vehicle, :class:`DuckSwimV1Env` (``duck_env/DuckSwim-v1``).
    * v2: v1's vehicle with the fin's plate law fitted to measured plates,
      :class:`DuckSwimV2Env` (``duck_env/DuckSwim-v2``).
    * v0: initial release; kept unchanged bit for bit (``DuckConfig.v0()``).
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 50}
    version: EnvVersion = V0  # defaults, accepted options and info names of DuckSwim-v0

    def __init__(self, **options: Any):
        utils.EzPickle.__init__(self, **options)
        self.options = EnvOptions.of(self.version, **options)
        config = self.options.config
        if self.options.render_mode is not None:
            check_can_render(self.options.render_mode)  # before GLFW can abort the process
        self.sim = DuckSim(config, backend=self.options.backend)
        self._frame_skip = int(self.options.frame_skip)
        self.model, self.data = self.sim.model, self.sim.data
        self._rest_qpos = self.sim.rest_qpos()
        # Called with the DuckSim after every physics substep (e.g. to record impacts at
        # full time resolution); see scripts/reproduce_paper.py.
        self.substep_callbacks: list[Callable[[DuckSim], None]] = []
        self._core = EpisodeCore(self.options, self.version, self.sim.stepper, self.sim.index,
                                 self._rest_qpos, self.model.nv, self._advance, single=True)
        self.observation_space = self._core.observation_space
        self.observation_structure = self._core.observation_structure
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.metadata = {**self.metadata, "render_fps": int(np.round(1.0 / self.dt))}
        self.render_mode = self.options.render_mode
        self.width, self.height = self.options.width, self.options.height
        self.camera_name = self.options.camera_name
        self.mujoco_renderer = None
        self._guard = CallGuard(type(self).__name__)

    def _advance(self, ids: np.ndarray | None, actions: np.ndarray,
                 ) -> tuple[int, np.ndarray, bool]:
        self.data.ctrl[:] = actions[0]
        completed, power, diverged = self.sim.advance(self._frame_skip, self.substep_callbacks)
        return max(completed, 1), power[None], diverged

    # MujocoEnv conveniences ------------------------------------------------------
    def _get_obs(self) -> np.ndarray:
        """The observation of the state the last call reached, as MujocoEnv's."""
        return self._core.observe()

    @property
    def init_qpos(self) -> np.ndarray:
        """Generalized position at reset before the noise (the rest pose), a copy."""
        return self._rest_qpos.copy()

    @property
    def init_qvel(self) -> np.ndarray:
        """Generalized velocity at reset before the noise (at rest)."""
        return np.zeros(self.model.nv)

    def state_vector(self) -> np.ndarray:
        """``[qpos, qvel]`` of the state the last call reached, as MujocoEnv's."""
        out = self.sim.stepper.outputs
        return np.concatenate([out.qpos[0], out.qvel[0]])

    def set_state(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Put the vehicle in state (``qpos`` (nq,), ``qvel`` (nv,)) at the current time, as
        MujocoEnv's ``set_state`` does; the records (observations, info) follow. The
        water's forces are recomputed from the new state on the next substep. Raises
        ``ValueError`` for a misshaped or non-finite state, and in the ``onboard`` and
        ``sensed_truth`` observation modes, whose sensors' delay lines, filters and rate
        differences hold the history of the old state (a teleport has none to give them;
        ``reset`` starts them afresh)."""
        if self.options.sensed:
            raise ValueError(
                f"set_state needs observation_mode='ground_truth', not "
                f"{self.options.observation_mode!r}: the sensors' delay lines and AHRS hold "
                f"the old state's history; use reset()")
        model = self.model
        qpos, qvel = np.asarray(qpos, dtype=np.float64), np.asarray(qvel, dtype=np.float64)
        if qpos.shape != (model.nq,) or qvel.shape != (model.nv,):
            raise ValueError(f"set_state needs qpos ({model.nq},) and qvel ({model.nv},), got "
                             f"{qpos.shape} and {qvel.shape}")
        if not (np.isfinite(qpos).all() and np.isfinite(qvel).all()):
            raise ValueError("set_state needs a finite qpos and qvel")
        self.data.qpos[:], self.data.qvel[:] = qpos, qvel
        mujoco.mj_forward(model, self.data)
        stepper = self.sim.stepper
        stepper.outputs.status[0] = 0
        stepper.outputs.wake[0] = 0.0  # a teleported vehicle leaves its wake behind
        stepper.advance(np.array([0]), 0)  # record the state (no substep)
        stepper.mark_stale(0)
        self._core.keep(self._get_obs())

    # Gymnasium API ---------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        with self._guard("reset"):
            return self._reset(seed)

    def _reset(self, seed: int | None):
        super().reset(seed=seed)
        core = self._core
        draws = core.reset_one(0, self.np_random)
        observation = core.observe()
        core.keep(observation)
        if self.render_mode == "human":
            self.render()
        return observation, {**core.reset_info(), **draws}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        with self._guard("step"):
            return self._step(action)

    def _step(self, action: np.ndarray):
        step = self._core.step(check_action(action)[None])
        if self.render_mode == "human":
            self.render()
        return (step.observation, float(step.rewards[0]), bool(step.terminated[0]),
                bool(step.truncated[0]), step.info)

    # Rendering -------------------------------------------------------------------
    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode to make().")
            return None
        if self.mujoco_renderer is None:
            check_can_render(self.render_mode)
            from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

            self.mujoco_renderer = MujocoRenderer(
                self.model, self.data, DEFAULT_CAMERA_CONFIG, self.width, self.height,
                camera_name=self.camera_name,
            )
        try:
            self._show_task_markers()
            return self.mujoco_renderer.render(self.render_mode)
        except (mujoco.FatalError, AttributeError, ImportError, RuntimeError) as error:
            raise RuntimeError(
                f"render_mode={self.render_mode!r} failed ({error}). Off-screen rendering "
                f"needs an OpenGL backend: set MUJOCO_GL=egl (Debian: libegl1 libegl-mesa0 "
                f"libgl1-mesa-dri) or MUJOCO_GL=osmesa before MuJoCo is imported "
                f"(now: MUJOCO_GL={os.environ.get('MUJOCO_GL')!r})") from error

    def _show_task_markers(self) -> None:
        """Put the task's markers (e.g. its target) into the next frame."""
        markers = self.task.markers(self.sim.stepper.outputs, self.sim.index, 0)
        # Gymnasium's viewers draw their marker list every frame (add_marker appends,
        # and only the window viewer clears it): set the list to this frame's
        viewer = self.mujoco_renderer._get_viewer(self.render_mode)
        viewer._markers = [
            {"type": mujoco.mjtGeom.mjGEOM_SPHERE, "pos": np.asarray(m.position, float),
             "size": np.full(3, float(m.radius)), "rgba": np.asarray(m.rgba, np.float32)}
            for m in markers]

    def close(self) -> None:
        self._guard.closed = True
        if self.mujoco_renderer is not None:
            self.mujoco_renderer.close()
            self.mujoco_renderer = None



class DuckSwimV1Env(DuckSwimEnv):
    r"""``DuckSwim-v1``: the same task on a vehicle that could be built.

    Everything of :class:`DuckSwimEnv` holds, with these defaults and ``info`` names:

    * ``config=DuckConfig()``: a Savöx SW-1212SG servo (2.45 N·m stall, 11.6 rad/s no-load
      at 7.4 V) whose output torque is clamped to its torque-speed envelope, behind a drive
      whose soft travel limit brakes the shaft before its end stops (near a stop the
      applied command can differ from the action: ``info["servo_command"]``); fins modelled
      as hinged plates (circulation at the quarter chord, stall, the pair's shared added
      mass), which trail and fold on the recovery stroke; stiff stops on the fins and the
      shafts; a 1.25-ms physics step (``duck_env.vehicle.config``).
    * ``frame_skip`` so the control step stays 20 ms (16 substeps of 1.25 ms).
    * ``reset_noise_scale=1e-3``: initial speeds of at most 1 mm/s (a few percent of the
      paper's drive's mean speed) and shaft angles within 0.06°.
    * ``energy_cost_weight`` (default 0): the reward also subtracts ``energy_cost_weight ×
      Σ max(P, 0)`` with P each servo's mean electrical power (W) over the step,
      ``info["electrical_power"]`` = ω0·mean(u·τ) (``duck_env.physics.servo``: mechanical power plus
      copper loss; a stalled servo draws τ_s·ω0), reported as ``info["reward_energy"]``
      (≤ 0): for gaits that trade speed for cost of transport.
    * ``task`` (default ``None``: :class:`duck_env.tasks.SwimForward` of the three weights):
      any :class:`duck_env.tasks.Task`, which then sets the reward, its ``info`` terms,
      extra observation entries and termination (``docs/extending.md``).
    * ``randomize`` (default ``None``: off): domain randomization, a new water density,
      current, drag and added-mass coefficients, servo supply voltage and fin mass every
      episode
      from the env's seeded RNG (``True``: the default ranges of
      :class:`duck_env.vehicle.randomization.Randomization`, or a ``Randomization`` or a dict of
      its fields); every v1 reset ``info`` reports the episode's ``water_current`` (m/s,
      world), ``water_density`` (kg/m³), ``drag_scale``, ``added_mass_scale``,
      ``supply_voltage`` and ``fin_mass_scale``. ``config.current`` sets a steady current
      for every episode.
    * ``config`` may also be a nested dict of :class:`~duck_env.vehicle.config.DuckConfig` fields
      (``{"mechanism": {"torque_limit": 2.0}}``, as a YAML file gives).
    * ``info`` per mechanism (left, right): ``shaft_angle`` (rad), ``shaft_speed`` (rad/s),
      ``shaft_torque`` (N·m, the servo's output torque after the last substep),
      ``servo_command`` (the command the drive applied in the last substep, in [-1, 1]),
      ``fin_angle`` (rad), ``fin_thrust`` (N, v0's ``fin_force``), ``stop_torque`` (N·m,
      v0's ``stop_force``, with ``stop_torque_bar`` and ``stop_torque_buffer``),
      ``shaft_stop_torque`` (N·m, the shaft's end stop), ``power`` (W, mechanical, mean over
      the step), ``electrical_power`` (W, drawn from the supply, mean over the step); and
      ``hull_drag`` (N), ``reward_energy``.

    ## Version History
    * v1: a buildable vehicle. The fins fold on the recovery stroke (v0's isolated Morison
      strips let the added mass's Munk couple swing a trailing fin open); the servo is a
      real one's clamped torque-speed line instead of an ideal torque source (v0's PPO gait
      needed speeds and power the servo whose stall torque it borrowed does not have); the
      stops hold at a finer physics step, and the drive brakes before the shaft's end stops
      instead of knocking into them; the shaft range clears the hull; reset noise fits
      a vehicle that swims at cm/s; info names say what they hold, and report the servo's
      torque, speed and electrical power. See ``docs/physics.md``.
    * v0: initial release (still registered, unchanged: :class:`DuckSwimEnv`).
    """

    version = V1


class DuckSwimV2Env(DuckSwimV1Env):
    r"""``DuckSwim-v2``: ``DuckSwim-v1`` with a fin plate law fitted to measured plates.

    Everything of :class:`DuckSwimV1Env` holds (options, observation, action, reward,
    ``info``), except the default vehicle, ``config=DuckConfig.v2()``: the fin's attached
    lift slope is 2.63/rad (v1: the lifting-line 3.49/rad), and from a stall angle of 16°
    on Viterna & Corrigan's post-stall normal force C_D90(sin α + K cot α) replaces v1's
    broadside cap (``duck_env.vehicle.config.AR2_FITTED_PLATE_LAW``). Both are fitted to
    Pelletier & Mueller's aspect-ratio-2 flat plate at Re 1.4e5 (J. Aircraft 37:825, 2000):
    the env fin's normal force is within 5.6 % of it at 10-25°, where v1's is 25-61 %
    above it, and within -8.7 to +0.8 % of Lindenburg's deep-stall model at 25-90°, where
    v1's cap is up to 50 % above (``duck-tank``, ``docs/validation.md``).

    ## Version History
    * v2: the fitted plate law. The paper's drive swims 7 % further (6.16 m in 30 s at
      t0 = 1 s, against v1's 5.75 m); the fins' fold timing is unchanged; v1's committed
      gaits do not carry over (``docs/fitted_law.md``).
    * v1: a buildable vehicle (:class:`DuckSwimV1Env`, still registered, unchanged).
    * v0: initial release (:class:`DuckSwimEnv`).
    """

    version = V2


def episode_steps(env_id: str, kwargs: dict[str, Any]) -> int:
    """Control steps of an episode of ``gymnasium.make(env_id, **kwargs)``: its
    ``episode_seconds`` over its control step (``frame_skip`` × ``config.timestep``, with
    the defaults of the env's version), rounded up."""
    spec = gym.spec(env_id)
    version = load_env_creator(spec.entry_point).version
    merged = {**spec.kwargs, **kwargs}
    options = EnvOptions.of(version, **{k: v for k, v in merged.items() if k in version.options})
    return max(1, int(np.ceil(options.episode_seconds / options.dt - 1e-9)))
