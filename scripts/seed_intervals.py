"""IQM and 95 % stratified-bootstrap CIs (rliable) over the seeds of the committed
multi-seed runs that `duck-benchmark` does not train: the energy preset and the task-gait
chains.

    python scripts/seed_intervals.py

Reads ``docs/energy_task/preset_energy/seed<k>/results.json`` (each seed's 10-episode
comparison: 30-s distance and electrical cost of transport), ``docs/task_gaits/heading/
runs.json`` and ``docs/task_gaits/waypoint/seed<k>.json`` (each seed's successes in 20
episodes; the waypoint's picked gait where a selection was run) and prints one Markdown
row per figure: IQM [95 % CI], median and range, and how many seeds meet the issue's bar.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from agents.benchmark.aggregate import interval_estimate

DOCS = Path(__file__).resolve().parents[1] / "docs"


def energy_figures() -> dict[str, list[float]]:
    """Per seed, the energy preset's delivered gait: distance (m) and electrical CoT (J/m)."""
    figures: dict[str, list[float]] = {"distance": [], "cot": []}
    for path in sorted((DOCS / "energy_task" / "preset_energy").glob("seed*/results.json")):
        gait = json.loads(path.read_text())["policies"][0]["stats"]
        figures["distance"].append(gait["distance"]["mean"])
        figures["cot"].append(gait["electrical_cost_of_transport"]["mean"])
    return figures


def task_successes(paths: list[Path]) -> list[int]:
    """Per seed, the gait's successes (the selected gait's where there is one)."""
    runs = [run for path in paths for run in json.loads(path.read_text())["runs"]]
    return [run.get("selection", run)["successes"] for run in sorted(runs,
                                                                      key=lambda r: r["seed"])]


def row(label: str, values: list[float], unit: str, passed: str, digits: int = 2) -> str:
    """One Markdown row: IQM [95 % CI] (``unit``), median (range), the seeds at the bar."""
    iqm, low, high = interval_estimate(np.asarray(values))
    unit = f" {unit}" if unit else ""
    return (f"| {label} | {len(values)} | {iqm:.2f} [{low:.2f}, {high:.2f}]{unit} | "
            f"{np.median(values):.{digits}f} ({min(values):.{digits}f}-"
            f"{max(values):.{digits}f}) | {passed} |")


def main() -> str:
    """Print the table and return it."""
    energy = energy_figures()
    goal = sum(d >= 9.0 and c <= 6.5 for d, c in zip(energy["distance"], energy["cot"],
                                                        strict=True))
    heading = task_successes([DOCS / "task_gaits" / "heading" / "runs.json"])
    waypoint = task_successes(sorted((DOCS / "task_gaits" / "waypoint").glob("seed*.json")))
    lines = ["| figure | seeds | IQM [95 % CI] | median (range) | seeds at the bar |",
             "|---|---|---|---|---|",
             row("energy preset: 30-s distance", energy["distance"], "m",
                 f"{goal} of {len(energy['cot'])} at ≥ 9 m and ≤ 6.5 J/m"),
             row("energy preset: electrical CoT", energy["cot"], "J/m", "(the same)"),
             row("DuckHeading-v1: held, of 20", heading, "",
                 f"{sum(k >= 18 for k in heading)} of {len(heading)} at ≥ 18", digits=0),
             row("DuckWaypoint-v1: reached, of 20", waypoint, "",
                 f"{sum(k >= 18 for k in waypoint)} of {len(waypoint)} at ≥ 18", digits=0)]
    table = "\n".join(lines)
    print(table)
    return table


if __name__ == "__main__":
    main()
