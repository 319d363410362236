"""``coopmj render`` (off-screen video), and the video checks ``run --video`` shares.

Heavy imports (mujoco, OpenGL) happen only when the command runs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import CliError
from .load import load_setup

__all__ = ["VIDEO_DEFAULTS", "add_parser", "add_video_options", "prepare_video", "video_options"]

_VIDEO_SUFFIXES = (".mp4", ".mov", ".mkv", ".gif")
_CAMERAS = ("follow", "top")  # coopmj.viz.render.CAMERAS, without importing OpenGL here
VIDEO_DEFAULTS = {"width": 640, "height": 480, "fps": 30.0, "camera": "follow", "speed": 1.0}
"""The frame size, rate, camera and speed of a video when not given."""


def add_video_options(p: argparse.ArgumentParser, of: str = "the video") -> None:
    """The options of a video's frames, shared by ``render`` and ``run --video`` (``of``
    names the video in the help). They default to None, so that a command can tell them
    given from not; :func:`video_options` fills in :data:`VIDEO_DEFAULTS`."""
    d = VIDEO_DEFAULTS
    p.add_argument(
        "--width",
        type=int,
        help=f"frame width of {of} in pixels (default {d['width']}; MP4 frames are scaled up "
        "to a multiple of 16)",
    )
    p.add_argument("--height", type=int, help=f"frame height in pixels (default {d['height']})")
    p.add_argument(
        "--fps",
        type=float,
        help=f"frames per second (default {d['fps']:g}; GIF delays are 10 ms steps: use 10, "
        "20, 25 or 50 there)",
    )
    p.add_argument(
        "--camera",
        help="follow (tracks the formation's centroid, the default) or top (top-down "
        "view of the whole path)",
    )
    p.add_argument(
        "--speed",
        type=float,
        help=f"simulated seconds per second of video (default {d['speed']:g}; 4: time-lapse)",
    )


def video_options(args: argparse.Namespace, missing: str | None = None) -> dict:
    """The checked options of :func:`add_video_options`, defaults filled in, as keyword
    arguments of :func:`coopmj.viz.render.render` and ``video_hook``. ``missing``: the
    option that asks for the video when it was not given (``--video``); any video option
    is then refused rather than silently ignored."""
    given = {k: getattr(args, k) for k in VIDEO_DEFAULTS if getattr(args, k) is not None}
    if missing is not None and given:
        flag = "--" + next(iter(given))
        raise CliError(f"{flag} sets the video's frames: give {missing} FILE too")
    o = {**VIDEO_DEFAULTS, **given}
    if o["camera"] not in _CAMERAS:
        raise CliError(f"--camera must be one of {', '.join(_CAMERAS)}, not {o['camera']!r}")
    for flag in ("width", "height"):
        if not 16 <= o[flag] <= 8192:
            raise CliError(f"--{flag} must be between 16 and 8192 pixels, not {o[flag]}")
    if not 0 < o["fps"] <= 240:
        raise CliError(f"--fps must be in (0, 240], not {o['fps']:g}")
    if not 0 < o["speed"] <= 1000:
        raise CliError(f"--speed must be in (0, 1000], not {o['speed']:g}")
    return o


def prepare_video(out: Path, flag: str = "--out") -> None:
    """Refuse, before anything runs, a video name whose type is unknown or a machine where
    no off-screen OpenGL works (shared by ``render`` and ``run --video``, whose option
    ``flag`` names the file in messages)."""
    if out.suffix.lower() not in _VIDEO_SUFFIXES:
        raise CliError(
            f"{flag} {out}: the video type comes from the extension, one of "
            f"{', '.join(_VIDEO_SUFFIXES)}"
        )
    from ..viz.gl import GLUnavailable, require_backend

    try:
        require_backend()
    except GLUnavailable as exc:
        raise CliError(str(exc)) from None


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``render`` on the ``coopmj`` subparsers."""
    p = sub.add_parser(
        "render",
        help="simulate a scenario and render it to a video (MP4, or GIF by extension)",
        description="Simulate a scenario and render it off-screen with MuJoCo (EGL, or OSMesa "
        "as a fallback). At --speed 1 a second of video shows a simulated second.",
    )
    p.add_argument("file", help="scenario YAML file")
    p.add_argument(
        "--out",
        help="video file, .mp4 (libx264) or .gif "
        "(default: <scenario name>.mp4 in the current directory)",
    )
    add_video_options(p)
    p.add_argument(
        "--duration",
        type=float,
        metavar="SECONDS",
        help="render only the first SECONDS of the scenario",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_render)


def _cmd_render(args: argparse.Namespace) -> int:
    opts = video_options(args)
    if args.duration is not None and not args.duration > 0:
        raise CliError(f"--duration must be positive, not {args.duration:g}")
    setup = load_setup(args.file)
    out = Path(args.out) if args.out else Path(f"{setup.scenario.name}.mp4")
    prepare_video(out)
    from ..plants.mujoco_plant import mujoco_warnings
    from ..viz.render import render

    with mujoco_warnings() as messages:  # one line each, not raw text and MUJOCO_LOG.TXT
        result = render(
            setup, out, **opts, duration=args.duration, progress=False if args.quiet else None
        )
    for text in dict.fromkeys(messages):
        print(f"coopmj: warning: MuJoCo: {text.strip()}", file=sys.stderr)
    print(
        f"wrote {result.path} ({result.frames} frames, {opts['width']}x{opts['height']}, "
        f"{opts['fps']:g} fps, t = 0-{result.end_time:g} s)"
    )
    if result.diverged:
        print(f"coopmj: video stopped: {result.diverged}", file=sys.stderr)
        return 1
    return 0
