"""Time-step convergence at DuckSwim-v1's default physics step (``DuckConfig.timestep``).

Numerical convergence: halving the physics step (same 20-ms control step, twice the
substeps) changes the 30-s distance by ≤ 2 % for the paper's drive at both periods, torque-
driven and prescribed, and for the committed v1 gait. ``scripts/convergence_study.py``
prints the same figures for more steps. The servo's harshest open-loop strokes do not meet
that bound yet (a strict xfail, issue 22 item 4); with an ideal torque source they do,
which places the error in the servo's torque-speed line (``scripts/stroke_convergence.py``).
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


def _change_per_halving(name: str, config: DuckConfig) -> float:
    from agents.paper.convergence import stroke_distance

    coarse = stroke_distance(name, config)
    fine = stroke_distance(name, dataclasses.replace(config, timestep=config.timestep / 2))
    assert abs(fine) > 1.0  # it swims, so the relative change is meaningful
    return abs(coarse - fine) / abs(fine)


@pytest.mark.parametrize("name", ["bang-bang every 0.1 s", "5 Hz sine at full command"])
def test_with_an_ideal_torque_source_the_harsh_strokes_converge_within_1_percent(name):
    """Numerical convergence under the servo's harshest strokes, with the servo's
    torque-speed line replaced by an ideal torque source (no back-EMF): halving the
    physics step moves the 30-s distance by <= 1 % (measured: 0.86 and 0.70 %), so the
    large first-order error of the same strokes on the real servo (next test) lives in
    the servo's velocity-dependent torque, not in the stops, fins or water."""
    import math

    base = DuckConfig()
    ideal = dataclasses.replace(base, mechanism=dataclasses.replace(
        base.mechanism, no_load_speed=math.inf))
    assert _change_per_halving(name, ideal) <= 0.01


@pytest.mark.xfail(strict=True, reason="issue 22 item 4, not fixed: the servo's back-EMF "
                   "torque line integrates to first order with a large constant under "
                   "harsh strokes (+4.6 %, +5.3 %, +18 % per halving; "
                   "scripts/stroke_convergence.py)")
@pytest.mark.parametrize("name", ["bang-bang every 0.1 s", "5 Hz sine at full command",
                                  "antiphase bang-bang every 0.06 s"])
def test_halving_the_physics_step_moves_the_harsh_strokes_by_at_most_2_percent(name):
    """Numerical convergence, the issue's bound: every stroke the servo can produce within
    2 % per halving of the physics step (the stress set of
    agents.paper.convergence.STRESS_STROKES on the default vehicle)."""
    assert _change_per_halving(name, DuckConfig()) <= 0.02
