"""The paper's experiment: φ = S0 sin(2πt/t0) for 30 s at t0 = 2 s and 1 s, two ways.

* ``"prescribed"``: the shafts follow φ(t) exactly, as ADAMS's motion driver does
  (:class:`duck_env.simulation.rigs.PrescribedShaftDrive` on a bare :class:`DuckSim`);
* ``"torque"``: through ``DuckSwim-v1``'s torque interface with the
  :class:`SinusoidalPolicy` PD law (the RL benchmark's baseline).

Both are recorded at every physics substep (:mod:`duck_env.simulation.recording`).
:func:`run_metrics` reduces a run to the paper's quantities and :func:`check_claims`
tests the paper's conclusions on them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

import duck_env
from agents.evaluation.rollouts import cost_of_transport, positive_work
from agents.policies.sinusoidal import SinusoidalPolicy
from duck_env.simulation.recording import SubstepRecorder, Trace
from duck_env.simulation.rigs import PrescribedShaftDrive, Trajectory, sinusoid
from duck_env.simulation.sim import DuckSim
from duck_env.vehicle.config import DuckConfig

PAPER_PERIODS = (2.0, 1.0)  # t0 (s): Figures 5-6 and 7-8
PAPER_AMPLITUDE_DEG = 60.0  # S0
PAPER_SECONDS = 30.0  # simulated time of each ADAMS run
DRIVES = ("prescribed", "torque")

# Thresholds of the claims (documented in the report and the README).
OPEN_MARGIN = math.radians(10.0)  # a power stroke "opens" if θ reaches the bar minus this
FOLD_MARGIN = math.radians(5.0)  # a recovery stroke "folds" if θ gets within this of the buffer
IMPACT_RATIO = 3.0  # "spikes": peak stop torque >= this × its mean while in contact
STATE_SHARE = 0.4  # "stay" open / folded: for this share of every power / recovery stroke
MARKED_RATIO = 1.5  # "displacement grows markedly faster": distance(1 s) / distance(2 s)
CONTACT_TORQUE = 1e-6  # N·m; below this a stop is not touched
SPIKE_WINDOW = 0.05  # s; a spike is what a running median over this window does not follow
SPIKE_INDEX = 0.1  # "spiky": largest departure from the running median >= this × the range
SPIKE_FRACTION = 0.3  # spikes counted for coincidence: departures >= this × the largest one
COINCIDENCE = 0.01  # s; a signal's spike "is an impact" if a stop spike is this close
IMPACT_SHARE = 0.9  # "spikes when the fins strike the stops": this share of spikes coincide

Progress = Callable[[int], None]  # called with a number of substeps just done


@dataclass(frozen=True)
class RunMetrics:
    """Figures of one run (both feet together unless said)."""

    distance: float  # m, hull x displacement over the run
    duration: float  # s, simulated
    mean_speed: float  # m/s, distance / duration
    mean_acceleration: float  # m/s², time mean of hull x acceleration (= Δv / duration)
    mean_abs_acceleration: float  # m/s², time mean of |hull x acceleration|
    mean_fin_force: float  # N, time mean of both fin pairs' force along hull x (thrust > 0)
    peak_fin_force: float  # N, largest |both fin pairs' force| after the first cycle
    mean_resistance: float  # N, time mean of the hull's axial drag, positive opposing motion
    peak_resistance: float  # N, largest resistance after the first cycle
    peak_stop_torque: float  # N·m, largest bar or buffer torque on one pair after one cycle
    startup_peak_fin_force: float  # N, largest |fin force| in the first cycle (from rest)
    startup_peak_stop_torque: float  # N·m, largest stop torque in the first cycle
    mean_stop_torque: float  # N·m, time mean of a pair's stop torque while touching a stop
    mean_power: float  # W, time mean of the two shafts' mechanical power
    positive_work: float  # J, shaft work with negative (regenerative) parts counted as 0
    cost_of_transport: float  # J/m, positive_work / distance (inf if distance <= 0)
    tracking_rms_deg: float  # deg, RMS of shaft angle − φ(t), both shafts, after one cycle
    tracking_max_deg: float  # deg, largest |shaft angle − φ(t)| after one cycle
    power_strokes: int  # complete power strokes after the first cycle
    power_strokes_open: int  # ... of which both fin pairs reached the bar (− OPEN_MARGIN)
    recovery_strokes: int  # complete recovery strokes after the first cycle
    recovery_strokes_folded: int  # ... of which both pairs folded to the buffer (+ FOLD_MARGIN)
    power_open_share: float  # least share of a power stroke with both pairs open (≥ bar − margin)
    recovery_folded_share: float  # least share of a recovery with both pairs folded
    recovery_mean_fin_angle_deg: float  # deg, mean fin angle over the recovery strokes
    power_open_fraction: float  # share of power-stroke time a fin pair is open (≥ bar − margin)
    recovery_folded_fraction: float  # share of recovery time a pair is folded (≤ buffer + margin)
    depth_change: float  # m, hull z at the end minus at t = 0 (> 0: it rose)
    lateral_drift: float  # m, |hull y| at the end
    fin_force_spike_index: float  # spike_index of the fin force after the first cycle
    fin_spikes_at_impacts: float  # share of fin-force spikes within COINCIDENCE of a stop's
    resistance_spike_index: float  # spike_index of the hull resistance (drag)
    morison_resistance_spike_index: float  # ... of the hull's drag + added-mass reaction

    def as_dict(self) -> dict[str, float | int]:
        return asdict(self)


@dataclass(frozen=True)
class PaperRun:
    """One 30-s run: its drive, period, substep trace and metrics."""

    drive: str
    period: float  # s
    trace: Trace
    metrics: RunMetrics


@dataclass(frozen=True)
class Claim:
    """One conclusion of the paper, checked on our runs of one drive."""

    key: str
    text: str  # the paper's claim, paraphrased
    drive: str
    holds: bool
    evidence: str  # the numbers it was decided on

    def as_dict(self) -> dict[str, str | bool]:
        return asdict(self)


@dataclass
class PaperExperiment:
    """All runs of the experiment and the claims checked on them."""

    runs: list[PaperRun]
    claims: list[Claim] = field(default_factory=list)
    amplitude_deg: float = PAPER_AMPLITUDE_DEG
    seconds: float = PAPER_SECONDS

    def run(self, drive: str, period: float) -> PaperRun:
        for run in self.runs:
            if run.drive == drive and math.isclose(run.period, period):
                return run
        raise KeyError(f"no run with drive={drive!r}, period={period!r}")

    def distance_agreement(self, period: float) -> float:
        """|d_torque − d_prescribed| / d_prescribed of the 30-s distance at ``period``."""
        prescribed = self.run("prescribed", period).metrics.distance
        torque = self.run("torque", period).metrics.distance
        return abs(torque - prescribed) / abs(prescribed)


# Running ---------------------------------------------------------------------------
def run_prescribed(
    period: float,
    *,
    amplitude_deg: float = PAPER_AMPLITUDE_DEG,
    seconds: float = PAPER_SECONDS,
    config: DuckConfig | None = None,
    callbacks: Iterable[Callable[[DuckSim], None]] = (),
    progress: Progress | None = None,
    trajectory: Trajectory | None = None,
) -> Trace:
    """Drive both shafts along φ = S0 sin(2πt/t0) exactly (rig) for ``seconds``; the
    substep trace. ``trajectory`` replaces the sinusoid (e.g. a recorded run's motion)."""
    if trajectory is None:
        trajectory = sinusoid(math.radians(amplitude_deg), period)
    drive = PrescribedShaftDrive(trajectory)
    sim = DuckSim(config, spec_hook=drive.spec_hook)
    drive.start(sim)
    recorder = SubstepRecorder(drive.drive_torque, reference=drive.angle)
    hooks = [recorder, *callbacks]
    steps = round(seconds / sim.model.opt.timestep)
    for i in range(steps):
        drive.update(sim)
        sim.step()
        for hook in hooks:
            hook(sim)
        if progress is not None and (i + 1) % 50 == 0:
            progress(50)
    if progress is not None and steps % 50:
        progress(steps % 50)
    return recorder.trace()


def run_torque(
    period: float,
    *,
    amplitude_deg: float = PAPER_AMPLITUDE_DEG,
    seconds: float = PAPER_SECONDS,
    config: DuckConfig | None = None,
    callbacks: Iterable[Callable[[DuckSim], None]] = (),
    progress: Progress | None = None,
) -> Trace:
    """Run ``DuckSwim-v1`` (``config``: its vehicle) with the :class:`SinusoidalPolicy`, no
    reset noise; the trace."""
    env = duck_env.make(duck_env.ENV_ID_V1, config=config, episode_seconds=seconds,
                   reset_noise_scale=0.0)
    policy = SinusoidalPolicy(env.unwrapped, amplitude_deg=amplitude_deg, period_s=period)
    recorder = SubstepRecorder(reference=lambda t: policy.reference(t)[0])
    env.unwrapped.substep_callbacks.extend([recorder, *callbacks])
    obs, _ = env.reset(seed=0)
    state, done = None, False
    frame_skip = env.unwrapped.frame_skip
    while not done:
        action, state = policy.predict(obs, state)
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        if progress is not None:
            progress(frame_skip)
    env.close()
    if info["diverged"]:
        raise RuntimeError(f"the torque-driven run at t0 = {period} s diverged")
    return recorder.trace()


RUNNERS: dict[str, Callable[..., Trace]] = {"prescribed": run_prescribed, "torque": run_torque}


def run_paper_experiment(
    *,
    periods: Sequence[float] = PAPER_PERIODS,
    drives: Sequence[str] = DRIVES,
    amplitude_deg: float = PAPER_AMPLITUDE_DEG,
    seconds: float = PAPER_SECONDS,
    config: DuckConfig | None = None,
    progress: Progress | None = None,
) -> PaperExperiment:
    """Every (drive, period) run, its metrics, and the paper's claims checked on them."""
    config = DuckConfig() if config is None else config
    runs = []
    for drive in drives:
        if drive not in RUNNERS:
            raise ValueError(f"drive={drive!r} is not one of {tuple(RUNNERS)}")
        for period in periods:
            trace = RUNNERS[drive](period, amplitude_deg=amplitude_deg, seconds=seconds,
                                   config=config, progress=progress)
            runs.append(PaperRun(drive, float(period), trace, run_metrics(trace, period, config)))
    experiment = PaperExperiment(runs, amplitude_deg=amplitude_deg, seconds=seconds)
    experiment.claims = check_claims(experiment, config)
    return experiment


def substeps_of(
    periods: Sequence[float] = PAPER_PERIODS, drives: Sequence[str] = DRIVES,
    seconds: float = PAPER_SECONDS, config: DuckConfig | None = None,
) -> int:
    """Total substeps :func:`run_paper_experiment` will take (for a progress bar)."""
    timestep = (DuckConfig() if config is None else config).timestep
    return len(periods) * len(drives) * round(seconds / timestep)


# Metrics ---------------------------------------------------------------------------
def _departure(y: np.ndarray, window: int) -> np.ndarray:
    """|y − running median of ``window`` samples| (edges padded)."""
    half = window // 2
    padded = np.pad(y, (half, half), mode="edge")
    return np.abs(y - np.median(sliding_window_view(padded, 2 * half + 1), axis=1))


def spike_index(y: np.ndarray, timestep: float) -> float:
    """Largest departure of ``y`` from its running median over ``SPIKE_WINDOW``, as a
    fraction of its 1-99 % range: ~0.01 for a smooth periodic signal, > 0.1 with spikes."""
    low, high = np.percentile(y, [1.0, 99.0])
    if high <= low:
        return 0.0
    return float(_departure(y, round(SPIKE_WINDOW / timestep)).max() / (high - low))


def spikes_at_impacts(y: np.ndarray, stop: np.ndarray, timestep: float) -> float:
    """Share of the spikes of ``y`` that lie within ``COINCIDENCE`` of a spike of the
    stop torque ``stop`` (both as departures from the running median)."""
    window = round(SPIKE_WINDOW / timestep)
    dep, stop_dep = _departure(y, window), _departure(stop, window)
    is_peak = (dep >= SPIKE_FRACTION * dep.max()) & (dep >= np.roll(dep, 1)) & (
        dep >= np.roll(dep, -1))
    stop_spike = stop_dep >= SPIKE_FRACTION * stop_dep.max()
    reach = round(COINCIDENCE / timestep)
    near = sliding_window_view(np.pad(stop_spike, (reach, reach)), 2 * reach + 1).any(axis=1)
    peaks = np.flatnonzero(is_peak)
    return float(near[peaks].mean()) if len(peaks) else 0.0


def strokes(time: np.ndarray, period: float) -> list[tuple[np.ndarray, bool]]:
    """Complete strokes after the first cycle of samples at ``time`` (s) as (sample mask,
    is_power_stroke).

    From φ = S0 sin(2πt/t0): the power stroke (φ̇ > 0) spans t0·(k − ¼ … k + ¼), the
    recovery t0·(k + ¼ … k + ¾).
    """
    t = np.asarray(time)
    out = []
    start = period * 0.75  # first stroke boundary after t = 0 ... then skip one cycle
    start += period
    while start + period / 2 <= t[-1] + 1e-9:
        is_power = math.isclose((start / period) % 1.0, 0.75, abs_tol=1e-6)
        mask = (t >= start - 1e-9) & (t <= start + period / 2 + 1e-9)
        out.append((mask, is_power))
        start += period / 2
    return out


def recovery_folded_fraction(time: np.ndarray, fin_angle: np.ndarray, period: float,
                             config: DuckConfig) -> float:
    """Share of the recovery strokes' samples (after the first cycle) in which a fin pair
    is folded, within ``FOLD_MARGIN`` of its buffer; ``fin_angle`` (n, 2) rad sampled at
    ``time`` (n,) s: every substep in :func:`run_metrics`, every control step in the
    batched uncertainty study. NaN if the run has no complete recovery."""
    fold_at = config.stops.buffer_angle + FOLD_MARGIN
    angles = [np.asarray(fin_angle)[mask] for mask, is_power in strokes(time, period)
              if not is_power]
    return float((np.concatenate(angles) <= fold_at).mean()) if angles else math.nan


def run_metrics(
    trace: Trace, period: float, config: DuckConfig, start_x: float = 0.0
) -> RunMetrics:
    """Reduce a substep trace to :class:`RunMetrics` (``start_x``: hull x at t = 0, m)."""
    h = trace.timestep
    duration = float(trace.time[-1])
    distance = float(trace.x[-1] - start_x)
    fin_total = trace.fin_force.sum(axis=1)
    resistance = -trace.hull_drag
    stop = trace.stop_torque
    touching = stop > CONTACT_TORQUE
    power = trace.power.sum(axis=1)
    work = positive_work(trace.power, h)
    # Steady paddling: skip the first cycle (it starts from rest), unless the run is short.
    settle = period if duration >= 2.0 * period else 0.0
    after = trace.time > settle + 1e-9
    error = np.degrees(trace.shaft_angle[after] - trace.shaft_reference[after])
    open_at = config.stops.open_angle - OPEN_MARGIN
    fold_at = config.stops.buffer_angle + FOLD_MARGIN
    power_strokes = recovery_strokes = opened = folded = 0
    open_shares, folded_shares, recovery_angles, power_angles = [], [], [], []
    for mask, is_power in strokes(trace.time, period):
        fin = trace.fin_angle[mask]
        if is_power:
            power_strokes += 1
            opened += bool((fin.max(axis=0) >= open_at).all())
            open_shares.append(float((fin >= open_at).all(axis=1).mean()))
            power_angles.append(fin)
        else:
            recovery_strokes += 1
            folded += bool((fin.min(axis=0) <= fold_at).all())
            folded_shares.append(float((fin <= fold_at).all(axis=1).mean()))
            recovery_angles.append(fin)
    steady_fin, steady_stop = fin_total[after], stop[after].max(axis=1)
    return RunMetrics(
        distance=distance,
        duration=duration,
        mean_speed=distance / duration,
        mean_acceleration=float(trace.x_acceleration.mean()),
        mean_abs_acceleration=float(np.abs(trace.x_acceleration).mean()),
        mean_fin_force=float(fin_total.mean()),
        peak_fin_force=float(np.abs(fin_total[after]).max()),
        mean_resistance=float(resistance.mean()),
        peak_resistance=float(resistance[after].max()),
        peak_stop_torque=float(stop[after].max()),
        startup_peak_fin_force=float(np.abs(fin_total[~after]).max(initial=0.0)),
        startup_peak_stop_torque=float(stop[~after].max(initial=0.0)),
        mean_stop_torque=float(stop[touching].mean()) if touching.any() else 0.0,
        mean_power=float(power.mean()),
        positive_work=work,
        cost_of_transport=cost_of_transport(work, distance),
        tracking_rms_deg=float(np.sqrt(np.mean(error**2))),
        tracking_max_deg=float(np.abs(error).max()),
        power_strokes=power_strokes,
        power_strokes_open=opened,
        recovery_strokes=recovery_strokes,
        recovery_strokes_folded=folded,
        power_open_share=min(open_shares, default=0.0),
        recovery_folded_share=min(folded_shares, default=0.0),
        recovery_mean_fin_angle_deg=(
            float(np.degrees(np.concatenate(recovery_angles).mean())) if recovery_angles
            else math.nan
        ),
        power_open_fraction=(float((np.concatenate(power_angles) >= open_at).mean())
                             if power_angles else math.nan),
        recovery_folded_fraction=recovery_folded_fraction(trace.time, trace.fin_angle, period,
                                                          config),
        depth_change=float(trace.z[-1] - trace.z[0]),
        lateral_drift=float(abs(trace.y[-1])),
        fin_force_spike_index=spike_index(steady_fin, h),
        fin_spikes_at_impacts=spikes_at_impacts(steady_fin, steady_stop, h),
        resistance_spike_index=spike_index(resistance[after], h),
        morison_resistance_spike_index=spike_index(-trace.hull_morison[after], h),
    )


# Claims ----------------------------------------------------------------------------
def check_claims(experiment: PaperExperiment, config: DuckConfig) -> list[Claim]:
    """The paper's conclusions, each decided on the runs of each drive.

    Per run: the fins reach the bar on every power stroke and the buffer on every
    recovery (the mechanism imitates the duck's foot), and stay there for
    ``STATE_SHARE`` of each stroke (the paper's Fig. 4: fully open / closed from the
    stroke's intermediate position on); the stops' torque spikes (peak after the first
    cycle >= ``IMPACT_RATIO`` × its mean while in contact); the fin force and the hull
    resistance (its drag) spike (:func:`spike_index` >= ``SPIKE_INDEX``), the fin force's
    spikes at the stop impacts (share >= ``IMPACT_SHARE``). Between t0 = 1 s and 2 s (if both
    were run): mean fin force, speed, |acceleration| and resistance all higher at 1 s,
    and the distance at least ``MARKED_RATIO`` times as large.
    """
    claims: list[Claim] = []
    drives = dict.fromkeys(run.drive for run in experiment.runs)
    for drive in drives:
        runs = [run for run in experiment.runs if run.drive == drive]
        for run in runs:
            m = run.metrics
            claims.append(Claim(
                "imitates_duck_foot",
                f"fins open to the bar on each power stroke and fold to the buffer on each "
                f"recovery (t0 = {run.period:g} s)",
                drive,
                m.power_strokes > 0 and m.recovery_strokes > 0
                and m.power_strokes_open == m.power_strokes
                and m.recovery_strokes_folded == m.recovery_strokes,
                f"opened to >= {math.degrees(config.stops.open_angle - OPEN_MARGIN):.0f}° on "
                f"{m.power_strokes_open}/{m.power_strokes} power strokes, folded to <= "
                f"{math.degrees(config.stops.buffer_angle + FOLD_MARGIN):.0f}° on "
                f"{m.recovery_strokes_folded}/{m.recovery_strokes} recoveries",
            ))
            claims.append(Claim(
                "fins_stay_open",
                f"the fins are fully open through the power stroke's latter part "
                f"(t0 = {run.period:g} s)",
                drive,
                m.power_open_share >= STATE_SHARE,
                f"open (>= {math.degrees(config.stops.open_angle - OPEN_MARGIN):.0f}°) for "
                f">= {100 * m.power_open_share:.0f} % of every power stroke (threshold "
                f"{100 * STATE_SHARE:.0f} %)",
            ))
            claims.append(Claim(
                "fins_stay_folded",
                f"the fins are fully folded through the recovery stroke's latter part "
                f"(t0 = {run.period:g} s)",
                drive,
                m.recovery_folded_share >= STATE_SHARE,
                f"folded (<= {math.degrees(config.stops.buffer_angle + FOLD_MARGIN):.0f}°) for "
                f">= {100 * m.recovery_folded_share:.0f} % of every recovery (threshold "
                f"{100 * STATE_SHARE:.0f} %); mean fin angle on the recovery "
                f"{m.recovery_mean_fin_angle_deg:.0f}°",
            ))
            ratio = m.peak_stop_torque / m.mean_stop_torque if m.mean_stop_torque > 0 else 0.0
            claims.append(Claim(
                "impact_spikes",
                f"the stop torque spikes when the fins strike the limit bar and buffer block "
                f"(t0 = {run.period:g} s)",
                drive,
                ratio >= IMPACT_RATIO,
                f"peak stop torque {m.peak_stop_torque:.3g} N·m = {ratio:.1f} × its mean in "
                f"contact {m.mean_stop_torque:.3g} N·m (threshold {IMPACT_RATIO:g}×)",
            ))
            claims.append(Claim(
                "fin_force_spikes",
                f"the fin force spikes when the fins strike the stops (t0 = {run.period:g} s)",
                drive,
                m.fin_force_spike_index >= SPIKE_INDEX and m.fin_spikes_at_impacts >= IMPACT_SHARE,
                f"spike index {m.fin_force_spike_index:.2f} (threshold {SPIKE_INDEX:g}); "
                f"{100 * m.fin_spikes_at_impacts:.0f} % of its spikes within "
                f"{1e3 * COINCIDENCE:.0f} ms of a stop impact "
                f"(threshold {100 * IMPACT_SHARE:.0f} %)",
            ))
            claims.append(Claim(
                "resistance_spikes",
                f"the hull resistance spikes when the fins strike the stops "
                f"(t0 = {run.period:g} s)",
                drive,
                m.resistance_spike_index >= SPIKE_INDEX,
                f"spike index of the hull drag {m.resistance_spike_index:.3f} (threshold "
                f"{SPIKE_INDEX:g}); of drag + added-mass reaction (eq. 5's whole force) "
                f"{m.morison_resistance_spike_index:.2f}",
            ))
        by_period = {run.period: run.metrics for run in runs}
        if 1.0 not in by_period or 2.0 not in by_period:
            continue
        fast, slow = by_period[1.0], by_period[2.0]
        for key, text, attr, unit in (
            ("higher_fin_force", "raising the frequency raises the mean fin force",
             "mean_fin_force", "N"),
            ("higher_speed", "raising the frequency raises the mean velocity",
             "mean_speed", "m/s"),
            ("higher_acceleration", "raising the frequency raises the mean acceleration "
             "(magnitude)", "mean_abs_acceleration", "m/s²"),
            ("higher_resistance", "raising the frequency raises the mean resistance",
             "mean_resistance", "N"),
        ):
            a, b = getattr(fast, attr), getattr(slow, attr)
            claims.append(Claim(key, text, drive, a > b,
                                f"t0 = 1 s: {a:.4g} {unit}; t0 = 2 s: {b:.4g} {unit}"))
        ratio = fast.distance / slow.distance if slow.distance > 0 else math.inf
        claims.append(Claim(
            "displacement_markedly_faster",
            "displacement grows markedly faster at t0 = 1 s",
            drive,
            ratio >= MARKED_RATIO,
            f"30-s distance {fast.distance:.4g} m vs {slow.distance:.4g} m = {ratio:.2f}× "
            f"(threshold {MARKED_RATIO:g}×)",
        ))
    return claims
