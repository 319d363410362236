"""``coopmj render`` (off-screen video), and the video checks ``run --video`` shares.

Heavy imports (mujoco, OpenGL) happen only when the command runs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import CliError
from .load import load_setup

__all__ = ["add_parser", "prepare_video"]

_VIDEO_SUFFIXES = (".mp4", ".mov", ".mkv", ".gif")
_CAMERAS = ("follow", "top")  # coopmj.viz.render.CAMERAS, without importing OpenGL here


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
    p.add_argument(
        "--width",
        type=int,
        default=640,
        help="frame width in pixels (default 640; MP4 frames are scaled up to a multiple of 16)",
    )
    p.add_argument("--height", type=int, default=480, help="frame height in pixels (default 480)")
    p.add_argument(
        "--fps",
        type=float,
        default=30.0,
        help="frames per second (default 30; GIF delays are 10 ms steps: use 10, 20, "
        "25 or 50 there)",
    )
    p.add_argument(
        "--camera",
        default="follow",
        help="follow (tracks the formation's centroid, the default) or top (top-down "
        "view of the whole path)",
    )
    p.add_argument(
        "--duration",
        type=float,
        metavar="SECONDS",
        help="render only the first SECONDS of the scenario",
    )
    p.add_argument(
        "--speed",
        type=float,
        default=1.0,
        help="simulated seconds per second of video (default 1; 4: time-lapse)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_render)


def _cmd_render(args: argparse.Namespace) -> int:
    if args.camera not in _CAMERAS:
        raise CliError(f"--camera must be one of {', '.join(_CAMERAS)}, not {args.camera!r}")
    for flag, value in (("--width", args.width), ("--height", args.height)):
        if not 16 <= value <= 8192:
            raise CliError(f"{flag} must be between 16 and 8192 pixels, not {value}")
    if not 0 < args.fps <= 240:
        raise CliError(f"--fps must be in (0, 240], not {args.fps:g}")
    if not 0 < args.speed <= 1000:
        raise CliError(f"--speed must be in (0, 1000], not {args.speed:g}")
    if args.duration is not None and not args.duration > 0:
        raise CliError(f"--duration must be positive, not {args.duration:g}")
    setup = load_setup(args.file)
    out = Path(args.out) if args.out else Path(f"{setup.scenario.name}.mp4")
    prepare_video(out)
    from ..plants.mujoco_plant import mujoco_warnings
    from ..viz.render import render

    with mujoco_warnings() as messages:  # one line each, not raw text and MUJOCO_LOG.TXT
        result = render(
            setup,
            out,
            width=args.width,
            height=args.height,
            fps=args.fps,
            camera=args.camera,
            duration=args.duration,
            speed=args.speed,
            progress=False if args.quiet else None,
        )
    for text in dict.fromkeys(messages):
        print(f"coopmj: warning: MuJoCo: {text.strip()}", file=sys.stderr)
    print(
        f"wrote {result.path} ({result.frames} frames, {args.width}x{args.height}, "
        f"{args.fps:g} fps, t = 0-{result.end_time:g} s)"
    )
    if result.diverged:
        print(f"coopmj: video stopped: {result.diverged}", file=sys.stderr)
        return 1
    return 0
