"""Aggregate a multi-seed training benchmark with rliable: IQM and 95 % stratified-bootstrap
confidence intervals, performance profiles, learning curves with bands.

Reads the folder :func:`agents.benchmark.runs.run_benchmark` writes (``runs.json`` and one
``raw/<run>.csv`` per run) and writes ``summary.json``, ``summary.md``,
``learning_curves.png`` (the task's metric against env steps and against wall seconds) and
``performance_profile.png``. With 5 seeds, the IQM is the mean of the middle three.
"""

from __future__ import annotations

import csv
import json
import math
import warnings
from collections import defaultdict
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

BOOTSTRAP_REPS = 2000  # rliable's default for profiles; enough for a 95 % CI of 5 runs
BOOTSTRAP_SEED = 0  # the CIs are reproducible (see seeded_bootstrap)


@contextmanager
def seeded_bootstrap():
    """Around an rliable call: its stratified bootstrap draws its indices from NumPy's
    global RNG (``np.random.choice``) whatever ``random_state`` it is given, so the global
    RNG is seeded with :data:`BOOTSTRAP_SEED` for the call and the caller's state put
    back after it; arch's notice about rliable's RandomState is silenced. Yields the
    ``random_state`` to pass."""
    # the legacy global RNG is the one rliable draws from
    state = np.random.get_state()  # noqa: NPY002
    np.random.seed(BOOTSTRAP_SEED)  # noqa: NPY002
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)
            yield np.random.RandomState(BOOTSTRAP_SEED)
    finally:
        np.random.set_state(state)  # noqa: NPY002


def read_runs(folder: str | Path) -> list[dict[str, Any]]:
    """The runs of a benchmark folder, each with its evaluation rows under ``"rows"``
    (``env_steps``, ``wall_s``, ``return``, ``metric``; floats)."""
    folder = Path(folder)
    runs = json.loads((folder / "runs.json").read_text())["runs"]
    for run in runs:
        with open(folder / run["raw_csv"], newline="") as handle:
            run["rows"] = [{key: float(value) for key, value in row.items()}
                           for row in csv.DictReader(handle)]
        if not run["rows"]:
            raise ValueError(f"{run['raw_csv']}: no evaluation rows")
    return runs


def group_key(run: dict[str, Any]) -> str:
    """``"<label> on <env>"``: the runs of one setting on one env, over seeds."""
    return f"{run['label']} on {run['env_id'].split('/')[-1]}"


def grouped(runs: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """The runs by :func:`group_key`, in their order."""
    groups: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for run in runs:
        groups[group_key(run)].append(run)
    return groups


def interval_estimate(scores: np.ndarray) -> tuple[float, float, float]:
    """IQM of ``scores`` (runs,) and its 95 % stratified-bootstrap CI (rliable)."""
    from rliable import library as rly
    from rliable import metrics

    with seeded_bootstrap() as random_state:
        point, interval = rly.get_interval_estimates(
            {"x": np.asarray(scores, dtype=float).reshape(-1, 1)},
            lambda matrix: np.array([metrics.aggregate_iqm(matrix)]),
            reps=BOOTSTRAP_REPS, random_state=random_state)
    return float(point["x"][0]), float(interval["x"][0, 0]), float(interval["x"][1, 0])


def curve_grid(runs: list[dict[str, Any]], axis: str, points: int = 50) -> np.ndarray:
    """A common grid over ``axis`` (``env_steps`` or ``wall_s``) up to the shortest run's
    end, so every run has a value at every grid point."""
    end = min(run["rows"][-1][axis] for run in runs)
    start = max(run["rows"][0][axis] for run in runs)
    return np.linspace(start, end, points) if end > start else np.array([end])


def curves_on(runs: list[dict[str, Any]], axis: str, grid: np.ndarray) -> np.ndarray:
    """(runs, 1, points): each run's metric interpolated on ``grid`` (rliable's layout:
    runs × tasks × points)."""
    values = [np.interp(grid, [row[axis] for row in run["rows"]],
                        [row["metric"] for row in run["rows"]]) for run in runs]
    return np.asarray(values)[:, None, :]


def first_reaching(rows: list[dict[str, float]], threshold: float) -> dict[str, float] | None:
    """The first evaluation row whose metric reaches ``threshold``; None if none does."""
    return next((row for row in rows if row["metric"] >= threshold), None)


def return_at(runs: list[dict[str, Any]], metric: float) -> dict[str, float]:
    """The episode return at ``metric``, from a least-squares line through every
    evaluation's (metric, return) of ``runs`` (the forward reward is proportional to the
    distance; the control cost adds a small offset): the basis of an env's
    ``reward_threshold``. Also the line's slope, offset and largest residual."""
    metrics = np.array([row["metric"] for run in runs for row in run["rows"]])
    returns = np.array([row["return"] for run in runs for row in run["rows"]])
    if len(metrics) < 2 or np.ptp(metrics) == 0:
        return {"value": math.nan, "slope": math.nan, "offset": math.nan,
                "max_residual": math.nan, "points": int(len(metrics))}
    slope, offset = np.polyfit(metrics, returns, 1)
    residual = float(np.max(np.abs(slope * metrics + offset - returns)))
    return {"value": float(slope * metric + offset), "slope": float(slope),
            "offset": float(offset), "max_residual": residual, "points": int(len(metrics))}


def _median_range(values: list[float]) -> dict[str, float]:
    finite = [v for v in values if v is not None and math.isfinite(v)]
    if not finite:
        return {"median": math.nan, "min": math.nan, "max": math.nan, "n": 0}
    return {"median": float(np.median(finite)), "min": float(min(finite)),
            "max": float(max(finite)), "n": len(finite)}


def summarize(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Per group (setting × env): IQM [CI] of the final and best metric, and the median and
    range of steps and wall seconds to the threshold, of env steps/s, and how many seeds
    reached it."""
    groups = grouped(runs)
    summary = {}
    for key, members in groups.items():
        threshold = members[0]["threshold"]
        finals = np.array([run["final"]["metric"] for run in members])
        hits = [first_reaching(run["rows"], threshold) for run in members]
        iqm, low, high = interval_estimate(finals)
        summary[key] = {
            "label": members[0]["label"], "env_id": members[0]["env_id"],
            "metric": members[0]["metric"], "threshold": threshold,
            "return_at_threshold": return_at(members, threshold),
            "seeds": [run["seed"] for run in members],
            "final_metric": {"iqm": iqm, "ci95": [low, high],
                             **_median_range(list(finals))},
            "reached": sum(hit is not None for hit in hits),
            "steps_to_threshold": _median_range(
                [hit["env_steps"] if hit else None for hit in hits]),
            "wall_s_to_threshold": _median_range(
                [hit["wall_s"] if hit else None for hit in hits]),
            "env_steps_per_s": _median_range([run["env_steps_per_s"] for run in members]),
            "per_seed": [{"seed": run["seed"], "final": run["final"], "last": run.get("last"),
                          "steps_to_threshold": hit["env_steps"] if hit else None,
                          "wall_s_to_threshold": hit["wall_s"] if hit else None,
                          "env_steps_per_s": run["env_steps_per_s"]}
                         for run, hit in zip(members, hits, strict=True)],
        }
    return summary


def iqm_per_point(scores: np.ndarray) -> np.ndarray:
    """rliable's IQM (``metrics.aggregate_iqm``: the 25 %-trimmed mean over runs × tasks) at
    every point of (runs, tasks, points) scores, in one vectorized call."""
    from scipy import stats

    return stats.trim_mean(scores.reshape(-1, scores.shape[-1]), proportiontocut=0.25, axis=0)


def plot_learning_curves(runs: list[dict[str, Any]], path: str | Path) -> Path:
    """The metric's IQM over seeds with its 95 % CI band, against env steps and against
    wall seconds, one line per group."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from rliable import library as rly

    groups = grouped(runs)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for ax, axis, label in ((axes[0], "env_steps", "env steps"),
                            (axes[1], "wall_s", "wall time (s)")):
        for key, members in groups.items():
            grid = curve_grid(members, axis)
            scores = curves_on(members, axis, grid)
            with seeded_bootstrap() as random_state:
                point, interval = rly.get_interval_estimates(
                    {key: scores}, iqm_per_point, reps=BOOTSTRAP_REPS,
                    random_state=random_state)
            (line,) = ax.plot(grid, point[key], label=f"{key} ({len(members)} seeds)")
            ax.fill_between(grid, interval[key][0], interval[key][1], alpha=0.2,
                            color=line.get_color())
        threshold = runs[0]["threshold"]
        ax.axhline(threshold, color="k", ls="--", lw=0.8,
                   label=f"threshold {threshold:g} {runs[0]['metric_unit']}")
        ax.set_xlabel(label)
        ax.set_ylabel(f"{runs[0]['metric']} ({runs[0]['metric_unit']}), IQM and 95 % CI")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_performance_profile(runs: list[dict[str, Any]], path: str | Path) -> Path:
    """Fraction of runs whose final metric exceeds τ, with 95 % CI bands (rliable)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from rliable import library as rly
    from rliable import plot_utils

    finals = {key: [run["final"]["metric"] for run in members]
              for key, members in grouped(runs).items()}
    scores = {key: np.asarray(values, dtype=float).reshape(-1, 1)
              for key, values in finals.items()}
    top = max(max(values) for values in finals.values())
    taus = np.linspace(min(0.0, min(min(v) for v in finals.values())), top * 1.05, 101)
    with seeded_bootstrap():
        profiles, cis = rly.create_performance_profile(scores, taus, reps=BOOTSTRAP_REPS)
    from matplotlib.lines import Line2D

    palette = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    colors = {key: palette[i % len(palette)] for i, key in enumerate(profiles)}
    fig, ax = plt.subplots(figsize=(7, 4.5))
    plot_utils.plot_performance_profiles(profiles, taus, performance_profile_cis=cis, ax=ax,
                                         colors=colors,
                                         xlabel=f"final {runs[0]['metric']} τ "
                                                f"({runs[0]['metric_unit']})",
                                         ylabel="fraction of runs above τ")
    # one handle per setting (plot_performance_profiles draws a line and a band each)
    ax.legend([Line2D([0], [0], color=colors[key]) for key in profiles], list(profiles),
              fontsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _fmt_range(stat: dict[str, float], digits: int = 0) -> str:
    if not stat["n"]:
        return "none"
    return (f"{stat['median']:,.{digits}f} ({stat['min']:,.{digits}f}-"
            f"{stat['max']:,.{digits}f})")


def _fmt_or_dash(value: float | None, digits: int = 0) -> str:
    return "-" if value is None else f"{value:,.{digits}f}"


def markdown(summary: dict[str, Any], index: dict[str, Any]) -> str:
    """The benchmark's table: one row per setting × env, and the machine it ran on."""
    envs = sorted({run["env_id"].split("/")[-1] for run in index["runs"]})
    lines = [
        f"# Multi-seed training benchmark (`duck-benchmark`): {', '.join(envs)}", "",
        "| setting | env | seeds | final 30-s distance (m): IQM [95 % CI] | median (range) "
        "| reached the threshold | env steps to it: median (range) | wall s to it: median "
        "(range) | env steps/s: median (range) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for item in summary.values():
        final = item["final_metric"]
        lines.append(
            f"| {item['label']} | {item['env_id'].split('/')[-1]} | {len(item['seeds'])} | "
            f"{final['iqm']:.2f} [{final['ci95'][0]:.2f}, {final['ci95'][1]:.2f}] | "
            f"{_fmt_range(final, 2)} | {item['reached']}/{len(item['seeds'])} | "
            f"{_fmt_range(item['steps_to_threshold'])} | "
            f"{_fmt_range(item['wall_s_to_threshold'], 1)} | "
            f"{_fmt_range(item['env_steps_per_s'])} |")
    lines += ["", "Per seed (the delivered gait, i.e. the best evaluation's policy, over the "
              "seeded final episodes; `last`: the policy at the end of the budget):", "",
              "| setting | seed | distance (m) | last (m) | depth change (m) | lateral drift (m) "
              "| steps to threshold | wall s to threshold | env steps/s |",
              "|---|---|---|---|---|---|---|---|---|"]
    for item in summary.values():
        for run in item["per_seed"]:
            final, last = run["final"], run.get("last") or {"metric": math.nan}
            lines.append(
                f"| {item['label']} | {run['seed']} | {final['metric']:.2f} | "
                f"{last['metric']:.2f} | {final['depth_change']:+.2f} | "
                f"{final['lateral_drift']:+.2f} | {_fmt_or_dash(run['steps_to_threshold'])} | "
                f"{_fmt_or_dash(run['wall_s_to_threshold'], 1)} | "
                f"{_fmt_or_dash(run['env_steps_per_s'])} |")
    if index.get("baselines"):
        lines += ["", "Open-loop baselines (no learning, no feedback), scored as the gaits are:",
                  "", "| baseline | env | distance (m) | min (m) | depth change (m) "
                  "| lateral drift (m) |", "|---|---|---|---|---|---|"]
        for row in index["baselines"]:
            final = row["final"]
            lines.append(
                f"| {row['label']} | {row['env_id'].split('/')[-1]} | {final['metric']:.2f} | "
                f"{final['distance_min']:.2f} | {final['depth_change']:+.2f} | "
                f"{final['lateral_drift']:+.2f} |")
    machine, versions = index.get("machine", {}), index.get("versions", {})
    thresholds = ", ".join(f"{env_id.split('/')[-1]} {threshold:.3f} m" for env_id, threshold
                           in sorted({run["env_id"]: run["threshold"]
                                      for run in index["runs"]}.items()))
    lines += ["", f"Machine: {machine.get('cpu')}, {machine.get('available_cpus')} CPUs, "
              f"torch threads per run {machine.get('torch_threads')}; "
              + ", ".join(f"{k} {v}" for k, v in versions.items()),
              f"Threshold: 1.5 × the paper's drive at t0 = 1 s on each env's vehicle "
              f"({thresholds}). "
              "Wall seconds count from the start of learning (after imports and set-up), "
              "evaluations included."]
    return "\n".join(lines) + "\n"


def aggregate(folder: str | Path) -> dict[str, Any]:
    """Write ``summary.json``, ``summary.md`` and the two plots into ``folder``."""
    folder = Path(folder)
    index = json.loads((folder / "runs.json").read_text())
    runs = read_runs(folder)
    summary = summarize(runs)
    (folder / "summary.json").write_text(json.dumps(summary, indent=1))
    (folder / "summary.md").write_text(markdown(summary, index))
    plot_learning_curves(runs, folder / "learning_curves.png")
    plot_performance_profile(runs, folder / "performance_profile.png")
    return summary
