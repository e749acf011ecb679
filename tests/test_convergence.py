"""Time-step convergence study that fixes DuckConfig.timestep (see its docstring)."""

from __future__ import annotations

import pytest
from conftest import run_baseline

from duck_env import DuckConfig


@pytest.mark.parametrize("period", [1.0, 2.0])
def test_timestep_convergence_of_baseline_distance(period):
    """Numerical convergence: halving the physics step (same control step, frame_skip
    doubled) changes the 30-s baseline distance by < 2%."""
    h = DuckConfig().timestep
    distance = {}
    for timestep, frame_skip in ((h, 4), (h / 2, 8)):
        run = run_baseline(period, 30.0, config=DuckConfig(timestep=timestep),
                           frame_skip=frame_skip)
        assert run.truncated and not run.terminated
        assert run.env.unwrapped.dt == pytest.approx(4 * h)
        assert run.infos[-1]["time"] == pytest.approx(30.0)
        distance[timestep] = run.infos[-1]["x_position"]
    coarse, fine = distance[h], distance[h / 2]
    assert fine > 0.3  # it swims (so the relative difference is meaningful)
    assert abs(coarse - fine) / abs(fine) < 0.02
