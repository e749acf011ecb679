"""Figures of the paper's experiment (its Figs. 5-8, in its spirit), with matplotlib.

``plot_run`` draws one run: shaft angle (the paper's Fig. 5/7), then the hull's
displacement, velocity and acceleration, the fin opening angle, the fins' hydrodynamic
force, the hull's resistance and the stop torques, on a shared time axis (the paper's
Fig. 6/8). ``plot_comparison`` sets t0 = 2 s against 1 s.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; no display needed

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from agents.paper.experiment import PaperExperiment, PaperRun  # noqa: E402
from duck_env.vehicle.config import DuckConfig  # noqa: E402

PERIOD_COLOURS = {2.0: "tab:blue", 1.0: "tab:red"}
DRIVE_STYLES = {"prescribed": "-", "torque": "--"}
DRIVE_LABELS = {"prescribed": "prescribed φ(t) (rig)", "torque": "torque + PD policy (env)"}


def plot_run(run: PaperRun, path: Path, config: DuckConfig | None = None, dpi: int = 100) -> Path:
    """One run as eight stacked panels against time; written to ``path`` (PNG)."""
    config = DuckConfig() if config is None else config
    tr, m = run.trace, run.metrics
    t = tr.time
    fig, axes = plt.subplots(8, 1, figsize=(9, 15), sharex=True)
    fig.suptitle(
        f"φ = 60° sin(2πt/{run.period:g} s), {DRIVE_LABELS[run.drive]}: "
        f"{m.distance:.3f} m in {m.duration:g} s, mean {100 * m.mean_speed:.2f} cm/s",
        fontsize=11,
    )
    ax = axes[0]
    ax.plot(t, np.degrees(tr.shaft_reference[:, 0]), color="0.6", lw=2.5, label="φ(t) commanded")
    ax.plot(t, np.degrees(tr.shaft_angle[:, 0]), color="k", lw=0.8, label="shaft angle (left)")
    ax.set_ylabel("shaft angle\nφ (°)")
    ax.legend(loc="upper right", fontsize=8, ncol=2)
    axes[1].plot(t, tr.x, color="tab:green")
    axes[1].set_ylabel("displacement\nx (m)")
    axes[2].plot(t, 100 * tr.x_velocity, color="tab:green", lw=0.8)
    axes[2].axhline(100 * m.mean_speed, color="k", ls=":", lw=1, label="mean")
    axes[2].set_ylabel("velocity\n(cm/s)")
    axes[2].legend(loc="upper right", fontsize=8)
    axes[3].plot(t, tr.x_acceleration, color="tab:green", lw=0.6)
    axes[3].set_ylabel("acceleration\n(m/s²)")
    ax = axes[4]
    ax.plot(t, np.degrees(tr.fin_angle[:, 0]), color="tab:orange", lw=0.8)
    for angle, name in ((config.stops.open_angle, "limit bar"),
                        (config.stops.buffer_angle, "buffer block")):
        ax.axhline(math.degrees(angle), color="0.4", ls=":", lw=1)
        ax.text(t[-1], math.degrees(angle), f" {name}", va="center", fontsize=7)
    ax.set_ylabel("fin opening\nθ (°)")
    fin = tr.fin_force.sum(axis=1)
    _spiky(axes[5], t, fin, "tab:purple", m.mean_fin_force)
    axes[5].set_ylabel("fin force,\nboth pairs (N)")
    _spiky(axes[6], t, -tr.hull_drag, "tab:brown", m.mean_resistance, scale=1e3)
    axes[6].set_ylabel("hull resistance\n(mN)")
    ax = axes[7]
    ax.plot(t, tr.bar_torque[:, 0], color="tab:red", lw=0.7, label="limit bar")
    ax.plot(t, tr.buffer_torque[:, 0], color="tab:blue", lw=0.7, label="buffer block")
    ax.set_ylabel("stop torque,\nleft pair (N·m)")
    ax.legend(loc="upper right", fontsize=8, ncol=2)
    ax.set_xlabel("time t (s)")
    ax.set_xlim(0, t[-1])
    recovery = np.gradient(tr.shaft_reference[:, 0], t) < 0  # foot swinging forward
    edges = np.flatnonzero(np.diff(recovery.astype(int))) + 1
    bounds = np.r_[0, edges, len(t)]
    for ax in axes:
        ax.grid(alpha=0.3)
        for start, stop in zip(bounds[:-1], bounds[1:], strict=True):
            if recovery[start]:
                ax.axvspan(t[start], t[stop - 1], color="0.85", alpha=0.5, lw=0)
    axes[0].text(0.005, 0.04, "shaded: recovery strokes (φ̇ < 0)", transform=axes[0].transAxes,
                 fontsize=7)
    fig.align_ylabels(axes)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def _spiky(ax: plt.Axes, t: np.ndarray, y: np.ndarray, colour: str, mean: float,
           scale: float = 1.0) -> None:
    """Plot a signal whose impact spikes dwarf the rest: full trace, y-range clipped to
    the 0.5-99.5 % band (widened), and the true extremes written on the panel."""
    y = y * scale
    ax.plot(t, y, color=colour, lw=0.6)
    ax.axhline(mean * scale, color="k", ls=":", lw=1, label=f"mean {mean * scale:.3g}")
    low, high = np.percentile(y, [0.5, 99.5])
    pad = 0.3 * (high - low)
    ax.set_ylim(low - pad, high + pad)
    if y.max() > high + pad or y.min() < low - pad:
        ax.text(0.005, 0.95, f"clipped: spikes reach {y.min():.3g} … {y.max():.3g}",
                transform=ax.transAxes, va="top", fontsize=7)
    ax.legend(loc="upper right", fontsize=8)


def plot_comparison(experiment: PaperExperiment, path: Path, dpi: int = 100) -> Path:
    """t0 = 2 s vs 1 s: distance over time, and mean speed, fin force and resistance bars."""
    fig = plt.figure(figsize=(12, 4.8))
    grid = fig.add_gridspec(1, 4, width_ratios=[2.2, 1, 1, 1])
    ax = fig.add_subplot(grid[0])
    for run in experiment.runs:
        ax.plot(run.trace.time, run.trace.x, DRIVE_STYLES[run.drive],
                color=PERIOD_COLOURS.get(run.period, "k"), lw=1.2,
                label=f"t0 = {run.period:g} s, {run.drive}")
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("displacement x (m)")
    ax.set_title("distance over time")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    drives = list(dict.fromkeys(run.drive for run in experiment.runs))
    periods = sorted({run.period for run in experiment.runs}, reverse=True)
    width = 0.8 / len(drives)
    for i, (attr, title, scale) in enumerate((
        ("mean_speed", "mean speed (cm/s)", 100.0),
        ("mean_fin_force", "mean fin force (mN)", 1e3),
        ("mean_resistance", "mean hull resistance (mN)", 1e3),
    )):
        ax = fig.add_subplot(grid[i + 1])
        for j, drive in enumerate(drives):
            values = [scale * getattr(experiment.run(drive, p).metrics, attr) for p in periods]
            x = np.arange(len(periods)) + (j - (len(drives) - 1) / 2) * width
            bars = ax.bar(x, values, width, color=[PERIOD_COLOURS.get(p, "k") for p in periods],
                          alpha=1.0 if drive == "prescribed" else 0.5,
                          hatch=None if drive == "prescribed" else "//", edgecolor="k",
                          label=drive)
            ax.bar_label(bars, fmt="%.3g", fontsize=7)
        ax.set_xticks(np.arange(len(periods)), [f"t0 = {p:g} s" for p in periods])
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3, axis="y")
        if i == 0:
            ax.legend(fontsize=8, loc="upper left")
    fig.suptitle(f"φ = {experiment.amplitude_deg:g}° sin(2πt/t0), {experiment.seconds:g} s: "
                 "solid = shafts prescribed, hatched/dashed = torque-driven")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
