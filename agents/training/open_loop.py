"""The best open-loop stroke CMA-ES finds: a Fourier series per foot, no feedback.

It answers "how far can the vehicle swim without feedback", the reference a learned gait
is measured against. Each candidate (:class:`agents.policies.stroke.FourierStroke`: the
period and 1 + 2H coefficients per foot) swims a full 30-s episode of the registered env,
the whole population side by side in one native vector env (one kernel call per control
step); its fitness is the episode's distance (m), the benchmark's metric. CMA-ES (``cma``)
restarts from a few seeded starting periods and keeps the best stroke; the budget is the
number of episodes swum.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

import duck_env
from agents.policies.stroke import PERIOD_RANGE, FourierStroke, vector_size

COEFFICIENT_BOUND = 3.0  # |coefficient| (servo-command units): past 1 the series clips


@dataclass(frozen=True)
class StrokeSearch:
    """Settings of :func:`search_stroke`.

    Args:
        harmonics: H, harmonics per foot.
        start_periods: one CMA-ES run from each starting period T0 (s); each starts from
            both feet on sin(2π t / T0) at full command.
        generations: CMA-ES generations per start.
        popsize: candidates per generation (episodes swum side by side).
        sigma0: initial step size (in the search's units: s for T, command for the rest).
        seed: CMA-ES's seed (start k uses seed + k) and the episodes' reset seed.
        env_id: the registered env the strokes swim in.
    """

    harmonics: int = 3
    start_periods: tuple[float, ...] = (0.2, 0.4, 0.8)
    generations: int = 50
    popsize: int = 16
    sigma0: float = 0.3
    seed: int = 0
    env_id: str = duck_env.ENV_ID
    env_kwargs: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        vector_size(self.harmonics)  # validates harmonics
        low, high = PERIOD_RANGE
        for period in self.start_periods:
            if not low <= period <= high:
                raise ValueError(f"start_periods must lie in [{low}, {high}] s, got {period}")
        for name in ("generations", "popsize"):
            if not (isinstance(getattr(self, name), int) and getattr(self, name) >= 2):
                raise ValueError(f"{name} must be an integer >= 2, got {getattr(self, name)!r}")
        if not self.sigma0 > 0:
            raise ValueError(f"sigma0 must be > 0, got {self.sigma0!r}")

    @property
    def episodes(self) -> int:
        """The budget: episodes swum by the search."""
        return len(self.start_periods) * self.generations * self.popsize


def swim_distances(venv: gym.vector.VectorEnv, strokes: list[FourierStroke],
                   seed: int) -> np.ndarray:
    """Each stroke's distance (m, the hull's x at the end less its x after the reset) over
    one full episode of ``venv`` (one sub-env per stroke, each reset with ``seed``, so that all
    swim from the same start); ``-inf`` for a vehicle whose simulation diverged."""
    if len(strokes) != venv.num_envs:
        raise ValueError(f"{len(strokes)} strokes for {venv.num_envs} sub-envs")
    # every candidate from the same start: one seed for all sub-envs
    _, info = venv.reset(seed=[seed] * venv.num_envs)
    start = np.array(info["x_position"], dtype=np.float64)  # the hull's x after the reset
    dt = float(venv.get_attr("dt")[0])
    steps = int(round(venv.get_attr("episode_seconds")[0] / dt))
    clock = np.arange(steps) * dt
    # (T, N, 2), float32 as FourierStroke.predict gives them (the same episode as a rollout)
    commands = np.stack([stroke.command(clock) for stroke in strokes], axis=1).astype(np.float32)
    diverged = np.zeros(venv.num_envs, dtype=bool)
    for k in range(steps):
        _, _, terminated, truncated, info = venv.step(commands[k])
        diverged |= info["diverged"]
        if k < steps - 1 and (terminated | truncated).any():
            raise RuntimeError(f"an episode ended after {k + 1} of {steps} steps: the "
                               f"distance would not be the full episode's")
    return np.where(diverged, -np.inf, info["x_position"] - start)


def search_stroke(settings: StrokeSearch, progress: bool = True) -> FourierStroke:
    """Run CMA-ES from each starting period; the best stroke found, with its search
    record (its distance on the search episode, the budget, the wall time) in ``info``."""
    import cma
    from tqdm.auto import tqdm

    from agents.training.settings import build_env_kwargs

    venv = gym.make_vec(settings.env_id, num_envs=settings.popsize,
                        vectorization_mode="vector_entry_point",
                        **build_env_kwargs(settings.env_kwargs))
    dt = float(venv.get_attr("dt")[0])
    h = settings.harmonics
    n = vector_size(h)
    low = np.full(n, -COEFFICIENT_BOUND)
    high = np.full(n, COEFFICIENT_BOUND)
    low[0], high[0] = PERIOD_RANGE
    best_x, best_distance, history = None, -math.inf, []
    start = time.time()
    bar = tqdm(total=settings.episodes, unit="episode", desc="CMA-ES stroke",
               disable=not progress)
    for k, period in enumerate(settings.start_periods):
        coefficients = np.zeros((2, 1 + 2 * h))  # per foot [c, a_1..a_H, b_1..b_H]
        coefficients[:, 1 + h] = 1.0  # b_1: each foot on sin(2π t / T0)
        x0 = np.concatenate([[period], coefficients.ravel()])
        es = cma.CMAEvolutionStrategy(x0, settings.sigma0, {
            "popsize": settings.popsize, "seed": settings.seed + k + 1,  # cma: seed 0 = clock
            "bounds": [low.tolist(), high.tolist()], "verbose": -9,
            "maxiter": settings.generations})
        for generation in range(settings.generations):
            xs = es.ask()
            distances = swim_distances(
                venv, [FourierStroke.from_vector(x, h, dt) for x in xs], settings.seed)
            es.tell(xs, [-d if np.isfinite(d) else 1e6 for d in distances])
            i = int(np.argmax(distances))
            if distances[i] > best_distance:
                best_x, best_distance = np.array(xs[i]), float(distances[i])
            history.append({"start_period_s": period, "generation": generation,
                            "best_distance": float(distances[i]),
                            "median_distance": float(np.median(distances))})
            bar.update(settings.popsize)
            bar.set_postfix(best=f"{best_distance:.2f} m")
    bar.close()
    venv.close()
    info = {"search": {**asdict(settings), "start_periods": list(settings.start_periods),
                       "episodes": settings.episodes, "wall_s": round(time.time() - start, 1),
                       "search_episode_distance": best_distance},
            "history": history}
    return FourierStroke.from_vector(best_x, h, dt, info)
