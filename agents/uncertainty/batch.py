"""The headline numbers of many sampled vehicles at once, on one native vector env.

Each sample is one sub-env of a :class:`~duck_env.envs.duck_swim_vector.DuckSwimV1VectorEnv`
built with ``configs=`` (a MuJoCo model and tables per vehicle, so the stops' softness
and the servo's constants vary too), and each run of the study is one batched episode:
the paper's drive at each t0 (no reset noise, the servo's own constants in the drive's
back-EMF compensation) and each committed gait (one episode, reset seed 0, v1's reset
noise), as :func:`agents.uncertainty.study.headline_numbers` runs them on single envs.
Sub-env i is the single env of its vehicle bit for bit, so the drives' distances are the
single-env study's to the last digit: the gaits are asked one row at a time
(:class:`RowPolicy`), and the drives run one substep per step with each command held for
a control step, so their fins are read at every substep as the single env's recorder
reads them (``tests/test_uncertainty.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from duck_env.envs.duck_swim_vector import DuckSwimV1VectorEnv, DuckSwimV2VectorEnv
from duck_env.vehicle.config import DuckConfig

Progress = Callable[[int], Any]  # called with the control steps just run


def batch_headline_numbers(configs: Sequence[DuckConfig], gaits: Sequence[tuple[str, Any]],
                           periods: Sequence[float], *, num_threads: int | None = None,
                           progress: Progress | None = None,
                           version: int = 1) -> list[dict[str, float]]:
    """Per vehicle of ``configs``, the headline numbers (the keys of
    :func:`agents.uncertainty.study.headline_numbers`): ``drive <t0> s distance`` (m) and
    ``drive <t0> s folded`` for each of ``periods``; ``<label> distance`` (m) and
    ``<label> CoT`` (J/m, electrical) for each (label, folder) of ``gaits``.
    ``version``: the env version (1 or 2) whose vector env runs them (the gaits' own).
    ``RuntimeError`` naming the vehicles whose run diverged."""
    from agents.paper.experiment import PAPER_AMPLITUDE_DEG, recovery_folded_fraction
    from agents.policies.loading import load_policy
    from agents.policies.sinusoidal import SinusoidalPolicy

    configs = list(configs)
    out: list[dict[str, float]] = [{} for _ in configs]
    # the gaits' env (v1's control step and reset noise); the drives run on a copy stepped
    # one substep at a time, holding each command for a control step, so the fins are
    # read at every substep as the single env's recorder reads them (the same physics:
    # a call of k substeps is k calls of one)
    kind = {1: DuckSwimV1VectorEnv, 2: DuckSwimV2VectorEnv}[version]
    env = kind(len(configs), configs=configs, num_threads=num_threads)
    drives = kind(len(configs), configs=configs, reset_noise_scale=0.0, frame_skip=1,
                  num_threads=num_threads)
    try:
        hold = round(env.dt / drives.dt)
        for period in periods:
            policy = SinusoidalPolicy(env, amplitude_deg=PAPER_AMPLITUDE_DEG, period_s=period)
            run = _episode(drives, policy, f"the paper's drive at t0 = {period:g} s", progress,
                           hold=hold)
            for i, config in enumerate(configs):
                out[i][f"drive {period:g} s distance"] = float(run["distance"][i])
                out[i][f"drive {period:g} s folded"] = recovery_folded_fraction(
                    run["time"][:, i], run["fin_angle"][:, i], period, config)
        for label, folder in gaits:
            run = _episode(env, RowPolicy(load_policy(folder, env), env.num_envs), label,
                           progress)
            for i in range(len(configs)):
                out[i][f"{label} distance"] = float(run["distance"][i])
                out[i][f"{label} CoT"] = float(run["cost_of_transport"][i])
    finally:
        env.close()
        drives.close()
    return out


class RowPolicy:
    """A policy asked one observation at a time, each row with its own state: a batched
    network forward can round differently from a single one, and a feedback gait carries
    the difference into its trajectory; row by row, sub-env i acts as the single env of
    its vehicle does."""

    def __init__(self, policy: Any, rows: int):
        self.policy, self.rows = policy, rows

    def predict(self, observation: np.ndarray, state: Any = None,
                episode_start: np.ndarray | None = None, deterministic: bool = True
                ) -> tuple[np.ndarray, list]:
        states = [None] * self.rows if state is None else state
        starts = np.ones(self.rows, bool) if episode_start is None else episode_start
        actions, new_states = [], []
        for i in range(self.rows):
            action, row_state = self.policy.predict(
                observation[i], state=states[i], episode_start=np.array([starts[i]]),
                deterministic=deterministic)
            actions.append(np.ravel(action))
            new_states.append(row_state)
        return np.stack(actions), new_states


def _episode(env: DuckSwimV1VectorEnv, policy: Any, what: str, progress: Progress | None,
             hold: int = 1) -> dict[str, np.ndarray]:
    """One episode of every sub-env from reset seed 0 (each), the policy deterministic and
    asked every ``hold`` steps (its command held in between): each vehicle's distance (m),
    electrical cost of transport (J/m, as :func:`agents.evaluation.rollouts.rollout` sums
    it) and its fin angles and clock at every step."""
    from agents.evaluation.rollouts import cost_of_transport

    n = env.num_envs
    observation, info = env.reset(seed=[0] * n)
    start_x = np.array(info["x_position"], dtype=np.float64)
    state, start = None, np.ones(n, dtype=bool)
    drawn = np.zeros(n)
    times, fins = [], []
    done = diverged = np.zeros(n, dtype=bool)
    step = 0
    while not done.all():
        if diverged.any():  # (a diverged sub-env terminates at once)
            raise RuntimeError(f"{what} diverged on the vehicles "
                               f"{np.flatnonzero(diverged).tolist()}")
        if done.any():  # (every episode has one length: they end on one step)
            raise RuntimeError(f"{what}: the sub-envs' episodes ended on different steps")
        if step % hold == 0:
            action, state = policy.predict(observation, state=state, episode_start=start,
                                           deterministic=True)
            start = np.zeros(n, dtype=bool)
            if progress is not None:
                progress(1)
        observation, _, terminated, truncated, info = env.step(action)
        step += 1
        drawn += np.maximum(info["electrical_power"], 0.0).sum(axis=1) * env.dt
        times.append(np.array(info["time"], dtype=np.float64))
        fins.append(np.array(info["fin_angle"], dtype=np.float64))
        diverged = diverged | np.asarray(info["diverged"], dtype=bool)
        done = np.asarray(terminated, dtype=bool) | np.asarray(truncated, dtype=bool)
    if diverged.any():
        raise RuntimeError(f"{what} diverged on the vehicles {np.flatnonzero(diverged).tolist()}")
    distance = np.array(info["x_position"], dtype=np.float64) - start_x
    return {"distance": distance,
            "cost_of_transport": np.array([cost_of_transport(e, d)
                                           for e, d in zip(drawn, distance, strict=True)]),
            "time": np.stack(times), "fin_angle": np.stack(fins)}
