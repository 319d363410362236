"""Off-screen video of a scenario: MuJoCo's renderer with the formation drawn on top.

:func:`render` drives a fresh closed loop (:func:`coopmj.sim.loop.drive`) to each frame time (frame k shows
t = k speed / fps; at speed 1 a second of video is a simulated second) and draws it. With
the MuJoCo plant the picture is the engine's full state (wheel spin, chassis tilt), mirrored
into a display copy so the plant's ``MjData`` is only read; the ideal plant, which has no
MuJoCo model, and :func:`video_hook` pose a display-only scene from the snapshots' poses.

On top of the robots (a robot's deck, slot and trail share its colour): desired slots
(discs), the reference path, point and heading, graph edges (with a network model: the
links up, from the snapshots' extras), a red x over each robot that dropped out, fading
trails, the clock.
Output is MP4 (libx264) unless the file name ends in ``.gif`` (Pillow).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .gl import GLUnavailable, require_backend, select_backend

select_backend()  # MUJOCO_GL is read once, by `import mujoco`: choose it first

import imageio  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

from ..palette import palette  # noqa: E402
from ..plants.base import SimulationDiverged, Snapshot  # noqa: E402
from ..scenario.build import Setup  # noqa: E402
from ..sim.network_state import NetworkState, live  # noqa: E402
from .overlays import (  # noqa: E402
    PoseScene,
    Trails,
    display_scene,
    overlay,
    reference_path,
    scene_bounds,
    trail_seconds,
)

__all__ = [
    "CAMERAS",
    "FrameRenderer",
    "GLUnavailable",
    "RenderResult",
    "frame_times",
    "render",
    "stamp_clock",
    "video_hook",
]

CAMERAS = ("follow", "top")
SAMPLES = 8
"""Multisampling of the off-screen frames (antialiasing); the GL lowers it to the most it
offers (4 on Mesa's llvmpipe, the CPU renderer)."""
LABEL_MARGIN = 10
"""Pixels between the clock and the image's top and left edges."""
_G = mujoco.mjtGeom
_IDENTITY = np.eye(3).ravel()


def frame_times(duration: float, fps: float, speed: float = 1.0) -> np.ndarray:
    """Simulated times shown by the frames of a video of ``duration`` simulated seconds,
    ``speed`` simulated seconds per second of video."""
    step = speed / fps
    return np.arange(int(math.floor(duration / step + 1e-9)) + 1) * step


def stamp_clock(frame: np.ndarray, text: str) -> np.ndarray:
    """``frame`` (h, w, 3) uint8 with ``text`` written in its top-left corner,
    :data:`LABEL_MARGIN` pixels from both edges, white on a dark outline so that it reads on
    the floor and on the sky alike. Drawn on the image (Pillow, antialiased), not as a
    MuJoCo label: those are placed by a 3-d point, overlap the edge by a few pixels
    depending on the frame's size, and are not antialiased."""
    from PIL import Image, ImageDraw, ImageFont

    h = frame.shape[0]
    size = max(12, round(h / 24))  # 20 px at 480 rows
    stroke = max(1, size // 10)
    try:
        font: Any = ImageFont.load_default(size=size)
    except (TypeError, OSError):  # a Pillow without FreeType: its fixed bitmap font
        font = ImageFont.load_default()
    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image)
    left, top, _, _ = draw.textbbox((0, 0), text, font=font, stroke_width=stroke)
    draw.text(
        (LABEL_MARGIN - left, LABEL_MARGIN - top),
        text,
        font=font,
        fill=(255, 255, 255),
        stroke_width=stroke,
        stroke_fill=(0, 0, 0),
    )
    return np.asarray(image)


def _add(scene, gtype, size, pos, rgba, label: str = ""):
    if scene.ngeom >= scene.maxgeom:  # a full scene is not an error: drop the extra
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        g,
        int(gtype),
        np.asarray(size, float),
        np.asarray(pos, float),
        _IDENTITY,
        np.asarray(rgba, np.float32),
    )
    g.label = label
    scene.ngeom += 1


def _connect(scene, gtype, width, p0, p1, rgba):
    if scene.ngeom >= scene.maxgeom:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        g, int(gtype), np.zeros(3), np.zeros(3), _IDENTITY, np.asarray(rgba, np.float32)
    )
    mujoco.mjv_connector(g, int(gtype), float(width), np.asarray(p0, float), np.asarray(p1, float))
    scene.ngeom += 1


class FrameRenderer:
    """Frames of one display scene (``PoseScene``) with the overlays, from a camera,
    antialiased by ``samples``-fold multisampling (0: none)."""

    def __init__(
        self,
        setup: Setup,
        view: PoseScene,
        width: int = 640,
        height: int = 480,
        camera: str = "follow",
        samples: int = SAMPLES,
    ):
        if camera not in CAMERAS:
            raise ValueError(f"camera must be one of {', '.join(CAMERAS)}, not {camera!r}")
        model = view.model
        glob = model.vis.global_
        # The GL framebuffer is sized from the model when the renderer is made.
        glob.offwidth, glob.offheight = max(glob.offwidth, width), max(glob.offheight, height)
        model.vis.quality.offsamples = samples  # display only: physics never reads it
        self.setup, self.view, self.camera_name = setup, view, camera
        m = setup.size
        self._trails = Trails(m, trail_seconds(setup))
        self._colours = np.column_stack([palette(m) / 255.0, np.ones(m)])
        view.colour_decks(self._colours)
        self._path = reference_path(setup, 121)
        links = getattr(setup, "links", None)
        links = () if links is None else links
        max_geom = (
            model.ngeom
            + m * (self._trails.length + 4)
            + max(len(setup.graph.edges), len(links))
            + 2 * m  # the strokes of the crosses over robots that dropped out
            + len(self._path)
            + 64
        )
        self._renderer = mujoco.Renderer(model, height=height, width=width, max_geom=max_geom)
        self._aspect = width / height
        self._camera = self._make_camera(model, self._aspect)

    def _make_camera(self, model, aspect: float) -> mujoco.MjvCamera:
        cam = mujoco.MjvCamera()
        mujoco.mjv_defaultFreeCamera(model, cam)
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        centre, half = scene_bounds(self.setup)
        if self.camera_name == "top":
            # +x to the right and +y up in the image; fit the square in the narrower side.
            tan = math.tan(math.radians(model.vis.global_.fovy) / 2) * min(1.0, aspect)
            cam.lookat[:] = (centre[0], centre[1], 0.0)
            cam.distance, cam.azimuth, cam.elevation = 1.2 * half / tan, 90.0, -90.0
        else:
            reach = float(np.max(np.linalg.norm(self.setup.offsets, axis=1), initial=0.0))
            cam.distance = max(2.0, 2.8 * (reach + 0.5))
            cam.azimuth, cam.elevation = 90.0, -32.0
        return cam

    def draw(self, t: float, pose: np.ndarray, network: NetworkState | None = None) -> np.ndarray:
        """The (height, width, 3) uint8 frame of the display scene as posed now, with the
        overlays of robots at ``pose`` (m, 3) at time ``t``; ``network`` (None: no network
        model) draws only its links up and crosses out its robots that dropped out."""
        ov = overlay(self.setup, t, pose, None if network is None else network.active_links)
        self._trails.push(t, ov.positions)
        cam = self._camera
        if self.camera_name == "follow":  # the centroid moves smoothly: no filter needed
            cam.lookat[:] = (*ov.positions.mean(axis=0), 0.1)
        r = self._renderer
        r.update_scene(self.view.data, camera=cam)
        # Shadows and floor reflection cost 60 % of the frame time on software GL.
        r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        r.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        self._decorate(r.scene, ov, 0.012 * cam.distance)
        if network is not None:
            self._cross_out(r.scene, ov.positions[network.dropped], 0.012 * cam.distance)
        return stamp_clock(r.render(), f"t = {ov.t:.1f} s")

    def _decorate(self, scene, ov, s: float) -> None:
        """Overlays sized by ``s``, a length that looks the same at any camera distance."""
        col = self._colours
        for j, (x, y) in enumerate(ov.slots):
            _add(
                scene,
                _G.mjGEOM_CYLINDER,
                [max(0.12, 1.5 * s), 0.002, 0],
                [x, y, 0.004],
                [*col[j, :3], 0.45],
                label=str(j),
            )
            px, py = ov.positions[j]
            _add(scene, _G.mjGEOM_CYLINDER, [0.5 * s, 0.002, 0], [px, py, 0.008], col[j])
        path = self._path
        for i in range(1, len(path)):
            _connect(
                scene, _G.mjGEOM_LINE, 1, [*path[i - 1], 0.006], [*path[i], 0.006], [1, 1, 1, 0.35]
            )
        x, y, th = ov.reference
        _add(scene, _G.mjGEOM_SPHERE, [0.6 * s, 0, 0], [x, y, 0.15], [1, 1, 1, 0.9])
        tip = [x + 5 * s * math.cos(th), y + 5 * s * math.sin(th), 0.15]
        _connect(scene, _G.mjGEOM_ARROW, 0.25 * s, [x, y, 0.15], tip, [1, 1, 1, 0.9])
        for a, b in ov.edges:
            _connect(scene, _G.mjGEOM_LINE, 2, [*a, 0.12], [*b, 0.12], [1, 1, 1, 0.6])
        pts = self._trails.points()
        k = pts.shape[1]
        for i in range(1, k):
            alpha = 0.1 + 0.8 * i / k
            for j in range(len(pts)):
                _connect(
                    scene,
                    _G.mjGEOM_LINE,
                    2,
                    [*pts[j, i - 1], 0.01],
                    [*pts[j, i], 0.01],
                    [*col[j, :3], alpha],
                )

    def _cross_out(self, scene, xy: np.ndarray, s: float) -> None:
        """A red x, two strokes, over each robot at ``xy`` (k, 2)."""
        h = max(0.15, 1.5 * s)
        for x, y in xy:
            for dy in (-h, h):
                p0, p1 = [x - h, y - dy, 0.2], [x + h, y + dy, 0.2]
                _connect(scene, _G.mjGEOM_LINE, 4, p0, p1, [0.9, 0.0, 0.0, 1.0])

    def close(self) -> None:
        # Explicitly: osmesa's __del__ at interpreter exit prints a ctypes error.
        self._renderer.close()


class _Writer:
    """MP4 through imageio-ffmpeg (libx264), or GIF through Pillow for a ``.gif`` name."""

    def __init__(self, path: Path, fps: float):
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path, self.fps, self.frames = path, fps, 0
        self._gif = path.suffix.lower() == ".gif"
        if self._gif:
            self._images: list[Any] = []  # PIL images
        else:
            # Sizes that are not multiples of 16 are scaled up by imageio (with a warning):
            # with macro_block_size=1 an odd size makes libx264 write an empty file silently.
            self._w = imageio.get_writer(
                str(path),
                fps=fps,
                codec="libx264",
                quality=7,
                macro_block_size=16,
                pixelformat="yuv420p",
                ffmpeg_log_level="error",
            )

    def append(self, frame: np.ndarray) -> None:
        if self._gif:
            from PIL import Image

            # Palette frames take a third of the memory of RGB ones until the file is written.
            self._images.append(
                Image.fromarray(frame).quantize(
                    colors=128, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE
                )
            )
        else:
            self._w.append_data(frame)
        self.frames += 1

    def close(self) -> None:
        if self._gif:
            if self._images:
                # GIF stores delays in 10 ms steps; loop=0 repeats forever.
                self._images[0].save(
                    self.path,
                    save_all=True,
                    append_images=self._images[1:],
                    duration=round(1000 / self.fps),
                    loop=0,
                    optimize=False,
                )
            self._images = []
        else:
            self._w.close()
        if self.frames and self.path.stat().st_size == 0:
            raise RuntimeError(f"{self.path}: the encoder wrote an empty file")


@dataclass(frozen=True)
class RenderResult:
    path: Path
    frames: int
    end_time: float  # simulated time of the last frame
    diverged: str | None


def render(
    setup: Setup,
    out_path: Path | str,
    width: int = 640,
    height: int = 480,
    fps: float = 30.0,
    camera: str = "follow",
    duration: float | None = None,
    speed: float = 1.0,
    progress: bool | None = None,
) -> RenderResult:
    """Simulate ``setup`` and write a video of it.

    Parameters
    ----------
    setup
        A built scenario.
    out_path
        The video file: MP4 (libx264), or GIF by its extension.
    width, height
        Frame size [pixels].
    fps
        Frames per second of video.
    camera
        ``follow`` (tracks the formation's centroid) or ``top`` (the whole path).
    duration
        Render only the first ``duration`` simulated seconds (default: the scenario's).
    speed
        Simulated seconds per second of video.
    progress
        Show a progress bar (None: only on a terminal).

    Returns
    -------
    RenderResult
        The file, its frame count, the last frame's time, and why the simulation stopped
        early if it diverged (the video then ends there).

    Raises
    ------
    GLUnavailable
        When no off-screen OpenGL works.
    """
    from ..sim.loop import build_controller, drive, make_plant

    require_backend()
    out_path = Path(out_path)
    end = setup.scenario.duration if duration is None else min(duration, setup.scenario.duration)
    times = frame_times(end, fps, speed)
    plant = make_plant(setup, build_controller(setup))
    view, sync = display_scene(setup, plant)
    frames = FrameRenderer(setup, view, width, height, camera)
    writer = _Writer(out_path, fps)
    diverged, last = None, 0.0
    bar = tqdm(
        times,
        unit="frame",
        desc=out_path.name,
        leave=False,
        disable=None if progress is None else not progress,
    )
    try:
        for snap in drive(plant, bar):
            sync(snap.pose)
            writer.append(frames.draw(snap.t, snap.pose, live(setup, snap.extras)))
            last = snap.t
    except SimulationDiverged as exc:
        diverged = str(exc)
    finally:
        bar.close()
        frames.close()
        writer.close()
    return RenderResult(out_path, writer.frames, last, diverged)


def video_hook(
    setup: Setup,
    out_path: Path | str,
    width: int = 640,
    height: int = 480,
    fps: float = 30.0,
    camera: str = "follow",
    speed: float = 1.0,
):
    """``(hook, finish)`` for ``simulate(setup, on_sample=hook)``: frames are drawn from the
    recorded snapshots at the video's frame times (a snapshot is repeated when samples are
    sparser than frames); ``finish()`` closes the file and returns the frame count.

    Raises :class:`GLUnavailable` when no off-screen OpenGL works."""
    require_backend()
    view = PoseScene(setup)
    frames = FrameRenderer(setup, view, width, height, camera)
    writer = _Writer(Path(out_path), fps)
    state = {"next": 0}
    step = speed / fps  # simulated seconds between frames

    def hook(snap: Snapshot) -> None:
        if state["next"] * step > snap.t + 1e-9:
            return
        view.set_poses(snap.pose)
        frame = frames.draw(snap.t, snap.pose, live(setup, snap.extras))
        while state["next"] * step <= snap.t + 1e-9:
            writer.append(frame)
            state["next"] += 1

    def finish() -> int:
        frames.close()
        writer.close()
        return writer.frames

    return hook, finish
