"""``duck-view``: watch the vehicle swim, live, in MuJoCo's viewer (passive mode).

    duck-view                                          # the paper's drive, t0 = 1 s
    duck-view --model agents/pretrained/ppo_duckswim_v1
    duck-view --env-id duck_env/DuckHeading-v1         # the steering baseline

The env steps the physics (water forces included: the viewer only draws); each control
step the fin pairs' thrust (green) and the hull's drag (red) are drawn as arrows, and the
step's ``info`` (time, position, speed, shaft and fin angles, power) as text. Keys: space
pauses and resumes, backspace resets (a new seed). Needs a display (X11/Wayland, or
``xvfb-run``) and ``MUJOCO_GL`` unset or ``glfw``. ``--frames N`` stops after N control
steps (for scripts and tests).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import duck_env


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="duck-view", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env-id", default=None, choices=duck_env.ENV_IDS,
                        help=f"the env (default: the --model's own, else {duck_env.ENV_ID})")
    parser.add_argument("--model", type=Path, default=None, help="a trained policy folder")
    parser.add_argument("--period", type=float, default=1.0, help="baseline t0 (s)")
    parser.add_argument("--amplitude", type=float, default=60.0, help="baseline S0 (degrees)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--speed", type=float, default=1.0, help="playback speed (1 = real time)")
    parser.add_argument("--frames", type=int, default=None, help="stop after this many steps")
    parser.add_argument("--ui", action="store_true", help="show the viewer's side panels")
    args = parser.parse_args(argv)
    if os.environ.get("MUJOCO_GL", "glfw") != "glfw":
        parser.error(f"the viewer opens a GLFW window, but MUJOCO_GL={os.environ['MUJOCO_GL']}; "
                     "unset it (or set MUJOCO_GL=glfw)")
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        parser.error("the viewer needs a display (DISPLAY is unset); run under xvfb-run or "
                     "record a video instead (scripts/record_video.py)")
    from agents.policies.loading import trained_env
    from agents.rendering.viewer import watch

    if args.env_id is None:
        args.env_id = trained_env(args.model)[0] if args.model is not None else duck_env.ENV_ID

    return watch(args.env_id, args.model, args.period, args.amplitude, args.seed, args.speed,
                 args.frames, args.ui)


if __name__ == "__main__":
    raise SystemExit(main())
