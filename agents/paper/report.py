"""The summary of the paper's experiment as a Markdown report and a JSON document."""

from __future__ import annotations

import json
import math
from typing import Any

from agents.paper.experiment import (
    COINCIDENCE,
    FOLD_MARGIN,
    IMPACT_RATIO,
    IMPACT_SHARE,
    MARKED_RATIO,
    OPEN_MARGIN,
    SPIKE_INDEX,
    SPIKE_WINDOW,
    STATE_SHARE,
    PaperExperiment,
)

# (header, RunMetrics attribute, format)
COLUMNS = (
    ("30-s distance (m)", "distance", ".4g"),
    ("mean speed (m/s)", "mean_speed", ".4g"),
    ("mean fin force (N)", "mean_fin_force", ".4g"),
    ("peak fin force (N)", "peak_fin_force", ".3g"),
    ("mean resistance (N)", "mean_resistance", ".3g"),
    ("peak stop torque (N·m)", "peak_stop_torque", ".3g"),
    ("mean power (W)", "mean_power", ".4g"),
    ("cost of transport (J/m)", "cost_of_transport", ".4g"),
    ("shaft tracking RMS (°)", "tracking_rms_deg", ".2g"),
    ("fins open, share of power strokes", "power_open_fraction", ".1%"),
    ("fins folded, share of recoveries", "recovery_folded_fraction", ".1%"),
    ("depth change (m)", "depth_change", "+.3f"),
)


def markdown_report(experiment: PaperExperiment) -> str:
    """Runs table, prescribed-vs-torque agreement and the paper's claims, as Markdown."""
    lines = [
        f"# The paper's experiment: φ = {experiment.amplitude_deg:g}° sin(2πt/t0), "
        f"{experiment.seconds:g} s",
        "",
        "Fin force: both fin pairs, along the hull axis (thrust > 0). Resistance: the hull's "
        "axial Morison drag, positive against forward motion. Peaks are after the first "
        "cycle (the first stroke starts from rest; its peaks are in the JSON as "
        "`startup_peak_*`). Stop torque: limit bar or buffer block on one fin pair. Power "
        "and cost of transport (positive shaft work / distance): both shafts.",
        "",
        "| t0 (s) | drive | " + " | ".join(header for header, *_ in COLUMNS) + " |",
        "|" + "---|" * (len(COLUMNS) + 2),
    ]
    for run in experiment.runs:
        values = [format(getattr(run.metrics, attr), fmt) for _, attr, fmt in COLUMNS]
        lines.append(f"| {run.period:g} | {run.drive} | " + " | ".join(values) + " |")
    periods = sorted({run.period for run in experiment.runs}, reverse=True)
    drives = {run.drive for run in experiment.runs}
    if {"prescribed", "torque"} <= drives:
        lines += ["", "30-s distance, torque-driven vs prescribed: " + "; ".join(
            f"t0 = {p:g} s: {100 * experiment.distance_agreement(p):.1f} % apart"
            for p in periods) + "."]
    lines += [
        "",
        "## The paper's claims",
        "",
        f"Thresholds: fins 'open' at ≥ bar − {_deg(OPEN_MARGIN)}°, 'fold' at ≤ buffer + "
        f"{_deg(FOLD_MARGIN)}°, on every stroke after the first cycle, and 'stay' so for ≥ "
        f"{100 * STATE_SHARE:.0f} % of every stroke; 'spikes': peak stop "
        f"torque ≥ {IMPACT_RATIO:g} × its mean in contact; a signal 'spikes' if it departs "
        f"from its {1e3 * SPIKE_WINDOW:.0f}-ms running median by ≥ {SPIKE_INDEX:g} × its "
        f"1-99 % range (spike index), 'at the stops' if ≥ {100 * IMPACT_SHARE:.0f} % of its "
        f"spikes lie within {1e3 * COINCIDENCE:.0f} ms of a stop-torque spike; 'markedly': "
        f"distance ratio ≥ {MARKED_RATIO:g}.",
        "",
        "| claim | drive | holds | evidence |",
        "|---|---|---|---|",
    ]
    for claim in experiment.claims:
        mark = "yes" if claim.holds else "**no**"
        lines.append(f"| {claim.text} | {claim.drive} | {mark} | {claim.evidence} |")
    return "\n".join(lines) + "\n"


def json_report(experiment: PaperExperiment) -> dict[str, Any]:
    """The same content as a JSON-serializable dict."""
    periods = sorted({run.period for run in experiment.runs}, reverse=True)
    drives = {run.drive for run in experiment.runs}
    return {
        "amplitude_deg": experiment.amplitude_deg,
        "seconds": experiment.seconds,
        "runs": [{"drive": run.drive, "period_s": run.period, **run.metrics.as_dict()}
                 for run in experiment.runs],
        "distance_agreement": (
            {f"{p:g}": experiment.distance_agreement(p) for p in periods}
            if {"prescribed", "torque"} <= drives else {}
        ),
        "claims": [claim.as_dict() for claim in experiment.claims],
        "all_claims_hold": all(claim.holds for claim in experiment.claims),
    }


def json_text(experiment: PaperExperiment) -> str:
    return json.dumps(json_report(experiment), indent=2, ensure_ascii=False)


def _deg(angle: float) -> str:
    return f"{math.degrees(angle):.0f}"
