"""Is an open-loop stroke resolved? A wrapper that runs it again at half the physics step.

The harshest strokes the servo can make (bang-bang switching, full-command sines at
5 Hz) move a 30-s distance by 4.6-18 % per halving of the physics step, the committed
PPO gaits and the paper's drive by about 1 % or less (``docs/physics.md``), so an optimizer can be
rewarded for an integration error. :class:`ResolutionCheck` runs beside the wrapped env a
shadow simulation of the same vehicle at half the physics step: it starts each episode
from the env's reset state and water and gets every command the env's servos get,
through twice as many substeps. ``info`` gains, every step:

* ``half_step_distance``: the shadow hull's forward (x) displacement since the reset (m);
* ``resolution_change``: the change of the episode's distance so far when the step is
  halved, (half − full)/|full| (as ``scripts/stroke_convergence.py`` reports it; a
  distance under :data:`FLOOR` m counts as the floor);
* ``under_resolved``: ``|resolution_change| > bound`` (default 2 %), once the hull has
  moved :data:`MIN_DISTANCE`; or the shadow has diverged;
* ``half_step_diverged``: the shadow diverged (it then stands still; the env runs on).

For an open-loop stroke (commands that do not depend on the state: the paper's drive,
bang-bang, a Fourier stroke an optimizer searches) the figure is exactly the distance's
change per halving (``tests/test_resolution.py``). A feedback policy's commands answer
the env's states, and replayed open-loop into the shadow they drift out of phase with
it: the figure is then no integration error (the committed default gait reads −53 %
where re-running it in closed loop at half the step moves it +1.1 %). So give such a
policy as ``policy`` (anything with SB3's ``predict``): the shadow is then a whole env
of the same id and options at half the step, reset with the same arguments, and the
policy drives it in its own closed loop, on the shadow's own observations; the figure
is the episode's change per halving as ``scripts/convergence_study.py --model``
measures it. The policy must keep no state of its own besides the ``state`` its
``predict`` returns (SB3's do not): the shadow calls it too, deterministically. It costs
about two steps per step (and one more ``predict``). Single env.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np

from duck_env.simulation.sim import DuckSim

FLOOR = 1e-3  # m: a distance this small counts as this much in the relative change
MIN_DISTANCE = 0.1  # m: under_resolved is only raised past this distance
DEFAULT_BOUND = 0.02  # relative change of the distance per halving of the physics step


class ResolutionCheck(gym.Wrapper):
    """``env`` (a DuckSwim-v1 single env) with a half-step shadow of its physics whose
    distance ``info`` reports (module docstring); ``bound`` sets ``under_resolved``;
    ``policy`` (SB3 ``predict``): drive a whole half-step env with it in closed loop
    instead of replaying the env's commands (for feedback policies). ``ValueError`` for
    an env without the v1 physics, one not made by ``gymnasium.make`` when a policy is
    given, or a bound that is not > 0."""

    def __init__(self, env: gym.Env, bound: float = DEFAULT_BOUND, policy: Any = None):
        super().__init__(env)
        base = env.unwrapped
        if not hasattr(base, "sim") or not hasattr(base, "_frame_skip"):
            raise ValueError("ResolutionCheck wraps a DuckSwim single env (duck_env.make)")
        if isinstance(bound, bool) or not (isinstance(bound, (int, float)) and bound > 0):
            raise ValueError(f"bound must be a number > 0, got {bound!r}")
        if policy is not None and not callable(getattr(policy, "predict", None)):
            raise ValueError(f"policy must have SB3's predict(), got {policy!r}")
        self.bound = float(bound)
        config = base.sim.config
        half = dataclasses.replace(config, timestep=config.timestep / 2)
        self.policy = policy
        self._closed_loop: gym.Env | None = None
        self._shadow: DuckSim | None = None
        if policy is None:
            self._shadow = DuckSim(half, backend=base.sim.backend)
        else:
            spec = env.spec
            if spec is None:
                raise ValueError("ResolutionCheck(policy=...) needs an env made by "
                                 "gymnasium.make (duck_env.make): its spec builds the shadow")
            # the same id, options and wrappers (spec.additional_wrappers), at half the
            # physics step and the same control step; never rendered
            kwargs = {key: value for key, value in spec.kwargs.items() if key != "render_mode"}
            kwargs.update(config=half, backend=base.sim.backend,
                          frame_skip=2 * base._frame_skip)
            self._closed_loop = gym.make(dataclasses.replace(spec, kwargs=kwargs))
            if self._closed_loop.unwrapped.dt != base.dt:
                raise ValueError(f"the closed-loop shadow's control step "
                                 f"{self._closed_loop.unwrapped.dt} s is not the env's "
                                 f"{base.dt} s")
        self._substeps = 2 * base._frame_skip
        self._hull = base.sim.index.hull_body
        self._start_x = 0.0
        self._loop_diverged = False

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        observation, info = self.env.reset(**kwargs)
        stepper = self.env.unwrapped.sim.stepper
        if self._closed_loop is not None:  # the same reset draws, at half the step
            self._loop_observation, _ = self._closed_loop.reset(**kwargs)
            self._loop_state, self._loop_done, self._loop_diverged = None, False, False
            self._loop_start = np.ones(1, dtype=bool)
            start = self._closed_loop.unwrapped.sim.stepper.outputs
            if not (np.array_equal(start.qpos[0], stepper.outputs.qpos[0])
                    and np.array_equal(start.qvel[0], stepper.outputs.qvel[0])):
                raise RuntimeError("the closed-loop shadow did not start from the env's "
                                   "reset state (reset arguments it cannot repeat?)")
        else:
            shadow = self._shadow.stepper
            shadow.reset(0, stepper.outputs.qpos[0].copy(), stepper.outputs.qvel[0].copy())
            shadow.parameters[0] = stepper.parameters[0]
        self._start_x = float(stepper.outputs.xpos[0, self._hull, 0])
        return observation, info

    def step(self, action: np.ndarray) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        observation, reward, terminated, truncated, info = self.env.step(action)
        stepper = self.env.unwrapped.sim.stepper
        if self._closed_loop is not None:
            shadow = self._closed_loop.unwrapped.sim.stepper
            self._loop_step()
        else:
            shadow = self._shadow.stepper
            shadow.parameters[0] = stepper.parameters[0]
            shadow.advance(np.array([0]), self._substeps, ctrl=self._applied(action))
        full = float(stepper.outputs.xpos[0, self._hull, 0]) - self._start_x
        half = float(shadow.outputs.xpos[0, self._hull, 0]) - self._start_x
        change = (half - full) / max(abs(full), FLOOR)
        shadow_diverged = (self._loop_diverged if self._closed_loop is not None
                           else bool(shadow.outputs.status[0]))
        info = {**info, "half_step_distance": half, "resolution_change": change,
                "half_step_diverged": shadow_diverged,
                "under_resolved": shadow_diverged or bool(
                    abs(full) >= MIN_DISTANCE and abs(change) > self.bound)}
        return observation, reward, terminated, truncated, info

    def _loop_step(self) -> None:
        """One step of the closed-loop shadow: the policy on its own observation (held
        still once its episode has ended)."""
        if self._loop_done:
            return
        action, self._loop_state = self.policy.predict(
            self._loop_observation, state=self._loop_state, episode_start=self._loop_start,
            deterministic=True)
        self._loop_start = np.zeros(1, dtype=bool)
        self._loop_observation, _, terminated, truncated, info = self._closed_loop.step(action)
        self._loop_done = bool(terminated or truncated)
        self._loop_diverged = self._loop_diverged or bool(info.get("diverged", False))

    def close(self) -> None:
        if self._closed_loop is not None:
            self._closed_loop.close()
        super().close()

    def _applied(self, action: np.ndarray) -> np.ndarray:
        """The command the env's servos got this step: the action, or with an action delay
        the delayed one the env's sensing applied."""
        core = self.env.unwrapped._core
        sensing = core.onboard if core.onboard is not None else core.sensed_truth
        applied = np.asarray(action, dtype=np.float64).reshape(1, -1)
        if sensing is not None:  # its delay line's newest read is what the servos got
            applied = np.array(sensing.commands.line.read()[:1], dtype=np.float64)
        return applied
