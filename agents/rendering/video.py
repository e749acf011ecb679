"""Render an MP4 of the vehicle paddling, headless (``MUJOCO_GL=egl``), with imageio/ffmpeg.

Set ``MUJOCO_GL`` before anything imports mujoco (``scripts/record_video.py`` does).
The frames come from a substep callback (:class:`FrameGrabber`) of whatever run the
caller passes (:func:`write_video`; the paper's drive: :mod:`agents.paper.video`), so
the video shows exactly the simulation it is given. Optional arrows show the
hydrodynamic force on each fin pair along the hull axis (green = thrust, red = drag).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import imageio.v2 as imageio
import mujoco
import numpy as np
from PIL import Image, ImageDraw

from duck_env.simulation.readers import fin_forces
from duck_env.simulation.sim import DuckSim

ARROW_SCALE = 0.06  # m of arrow per N of fin force
ARROW_WIDTH = 0.006  # m
ARROW_MAX = 0.25  # m; impact spikes would otherwise shoot off the screen
# Tracking camera (distance m, elevation °, azimuth °): nearly from astern, where open
# fins show their full width and folded ones only their edge.
DEFAULT_VIEW = (0.8, -5.0, 10.0)


class FrameGrabber:
    """Substep callback that renders a frame every 1/fps s of simulated time.

    Args:
        sink: receives each frame (height, width, 3) uint8, e.g. a video writer's
            ``append_data``.
        width, height: frame size (pixels); multiples of 16 suit H.264.
        fps: frames per simulated second (playback is real time at this rate).
        arrows: draw fin-force arrows.
        label: text written in the top-left corner (with the time appended).
        view: tracking camera's (distance m, elevation °, azimuth °).
    """

    def __init__(self, sink: Callable[[np.ndarray], object], width: int = 640,
                 height: int = 480, fps: float = 25.0, arrows: bool = True, label: str = "",
                 view: tuple[float, float, float] = DEFAULT_VIEW):
        self.sink = sink
        self.view = view
        self.width, self.height, self.fps = width, height, fps
        self.arrows, self.label = arrows, label
        self.count = 0
        self._renderer: mujoco.Renderer | None = None
        self._camera = mujoco.MjvCamera()
        self._next_time = 0.0

    def __call__(self, sim: DuckSim) -> None:
        # The stepper refreshed the body poses after the substep; the com-based camera
        # target (subtree_com) still lags by one substep (5 ms), which is invisible.
        if sim.data.time + 1e-9 < self._next_time:
            return
        self._next_time += 1.0 / self.fps
        if self._renderer is None:
            self._renderer = mujoco.Renderer(sim.model, self.height, self.width)
            cam = self._camera
            cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            cam.trackbodyid = sim.index.hull_body
            cam.distance, cam.elevation, cam.azimuth = self.view
        self._renderer.update_scene(sim.data, self._camera)
        if self.arrows:
            self._add_fin_arrows(sim)
        frame = self._renderer.render()
        self.sink(self._annotate(frame, sim.data.time))
        self.count += 1

    def _add_fin_arrows(self, sim: DuckSim) -> None:
        scene, data, ix = self._renderer.scene, sim.data, sim.index
        forward = data.xmat[ix.hull_body].reshape(3, 3)[:, 0]
        for side, force in enumerate(fin_forces(sim)):
            if scene.ngeom >= scene.maxgeom or abs(force) < 1e-3:
                continue
            bodies = [ix.fin_a_bodies[side], ix.fin_b_bodies[side]]
            start = data.xipos[bodies].mean(axis=0)
            length = min(ARROW_SCALE * abs(force), ARROW_MAX)
            end = start + math.copysign(length, force) * forward
            geom = scene.geoms[scene.ngeom]
            rgba = np.array([0.1, 0.8, 0.2, 1.0] if force > 0 else [0.9, 0.15, 0.1, 1.0],
                            dtype=np.float32)
            mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3),
                                np.zeros(9), rgba)
            mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_ARROW, ARROW_WIDTH, start, end)
            scene.ngeom += 1

    def _annotate(self, frame: np.ndarray, time: float) -> np.ndarray:
        image = Image.fromarray(frame)
        text = f"{self.label}  t = {time:5.2f} s" if self.label else f"t = {time:5.2f} s"
        ImageDraw.Draw(image).text((10, 8), text, fill=(255, 255, 255))
        return np.asarray(image)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def write_video(
    path: Path,
    run: Callable[[list[FrameGrabber]], object],
    *,
    label: str = "",
    width: int = 640,
    height: int = 480,
    fps: float = 25.0,
    arrows: bool = True,
) -> Path:
    """Write an MP4 (H.264) of ``run``: it is called with the list of substep callbacks
    (one :class:`FrameGrabber`) to pass to the simulation it runs. Returns ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with imageio.get_writer(path, fps=fps, codec="libx264", quality=7,
                            macro_block_size=16) as writer:
        grabber = FrameGrabber(writer.append_data, width, height, fps, arrows, label)
        try:
            run([grabber])
        finally:
            grabber.close()
    return path
