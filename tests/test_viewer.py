"""duck-view in a real window: an X server (Xvfb) with its framebuffer in a file."""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.skipif(shutil.which("Xvfb") is None,
                                reason="needs Xvfb (Debian: xvfb; .ci/run installs it)")


def read_xwd(path: Path) -> np.ndarray:
    """The RGB image (height, width, 3) of an XWD file (Xvfb's -fbdir framebuffer)."""
    raw = path.read_bytes()
    header = struct.unpack(">25I", raw[:100])
    header_size, width, height = header[0], header[4], header[5]
    bits_per_pixel, bytes_per_line, colors = header[11], header[12], header[19]
    pixels = np.frombuffer(raw, dtype=np.uint8, count=bytes_per_line * height,
                           offset=header_size + 12 * colors)
    image = pixels.reshape(height, bytes_per_line)[:, : width * bits_per_pixel // 8]
    return image.reshape(height, width, bits_per_pixel // 8)[..., 2::-1]


def test_duck_view_draws_the_swimming_vehicle_in_a_window(tmp_path):
    """duck-view opens MuJoCo's viewer on a display, steps the paper's drive with its water
    forces and draws: the screen is no longer blank (many colours, the hull's yellow
    among them), and the command exits cleanly after its frames."""
    display = f":{90 + os.getpid() % 100}"
    server = subprocess.Popen(["Xvfb", display, "-screen", "0", "800x600x24", "-fbdir",
                               str(tmp_path)], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)
    try:
        framebuffer = tmp_path / "Xvfb_screen0"
        for _ in range(100):
            if framebuffer.exists():
                break
            time.sleep(0.1)
        blank = read_xwd(framebuffer)
        assert blank.std() < 1.0  # nothing drawn yet
        env = {**os.environ, "DISPLAY": display, "MUJOCO_GL": "glfw"}
        viewer = subprocess.Popen([sys.executable, "-m", "agents.cli.view", "--frames", "300",
                                   "--speed", "5"],
                                  env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        drawn, deadline = None, time.time() + 90
        while time.time() < deadline and viewer.poll() is None:
            image = read_xwd(framebuffer)
            yellow = (image[..., 0] > 180) & (image[..., 1] > 160) & (image[..., 2] < 90)
            if image.std() > 20 and yellow.sum() > 500:
                drawn = image
                break
            time.sleep(0.5)
        out, err = viewer.communicate(timeout=120)
        assert drawn is not None, f"nothing drawn; viewer said: {out!r} {err[-2000:]!r}"
        assert len(np.unique(drawn.reshape(-1, 3), axis=0)) > 200
        assert viewer.returncode == 0, err[-2000:]
        assert b"duck-view" in out
    finally:
        server.terminate()
        server.wait(timeout=10)


def test_duck_view_without_a_display_says_how_to_get_one(monkeypatch):
    """Bad environment: no DISPLAY gives a clear error naming xvfb-run, not a crash."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MUJOCO_GL"] = "glfw"
    result = subprocess.run([sys.executable, "-m", "agents.cli.view", "--frames", "1"], env=env,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and "xvfb-run" in result.stderr


def test_gymnasium_check_env_with_its_render_check_on_a_display(tmp_path):
    """Client contract: Gymnasium's env checker with its render check, which makes the env
    in every render mode (``human`` opens a window), passes on DuckSwim-v1 on an X
    display (Xvfb; MuJoCo on GLFW)."""
    display = f":{190 + os.getpid() % 100}"
    server = subprocess.Popen(["Xvfb", display, "-screen", "0", "640x480x24"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(1.0)
        code = ("import gymnasium as gym, duck_env\n"
                "from gymnasium.utils.env_checker import check_env\n"
                "env = gym.make('duck_env/DuckSwim-v1', render_mode='rgb_array', width=96, "
                "height=96)\n"
                "check_env(env.unwrapped)\n"
                "print('checked')\n")
        result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                timeout=300,
                                env={**os.environ, "DISPLAY": display, "MUJOCO_GL": "glfw"})
        assert result.returncode == 0 and "checked" in result.stdout, result.stderr[-3000:]
    finally:
        server.terminate()
        server.wait(timeout=10)
