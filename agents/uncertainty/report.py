"""The uncertainty page: ``docs/uncertainty.md``, its plots and its raw results."""

from __future__ import annotations

import json
import platform
from pathlib import Path
from typing import Any

import numpy as np

from agents.uncertainty.study import (
    MIN_COT_DISTANCE,
    STUDIES,
    V1,
    Study,
    bands,
    claims,
    gait_ranking,
)


def _fmt(value: float, unit: str) -> str:
    if np.isinf(value):
        return "∞ (swam backwards)"
    return f"{100 * value:.1f} %" if unit == "share" else f"{value:.3g}"


def factor_table(study: Study = V1) -> str:
    lines = ["| coefficient | nominal | range | source |", "|---|---|---|---|"]
    base = study.base()
    for f in study.factors:
        lines.append(f"| {f.name} | {f.nominal_on(base):.4g} | {f.low:.4g} - {f.high:.4g} | "
                     f"{f.source} |")
    return "\n".join(lines)


def band_table(nominal: dict[str, float], results: list[dict[str, float]],
               study: Study = V1) -> str:
    spread = bands(results)
    lines = ["| output | nominal vehicle | 5 % | median | 95 % |", "|---|---|---|---|---|"]
    for key, unit in study.outputs:
        band = spread[key]
        lines.append(f"| {key} ({unit}) | {_fmt(nominal[key], unit)} | "
                     f"{_fmt(band['p_low'], unit)} | {_fmt(band['median'], unit)} | "
                     f"{_fmt(band['p_high'], unit)} |")
    return "\n".join(lines)


def morris_table(nominal: dict[str, float], indices: dict[str, dict[str, list[float]]],
                 top: int = 3, study: Study = V1) -> str:
    """Per output, its ``top`` factors by μ*, as % of the nominal vehicle's value."""
    lines = ["| output | largest effects: μ* (σ), % of the nominal value |", "|---|---|"]
    factors = study.factors
    for key, _unit in study.outputs:
        if key not in indices:
            lines.append(f"| {key} | none: in some sample the gait swam < "
                         f"{MIN_COT_DISTANCE:g} m, where a cost per metre says nothing |")
            continue
        mu, sigma = np.array(indices[key]["mu_star"]), np.array(indices[key]["sigma"])
        scale = 100.0 / abs(nominal[key])
        order = np.argsort(-mu)[:top]
        cells = ", ".join(f"{factors[i].name} {mu[i] * scale:.1f} ({sigma[i] * scale:.1f})"
                          for i in order)
        lines.append(f"| {key} | {cells} |")
    return "\n".join(lines)


def plot_bands(nominal: dict[str, float], results: list[dict[str, float]], path: Path,
               study: Study = V1) -> Path:
    """Each output's samples relative to the nominal vehicle (box: 5-95 %)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = [key for key, _ in study.outputs]
    # drawn within [-0.5, 3] x nominal: a gait that barely moves has a CoT 100s of times
    # its nominal one (and an infinite one when it swims backwards)
    data = [np.clip(np.array([row[k] for row in results]) / nominal[k], -0.5, 3.0)
            for k in keys]
    fig, ax = plt.subplots(figsize=(9, 4.8))
    ax.boxplot(data, whis=(5, 95), orientation="horizontal", tick_labels=keys)
    ax.axvline(1.0, color="k", lw=0.8, ls="--")
    ax.set_xlim(-0.6, 3.1)
    ax.set_xlabel("sample / nominal vehicle (box: quartiles, whiskers: 5-95 %, "
                  "clipped to -0.5...3)")
    ax.invert_yaxis()
    ax.set_title(f"{len(results)} Latin-hypercube vehicles")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_morris(nominal: dict[str, float], indices: dict[str, dict[str, list[float]]],
                path: Path, study: Study = V1) -> Path:
    """Morris μ* of every factor on every output, as % of the output's nominal value."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = [key for key, _ in study.outputs if key in indices]
    factors = study.factors
    grid = np.array([np.array(indices[k]["mu_star"]) * 100.0 / abs(nominal[k])
                     for k in keys])
    fig, ax = plt.subplots(figsize=(10, 5.2))
    image = ax.imshow(grid, cmap="viridis", aspect="auto")
    ax.set_xticks(range(len(factors)), [f.name for f in factors], rotation=35, ha="right")
    ax.set_yticks(range(len(keys)), keys)
    for (i, j), value in np.ndenumerate(grid):
        ax.text(j, i, f"{value:.0f}", ha="center", va="center",
                color="w" if value < grid.max() / 2 else "k", fontsize=8)
    fig.colorbar(image, ax=ax, label="Morris μ*, % of the nominal value")
    ax.set_title("which coefficient moves which number (across its whole range)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def rewrite_report(out: str | Path, study: Study = V1) -> Path:
    """Write the page and plots again from ``out/<page>/results.json`` (no runs)."""
    raw = json.loads((Path(out) / study.page / "results.json").read_text())
    return write_report(out, raw["command"], raw["nominal"],
                        np.array(raw["lhs"]["design"]), raw["lhs"]["results"],
                        np.array(raw["morris"]["design"]), raw["morris"]["results"],
                        raw["morris"]["indices"], raw["settings"],
                        STUDIES[raw.get("vehicle", "v1")])


def write_report(out: str | Path, command: str, nominal: dict[str, float],
                 lhs_design: np.ndarray, lhs_results: list[dict[str, float]],
                 morris_design: np.ndarray, morris_results: list[dict[str, float]],
                 indices: dict[str, Any], settings: dict[str, Any],
                 study: Study = V1) -> Path:
    """Write ``out/<page>.md``, ``out/<page>/{bands,morris}.png`` and
    ``out/<page>/results.json`` (designs, every sample's outputs, indices); ``<page>``
    the study's (``uncertainty`` for v1's vehicle, ``uncertainty_v2`` for v2's)."""
    out = Path(out)
    folder = out / study.page
    folder.mkdir(parents=True, exist_ok=True)
    plot_bands(nominal, lhs_results, folder / "bands.png", study)
    plot_morris(nominal, indices, folder / "morris.png", study)
    counted = claims(lhs_results, nominal, study)
    samples = counted.pop("samples")
    ranking = gait_ranking([nominal], study)[0]
    base = study.base()
    vehicle = next(name for name, known in STUDIES.items() if known is study)
    (folder / "results.json").write_text(json.dumps({
        "command": command, "settings": settings, "nominal": nominal, "vehicle": vehicle,
        "factors": [{"name": f.name, "fields": f.fields, "low": f.low, "high": f.high,
                     "nominal": f.nominal_on(base), "source": f.source}
                    for f in study.factors],
        "lhs": {"design": lhs_design.tolist(), "results": lhs_results},
        "morris": {"design": morris_design.tolist(), "results": morris_results,
                   "indices": indices},
        "claims": counted, "python": platform.python_version(),
        # the bands as the page shows them (docs/validation.md embeds this table)
        "band_table": band_table(nominal, lhs_results, study)}, indent=1))
    claim_lines = "\n".join(f"- {name}: **{count} of {samples}** samples"
                            for name, count in counted.items())
    title = "" if study is V1 else f" (DuckSwim-v{study.version})"
    page = f"""# Uncertainty bands on the headline numbers{title}

How far the headline numbers move when the fin model's coefficients are as uncertain as
the literature leaves them. Written by `{command}` (every design in one native vector
env, a sub-env per sample, each equal to the single env of its vehicle to the last digit;
the kernel on {settings.get('threads') or 'all available'} threads; {samples}
Latin-hypercube samples, seed {settings['seed']}, for the bands;
{len(morris_results)} Morris samples, {settings['trajectories']} trajectories of
{len(study.factors) + 1}, for the sensitivities; `agents.uncertainty`).

Each sample is one vehicle: the default vehicle with every coefficient below drawn from
its range, each range uniform. On each, the env's own code runs the paper's drive
φ = 60° sin(2πt/t0) at t0 = 1 and 2 s (driven through the servo, no reset noise: the
30-s distance and the share of recovery time a fin pair is folded, ≤ buffer + 5°) and
each committed gait for one seeded 30-s episode (distance and electrical cost of
transport). The gaits were trained on the nominal vehicle and are not retrained: the
bands say how far a gait's figures carry to a vehicle whose coefficients differ, which
is what a built vehicle is.

## The coefficients and their ranges

{factor_table(study)}

{study.not_sampled}

## Bands (5-95 % over the samples)

{band_table(nominal, lhs_results, study)}

![bands]({study.page}/bands.png)

## The claims, sample by sample

{claim_lines}

(The nominal vehicle ranks them {ranking}.)

## Which coefficient moves which number (Morris, SALib)

μ*: the mean absolute change of an output when one coefficient moves across its whole
range with the others held (Morris's elementary effects, {settings['levels']} levels),
here as % of the nominal vehicle's value; σ: how much that change depends on the others
(interaction, curvature).

{morris_table(nominal, indices, study=study)}

![morris]({study.page}/morris.png)

Every figure on this page is in `{study.page}/results.json` (the designs, each sample's
outputs, the indices with their confidence intervals).
"""
    path = out / f"{study.page}.md"
    path.write_text(page)
    return path
