"""The paper's experiment (φ = 60° sin(2πt/t0), 30 s, t0 = 2 s and 1 s): its claims on
our model, the prescribed-motion rig, the substep recorder, the report, figures, video."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from agents.paper.experiment import (
    DRIVES,
    PAPER_PERIODS,
    SPIKE_INDEX,
    PaperExperiment,
    check_claims,
    run_paper_experiment,
    run_prescribed,
)
from agents.paper.report import json_report, markdown_report
from duck_env import DuckConfig, DuckSim
from duck_env.simulation.rigs import PrescribedShaftDrive, sampled, sinusoid

# The two ways differ only in how the shaft moves: the rig follows φ(t) exactly, the PD
# servo of the torque interface overshoots it (63° instead of 60° at t0 = 1 s) and
# distorts it (2.3° RMS). Replaying the servo's own shaft motion through the rig gives
# its distance to 1e-4 (test below), so the gap is the servo's, and 15 % bounds it
# (measured: 2 % at t0 = 2 s, 12 % at t0 = 1 s).
DISTANCE_TOLERANCE = 0.15


@pytest.fixture(scope="module")
def experiment() -> PaperExperiment:
    """All four 30-s runs (two periods × two drives) at the default config."""
    return run_paper_experiment()


def _claim(experiment: PaperExperiment, key: str, drive: str, period: float | None = None):
    matches = [c for c in experiment.claims if c.key == key and c.drive == drive
               and (period is None or f"t0 = {period:g} s" in c.text)]
    assert len(matches) == 1, (key, drive, period)
    return matches[0]


# The prescribed drive ----------------------------------------------------------------
def test_prescribed_drive_follows_phi_exactly(experiment):
    """Motion driver (ADAMS-like): with the feed-forward target the shaft angle equals
    φ = 60° sin(2πt/t0) to < 0.01° over the whole 30 s, both periods (aim was < 0.5°)."""
    for period in PAPER_PERIODS:
        trace = experiment.run("prescribed", period).trace
        error = np.degrees(np.abs(trace.shaft_angle - trace.shaft_reference))
        assert error.max() < 0.01, f"t0 = {period}: max tracking error {error.max():.3g}°"
        assert np.degrees(trace.shaft_angle).max() == pytest.approx(60.0, abs=0.01)


def test_drive_gains_are_mujocos_impedance():
    """The feed-forward assumes a_ref = −B q̇ − K I r: the drive's (K·I, B) must equal
    MuJoCo's efc_KBIP of its equality rows, and its torque must be the only constraint
    force on the shafts (qfrc_constraint)."""
    drive = PrescribedShaftDrive(sinusoid(math.radians(60), 1.0))
    sim = DuckSim(DuckConfig(), spec_hook=drive.spec_hook)
    drive.start(sim)
    for _ in range(30):
        drive.update(sim)
        sim.step()
    data = sim.data
    rows = np.flatnonzero(data.efc_type[:data.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
    drive_rows = [r for r in rows if mujoco.mj_id2name(
        sim.model, mujoco.mjtObj.mjOBJ_EQUALITY, data.efc_id[r]).startswith("drive_")]
    assert len(drive_rows) == 2
    kbip = data.efc_KBIP[drive_rows]
    k_times_i, b = drive.gains
    np.testing.assert_allclose(kbip[:, 0] * kbip[:, 2], k_times_i, rtol=1e-9)
    np.testing.assert_allclose(kbip[:, 1], b, rtol=1e-9)
    np.testing.assert_allclose(drive.drive_torque(sim),
                               data.qfrc_constraint[sim.index.shaft_dof], rtol=1e-9, atol=1e-12)
    assert np.abs(drive.drive_torque(sim)).max() > 0.01  # N·m: it is actually driving


def test_replaying_the_torque_run_through_the_rig_reproduces_it(experiment):
    """The rig adds nothing but a shaft torque: prescribing the torque-driven run's own
    recorded shaft angles (t0 = 1 s) reproduces its 30-s distance to 1e-3 and its mean
    shaft power to 3e-3 (measured 2.1e-3; 5e-5 with v0's ideal torque source: MuJoCo
    integrates the servo's back-EMF implicitly, so the torque it reports, taken at the
    step's starting speed, differs from the one applied by O(h))."""
    torque = experiment.run("torque", 1.0)
    trace = torque.trace
    # The env starts at rest with the shafts at 0, so hold φ = 0 before the first sample.
    replay = sampled(np.r_[0.0, trace.time], np.vstack([np.zeros(2), trace.shaft_angle]))
    again = run_prescribed(1.0, trajectory=replay)
    assert again.x[-1] == pytest.approx(trace.x[-1], rel=1e-3)
    assert again.power.sum(axis=1).mean() == pytest.approx(
        torque.metrics.mean_power, rel=3e-3)


@pytest.mark.parametrize("period", PAPER_PERIODS)
def test_prescribed_and_torque_driven_runs_agree_on_distance(experiment, period):
    """Same drive, two implementations: the 30-s distances agree within
    DISTANCE_TOLERANCE (15 %; the PD servo's waveform error is the gap)."""
    gap = experiment.distance_agreement(period)
    assert gap < DISTANCE_TOLERANCE, f"t0 = {period} s: {100 * gap:.1f} % apart"


# The paper's claims ------------------------------------------------------------------
@pytest.mark.parametrize("drive", DRIVES)
@pytest.mark.parametrize("key", ["higher_speed", "higher_fin_force", "higher_resistance",
                                 "higher_acceleration", "displacement_markedly_faster"])
def test_faster_stroke_raises_means(experiment, drive, key):
    """Paper, Fig. 8 vs 6: t0 = 1 s gives a higher mean fin force, velocity,
    acceleration and resistance than t0 = 2 s, and ≥ 1.5× the 30-s displacement."""
    claim = _claim(experiment, key, drive)
    assert claim.holds, f"{claim.text} ({drive}): {claim.evidence}"


@pytest.mark.parametrize("drive", DRIVES)
@pytest.mark.parametrize("period", PAPER_PERIODS)
def test_fins_open_on_power_and_fold_on_recovery(experiment, drive, period):
    """Paper §2.2 (the mechanism imitates the duck's foot): on every stroke after the
    first cycle the fins reach the limit bar (≥ 80°) while the foot swings aft, and the
    buffer block (≤ 15°) while it swings forward; and stay open for ≥ 40 % of each
    power stroke."""
    for key in ("imitates_duck_foot", "fins_stay_open"):
        claim = _claim(experiment, key, drive, period)
        assert claim.holds, f"{claim.text} ({drive}): {claim.evidence}"


def test_fins_stay_folded_through_recovery(experiment):
    """Paper Fig. 4(b): the fins are fully closed from the recovery's intermediate
    position on, i.e. folded (within 5° of the buffer) for ≥ 40 % of every recovery
    stroke. (v0's isolated strips failed this: their Munk couple reopened the fins.)"""
    for run in experiment.runs:
        claim = _claim(experiment, "fins_stay_folded", run.drive, run.period)
        assert claim.holds, f"{claim.text} ({run.drive}): {claim.evidence}"


@pytest.mark.parametrize("drive", DRIVES)
@pytest.mark.parametrize("period", PAPER_PERIODS)
def test_stop_impacts_give_spikes(experiment, drive, period):
    """Paper Fig. 6/8: the fins strike the limit bar and buffer block, so the stop
    torque's peak is ≥ 3× its mean in contact, and the fin force spikes at those
    impacts (spike index ≥ 0.1, ≥ 90 % of its spikes within 10 ms of a stop impact)."""
    for key in ("impact_spikes", "fin_force_spikes"):
        claim = _claim(experiment, key, drive, period)
        assert claim.holds, f"{claim.text} ({drive}): {claim.evidence}"


def test_impacts_show_in_hull_inertia_not_its_drag(experiment):
    """Where the hull 'resistance' spikes come from in our model: an impact jolts the
    hull's acceleration, so its added-mass reaction (the C_M ρ V a term of the paper's
    eq. 5) spikes, while its drag, a function of the continuous velocity, stays smooth."""
    for run in experiment.runs:
        m = run.metrics
        assert m.resistance_spike_index < SPIKE_INDEX / 5, (run.drive, run.period)
        assert m.morison_resistance_spike_index > SPIKE_INDEX, (run.drive, run.period)


def test_claims_can_fail(experiment):
    """The frequency claims are decided on the numbers: with the two periods' runs
    swapped they all come out false."""
    swapped = [dataclasses.replace(run, period=3.0 - run.period) for run in experiment.runs]
    claims = check_claims(PaperExperiment(swapped), DuckConfig())
    frequency = [c for c in claims if c.key.startswith("higher_") or "markedly" in c.key]
    assert len(frequency) == 10
    assert not any(c.holds for c in frequency)


# Recorder, report, figures, video ----------------------------------------------------
def test_recorder_samples_every_substep(experiment):
    """Impacts last a few ms: each trace holds every 5-ms physics substep of the 30 s."""
    timestep = DuckConfig().timestep
    for run in experiment.runs:
        time = run.trace.time
        assert len(time) == round(30.0 / timestep)
        np.testing.assert_allclose(np.diff(time), timestep, rtol=1e-6)
        assert np.isfinite(run.trace.fin_force).all() and np.isfinite(run.trace.x).all()


def test_report_states_every_run_and_claim(experiment):
    """The Markdown has a row per run and per claim; the JSON carries the same numbers."""
    text = markdown_report(experiment)
    for run in experiment.runs:
        assert f"| {run.period:g} | {run.drive} | {run.metrics.distance:.4g} |" in text
    assert text.count("| yes |") + text.count("| **no** |") == len(experiment.claims)
    data = json.loads(json.dumps(json_report(experiment)))
    assert len(data["runs"]) == 4 and len(data["claims"]) == len(experiment.claims)
    assert data["runs"][0]["distance"] == experiment.runs[0].metrics.distance
    assert data["all_claims_hold"] == all(c.holds for c in experiment.claims)


def test_reproduce_script_writes_figures_and_summary(tmp_path):
    """scripts/reproduce_paper.py (shortened to 4 s) writes a PNG per run, the
    comparison figure and summary.md/json."""
    import runpy

    script = Path(__file__).resolve().parents[1] / "scripts" / "reproduce_paper.py"
    main = runpy.run_path(str(script))["main"]
    main(["--out", str(tmp_path), "--seconds", "4", "--dpi", "40"])
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == sorted([f"run_t0_{p:g}s_{d}.png" for p in PAPER_PERIODS for d in DRIVES]
                           + ["comparison.png", "summary.md", "summary.json"])
    assert all((tmp_path / n).stat().st_size > 1000 for n in names)


def test_video_shows_the_fins_moving(tmp_path):
    """The MP4 (EGL, imageio/ffmpeg) has a frame at the start and every 1/fps s after
    (11 for 0.4 s at 25 fps) of the requested size, and consecutive frames differ (the
    feet and fins move)."""
    imageio = pytest.importorskip("imageio.v2")
    from agents.paper.video import record_video

    path = record_video(tmp_path / "clip.mp4", period=1.0, seconds=0.4, width=160,
                        height=128, fps=25)
    frames = np.array([frame for frame in imageio.get_reader(path)])
    assert frames.shape == (11, 128, 160, 3)
    assert np.abs(np.diff(frames.astype(int), axis=0)).mean() > 0.5
