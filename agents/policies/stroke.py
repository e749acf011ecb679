"""An open-loop periodic stroke: each foot's servo command a short Fourier series in time.

u_k(t) = clip(c_k + Σ_{h=1..H} [a_kh cos(2π h t / T) + b_kh sin(2π h t / T)], −1, 1)

for the left (k = 0) and right (k = 1) foot: the env's own action (the servo command,
a fraction of the stall torque), no feedback. Large coefficients clip into square waves,
so the family holds the bang-bang strokes as well as smooth ones. A stroke is saved as a
folder holding ``stroke.json``, which :func:`agents.load_policy` loads like a trained
policy folder (so ``duck-evaluate``, ``scripts/check_vehicle.py`` and
``scripts/convergence_study.py`` take it).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from agents.policies.env_access import batch_and_clock, env_attribute

STROKE_FILE = "stroke.json"
PERIOD_RANGE = (0.1, 4.0)  # s: the strokes the search may pick (5 control steps at the least)


class FourierStroke:
    """An open-loop stroke with SB3's ``predict``; ``state`` is each episode's clock (s).

    Args:
        period_s: T (s), in :data:`PERIOD_RANGE`.
        coefficients: (2, 1 + 2H): per foot [c, a_1..a_H, b_1..b_H] (servo command units).
        dt: the env's control step (s).
        info: provenance kept in ``stroke.json`` (how it was found, its score).
    """

    def __init__(self, period_s: float, coefficients: np.ndarray, dt: float,
                 info: dict[str, Any] | None = None):
        low, high = PERIOD_RANGE
        if not (math.isfinite(period_s) and low <= period_s <= high):
            raise ValueError(f"period_s must be in [{low}, {high}] s, got {period_s!r}")
        coefficients = np.asarray(coefficients, dtype=np.float64)
        if coefficients.ndim != 2 or coefficients.shape[0] != 2 or \
                coefficients.shape[1] % 2 != 1 or not np.isfinite(coefficients).all():
            raise ValueError(f"coefficients must be finite, of shape (2, 1 + 2H), got "
                             f"shape {coefficients.shape}")
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be > 0 s, got {dt!r}")
        self.period = float(period_s)
        self.coefficients = coefficients
        self.harmonics = (coefficients.shape[1] - 1) // 2
        self.dt = float(dt)
        self.info = dict(info or {})

    @classmethod
    def from_vector(cls, x: np.ndarray, harmonics: int, dt: float,
                    info: dict[str, Any] | None = None) -> FourierStroke:
        """A stroke from a search vector: [T, left's 1 + 2H coefficients, right's]."""
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (vector_size(harmonics),):
            raise ValueError(f"a {harmonics}-harmonic stroke takes {vector_size(harmonics)} "
                             f"numbers, got shape {x.shape}")
        return cls(float(x[0]), x[1:].reshape(2, 1 + 2 * harmonics), dt, info)

    def command(self, time: np.ndarray) -> np.ndarray:
        """Servo commands (..., 2) at ``time`` (s, any shape)."""
        h = np.arange(1, self.harmonics + 1)
        phase = 2.0 * math.pi * np.asarray(time, dtype=np.float64)[..., None] * h / self.period
        c, a, b = (self.coefficients[:, :1], self.coefficients[:, 1:1 + self.harmonics],
                   self.coefficients[:, 1 + self.harmonics:])
        # (..., 1, H) against (2, H): one row per foot
        u = c[:, 0] + (np.cos(phase)[..., None, :] * a).sum(-1) \
            + (np.sin(phase)[..., None, :] * b).sum(-1)
        return np.clip(u, -1.0, 1.0)

    def predict(
        self,
        observation: np.ndarray,
        state: np.ndarray | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The commands for one observation (obs_dim,) or a batch, and the new clocks.
        The command of a step is the stroke's at the step's start (the zero-order hold)."""
        _, batched, clock = batch_and_clock(observation, state, episode_start)
        action = self.command(clock).astype(np.float32)
        return (action if batched else action[0]), clock + self.dt

    def save(self, folder: str | Path) -> Path:
        """Write ``stroke.json`` into ``folder``; returns its path."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / STROKE_FILE
        path.write_text(json.dumps({
            "kind": "fourier_stroke", "period_s": self.period, "harmonics": self.harmonics,
            "coefficients": self.coefficients.tolist(), "dt": self.dt, "info": self.info,
        }, indent=2) + "\n")
        return path

    @classmethod
    def load(cls, folder: str | Path, env: Any = None) -> FourierStroke:
        """The stroke in ``folder``; with ``env``, ``ValueError`` if its control step is
        not the stroke's."""
        data = json.loads((Path(folder) / STROKE_FILE).read_text())
        if data.get("kind") != "fourier_stroke":
            raise ValueError(f"{folder}/{STROKE_FILE}: kind must be 'fourier_stroke', got "
                             f"{data.get('kind')!r}")
        stroke = cls(data["period_s"], np.array(data["coefficients"]), data["dt"],
                     data.get("info"))
        if env is not None and not math.isclose(float(env_attribute(env, "dt")), stroke.dt):
            raise ValueError(f"{folder}: the stroke was made for a {stroke.dt} s control step, "
                             f"the env's is {env_attribute(env, 'dt')} s")
        return stroke


def vector_size(harmonics: int) -> int:
    """Numbers in a ``harmonics``-harmonic stroke's search vector."""
    if not (isinstance(harmonics, int) and harmonics >= 1):
        raise ValueError(f"harmonics must be an integer >= 1, got {harmonics!r}")
    return 1 + 2 * (1 + 2 * harmonics)
