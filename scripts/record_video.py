"""Render an MP4 of the vehicle paddling with the paper's drive, headless.

    MUJOCO_GL=egl python scripts/record_video.py                      # results/paddling.mp4
    MUJOCO_GL=egl python scripts/record_video.py --period 2 --drive prescribed --no-arrows

Green/red arrows: hydrodynamic force on each fin pair along the hull axis (thrust/drag).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # before anything imports mujoco

from tqdm import tqdm  # noqa: E402

from agents.paper.experiment import DRIVES, PAPER_AMPLITUDE_DEG  # noqa: E402
from agents.paper.video import record_video  # noqa: E402
from duck_env.vehicle.config import DuckConfig  # noqa: E402


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("results/paddling.mp4"))
    parser.add_argument("--period", type=float, default=1.0, help="stroke period t0 (s)")
    parser.add_argument("--seconds", type=float, default=6.0, help="simulated time (s)")
    parser.add_argument("--drive", choices=DRIVES, default="torque")
    parser.add_argument("--amplitude-deg", type=float, default=PAPER_AMPLITUDE_DEG)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--fps", type=float, default=25.0)
    parser.add_argument("--no-arrows", action="store_true", help="leave out the force arrows")
    args = parser.parse_args(argv)

    total = round(args.seconds / DuckConfig().timestep)
    with tqdm(total=total, desc="rendering", unit="substep", unit_scale=True) as bar:
        path = record_video(
            args.out, period=args.period, seconds=args.seconds, drive=args.drive,
            amplitude_deg=args.amplitude_deg, width=args.width, height=args.height,
            fps=args.fps, arrows=not args.no_arrows, progress=bar.update,
        )
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
