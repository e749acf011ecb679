"""The files of a training run: its config, evaluation log, checkpoints and policy folders.

A run folder holds ``config.yaml`` (the resolved settings), ``eval_log.csv`` (one row per
evaluation), ``checkpoints/`` (model and VecNormalize statistics together) and policy
folders (``best/``, ``final/``; ``model.zip`` + ``vecnormalize.pkl`` + ``config.yaml``, what
:func:`agents.load_policy` reads).
"""

from __future__ import annotations

import csv
import os
import re
from dataclasses import fields, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

CONFIG_FILE = "config.yaml"
MODEL_FILE = "model.zip"
VECNORM_FILE = "vecnormalize.pkl"
EVAL_LOG = "eval_log.csv"
EVAL_LOG_FIELDS = (
    "timesteps", "mean_return", "std_return", "mean_distance", "std_distance", "wall_s",
)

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
    return yaml.safe_load(Path(path).read_text())


def append_eval_log(path: Path, row: dict[str, Any]) -> None:
    new = not path.exists()
    with path.open("a", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=EVAL_LOG_FIELDS)
        if new:
            writer.writeheader()
        writer.writerow(row)


def read_eval_log(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Columns of ``eval_log.csv`` as arrays (empty arrays if the file is missing)."""
    path = Path(path)
    if not path.exists():
        return {key: np.zeros(0) for key in EVAL_LOG_FIELDS}
    with path.open() as handle:
        rows = list(csv.DictReader(handle))
    return {key: np.array([float(r[key]) for r in rows]) for key in EVAL_LOG_FIELDS}


def save_policy_dir(model: Any, folder: Path, config: dict[str, Any]) -> None:
    """``model.zip`` + ``vecnormalize.pkl`` + ``config.yaml``: what ``load_policy`` reads."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    model.save(folder / MODEL_FILE)
    vecnorm = model.get_vec_normalize_env()
    if vecnorm is not None:
        vecnorm.save(str(folder / VECNORM_FILE))
    write_config({**config, "num_timesteps": int(model.num_timesteps)}, folder / CONFIG_FILE)


_CKPT = re.compile(r"rl_model_(\d+)_steps\.zip$")


def latest_checkpoint(run_dir: Path) -> tuple[int, Path, Path | None, Path | None] | None:
    """(steps, model zip, VecNormalize pkl, replay buffer pkl) of the newest checkpoint."""
    folder = Path(run_dir) / "checkpoints"
    found = [(int(m.group(1)), p) for p in folder.glob("rl_model_*_steps.zip")
             if (m := _CKPT.search(p.name))]
    # (A finished run's final/ counts too, if newer than its last checkpoint.)
    if not found:
        return None
    steps, model_path = max(found)
    vecnorm = folder / f"rl_model_vecnormalize_{steps}_steps.pkl"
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
