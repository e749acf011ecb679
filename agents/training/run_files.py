"""The files of a training run: its config, evaluation log, checkpoints and policy folders.

A run folder holds ``config.yaml`` (the resolved settings), ``eval_log.csv`` (one row per
evaluation), ``checkpoints/`` (model and VecNormalize statistics together) and policy
folders (``best/``, ``final/``; ``model.zip`` + ``vecnormalize.pkl`` + ``config.yaml``, what
:func:`agents.load_policy` reads).
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import re
import warnings
import zipfile
from dataclasses import fields, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agents.policies.safe_policy import save_safe

CONFIG_FILE = "config.yaml"
MODEL_FILE = "model.zip"
VECNORM_FILE = "vecnormalize.pkl"
EVAL_LOG = "eval_log.csv"
# every evaluation row has these (finite: a row without them is torn) ...
EVAL_LOG_REQUIRED = (
    "timesteps", "mean_return", "std_return", "mean_distance", "std_distance", "wall_s",
)
# ... and these, NaN where they do not apply: the electrical cost of transport (J/m; none
# where the env reports no power) and the fraction of episodes that passed the task's
# success test (none on the forward task); logs written before them lack the columns
EVAL_LOG_OPTIONAL = ("cost_of_transport", "success_rate")
EVAL_LOG_FIELDS = EVAL_LOG_REQUIRED + EVAL_LOG_OPTIONAL

def _jsonable(value: Any) -> Any:
    if is_dataclass(value):
        return {f.name: _jsonable(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value  # yaml.safe_dump writes inf as .inf and reads it back as a float


def write_config(config: dict[str, Any], path: Path) -> None:
    path.write_text(yaml.safe_dump(_jsonable(config), sort_keys=False))


def read_config(path: Path) -> dict[str, Any]:
    """The settings in ``path``; ``ValueError`` naming the file if it is empty or not a
    mapping (a run killed while writing it, or a hand-edit gone wrong)."""
    config = yaml.safe_load(Path(path).read_text())
    if not isinstance(config, dict):
        raise ValueError(f"{path} holds no settings (empty or not a mapping); restore it from "
                         f"the run's policy folders (best/, final/ have a copy) or start anew")
    return config


def append_eval_log(path: Path, row: dict[str, Any]) -> None:
    """Append ``row`` to the log at ``path`` in the file's own columns (a log begun before
    :data:`EVAL_LOG_OPTIONAL` existed keeps its layout on resume), or start one."""
    fields = EVAL_LOG_FIELDS
    if path.exists():
        with path.open(newline="") as handle:
            fields = tuple(next(csv.reader(handle), ())) or EVAL_LOG_FIELDS
    new = not path.exists() or path.stat().st_size == 0
    with path.open("a", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields, extrasaction="ignore",
                                restval="nan")
        if new:
            writer.writeheader()
        writer.writerow(row)


def read_eval_log(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Columns of ``eval_log.csv`` as arrays (empty arrays if the file is missing; NaN
    in an optional column the log does not have)."""
    path = Path(path)
    if not path.exists():
        return {key: np.zeros(0) for key in EVAL_LOG_FIELDS}
    with path.open() as handle:
        rows = [row for row in csv.DictReader(handle) if complete_eval_row(row)]
    return {key: np.array([float(r.get(key) or "nan") for r in rows])
            for key in EVAL_LOG_FIELDS}


def complete_eval_row(row: dict[str, str | None]) -> bool:
    """A whole eval_log.csv row (a run killed mid-write leaves a torn last line)."""
    try:
        return all(np.isfinite(float(row[key])) for key in EVAL_LOG_REQUIRED)
    except (TypeError, ValueError, KeyError):
        return False


def save_policy_dir(model: Any, folder: Path, config: dict[str, Any]) -> None:
    """``model.zip`` + ``vecnormalize.pkl`` + ``config.yaml``, and the same policy in the
    safe format (``policy.pt``, ``policy.json``, ``normalization.npz``, which
    ``load_policy`` reads by default without unpickling)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    model.save(folder / MODEL_FILE)
    vecnorm = model.get_vec_normalize_env()
    if vecnorm is not None:
        vecnorm.save(str(folder / VECNORM_FILE))
    save_safe(model, vecnorm, folder)
    write_config({**config, "num_timesteps": int(model.num_timesteps)}, folder / CONFIG_FILE)


_CKPT = re.compile(r"rl_model_(\d+)_steps\.zip$")


def _intact_zip(path: Path) -> bool:
    """A readable zip archive whose members all pass their CRC (SB3 saves models as zips;
    a kill or a full disk mid-write leaves an empty or truncated one)."""
    try:
        with zipfile.ZipFile(path) as archive:
            return archive.testzip() is None
    except (OSError, zipfile.BadZipFile):
        return False


def _intact_pickle(path: Path) -> bool:
    """The file ends with a pickle's STOP opcode (a truncated pickle does not)."""
    try:
        with path.open("rb") as handle:
            handle.seek(-1, os.SEEK_END)
            return handle.read(1) == b"."
    except OSError:
        return False


def _manifest_path(model_path: Path) -> Path:
    return model_path.with_suffix(".json")


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def write_manifest(model_path: Path, steps: int, files: list[Path]) -> None:
    """Seal a checkpoint: ``<model>.json`` with its step count and the SHA-256 of each of
    its ``files``, written last (temporary name, then renamed)."""
    manifest = {"num_timesteps": int(steps),
                "files": {Path(f).name: _sha256(Path(f)) for f in files}}
    target = _manifest_path(model_path)
    temporary = target.with_name(target.name + ".tmp")
    temporary.write_text(json.dumps(manifest, indent=1))
    os.replace(temporary, target)


def _sealed(model_path: Path) -> bool:
    """The checkpoint's manifest exists and every file it lists has its recorded hash."""
    try:
        manifest = json.loads(_manifest_path(model_path).read_text())
        return all(_sha256(model_path.parent / name) == digest
                   for name, digest in manifest["files"].items())
    except (OSError, ValueError, KeyError, AttributeError):
        return False


def latest_checkpoint(run_dir: Path) -> tuple[int, Path, Path | None, Path | None] | None:
    """(steps, model zip, VecNormalize pkl, replay buffer pkl) of the newest whole
    checkpoint: sealed by its manifest with matching hashes (or, in runs from before
    manifests, with files that read whole). One a kill left incomplete is skipped, with a
    warning, for the one before it."""
    folder = Path(run_dir) / "checkpoints"
    found = sorted(((int(m.group(1)), p) for p in folder.glob("rl_model_*_steps.zip")
                    if (m := _CKPT.search(p.name))), reverse=True)
    # (A finished run's final/ counts too, if newer than its last checkpoint.)
    normalized = any(folder.glob("rl_model_vecnormalize_*_steps.pkl"))  # the run uses it
    sealing = any(folder.glob("rl_model_*_steps.json"))  # the run writes manifests
    for steps, model_path in found:
        vecnorm = folder / f"rl_model_vecnormalize_{steps}_steps.pkl"
        if sealing and _sealed(model_path):
            break
        if not sealing and _intact_zip(model_path) and (
                not normalized or _intact_pickle(vecnorm)):
            break
        warnings.warn(f"checkpoint {model_path.name} is damaged (a run killed while saving "
                      f"it?); using the one before it", stacklevel=2)
    else:
        return None
    buffer = folder / f"rl_model_replay_buffer_{steps}_steps.pkl"
    final = Path(run_dir) / "final"
    if (final / CONFIG_FILE).exists() and (final / MODEL_FILE).exists():
        final_steps = int(read_config(final / CONFIG_FILE).get("num_timesteps", 0))
        if final_steps > steps:  # a finished run being extended: start from its end
            vecnorm_final = final / VECNORM_FILE
            return (final_steps, final / MODEL_FILE,
                    vecnorm_final if vecnorm_final.exists() else None,
                    buffer if buffer.exists() else None)
    return (steps, model_path, vecnorm if vecnorm.exists() else None,
            buffer if buffer.exists() else None)


TIMING_FILE = "timing.json"


def record_session(run_dir: Path, summary: dict[str, Any]) -> None:
    """Put this session's ``summary`` (keyed by its ``started`` time) into the run's
    ``timing.json``, replacing its earlier record, and rewrite the total; written to a
    temporary file and renamed, so a kill leaves the previous version. Sessions that were
    killed keep the last record they wrote (``complete: false``)."""
    path = Path(run_dir) / TIMING_FILE
    sessions = []
    if path.exists():
        try:
            sessions = json.loads(path.read_text()).get("sessions", [])
        except (json.JSONDecodeError, AttributeError):
            warnings.warn(f"{path} is unreadable; starting its session list afresh",
                          UserWarning, stacklevel=2)
    sessions = [s for s in sessions if s.get("started") != summary["started"]] + [summary]
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text(json.dumps({
        "sessions": sessions,
        "total_wall_s": round(sum(s.get("wall_s_this_session", 0.0) for s in sessions), 1),
    }, indent=2))
    os.replace(temporary, path)
