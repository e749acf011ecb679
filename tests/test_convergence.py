"""Time-step convergence at DuckSwim-v1's default physics step (``DuckConfig.timestep``).

Numerical convergence: halving the physics step (same 20-ms control step, twice the
substeps) changes the 30-s distance by ≤ 2 % for the paper's drive at both periods, torque-
driven and prescribed, and for the committed v1 gait. ``scripts/convergence_study.py``
prints the same figures for more steps.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from agents.paper.convergence import distance_at
from duck_env import DuckConfig

GAIT = Path(__file__).resolve().parents[1] / "agents" / "pretrained" / "ppo_duckswim_v1"
RUNS = [("torque", 1.0), ("torque", 2.0), ("prescribed", 1.0), ("prescribed", 2.0),
        ("model", str(GAIT))]


@pytest.mark.parametrize(("kind", "what"), RUNS, ids=[f"{k}-{Path(str(w)).name}" for k, w in RUNS])
def test_halving_the_physics_step_changes_the_distance_by_at_most_2_percent(kind, what):
    if kind == "model" and not (GAIT / "model.zip").exists():
        pytest.fail(f"the committed gait {GAIT} is missing")
    base = DuckConfig()
    coarse = distance_at(kind, what, base)
    fine = distance_at(kind, what, dataclasses.replace(base, timestep=base.timestep / 2))
    assert fine > 1.0  # it swims, so the relative change is meaningful
    assert abs(coarse - fine) / abs(fine) <= 0.02
