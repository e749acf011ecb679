"""An MP4 of the paper's drive (:data:`agents.paper.experiment.RUNNERS`), rendered by
:mod:`agents.rendering.video` with fin-force arrows."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from agents.paper.experiment import PAPER_AMPLITUDE_DEG, RUNNERS
from agents.rendering.video import write_video
from duck_env.vehicle.config import DuckConfig


def record_video(
    path: Path,
    *,
    period: float = 1.0,
    seconds: float = 6.0,
    drive: str = "torque",
    amplitude_deg: float = PAPER_AMPLITUDE_DEG,
    config: DuckConfig | None = None,
    width: int = 640,
    height: int = 480,
    fps: float = 25.0,
    arrows: bool = True,
    progress: Callable[[int], None] | None = None,
) -> Path:
    """Run the paper's drive (``drive`` "torque" or "prescribed") and write an MP4 (H.264).

    ``progress`` is called with substep counts (e.g. a tqdm bar's ``update``).
    Returns ``path``.
    """
    if drive not in RUNNERS:
        raise ValueError(f"drive={drive!r} is not one of {tuple(RUNNERS)}")
    label = f"phi = {amplitude_deg:g} deg sin(2 pi t / {period:g} s), {drive}"

    def run(callbacks: list) -> object:
        return RUNNERS[drive](period, amplitude_deg=amplitude_deg, seconds=seconds,
                              config=config, callbacks=callbacks, progress=progress)

    return write_video(path, run, label=label, width=width, height=height, fps=fps,
                       arrows=arrows)
