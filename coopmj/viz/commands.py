"""CLI subcommands ``render`` (off-screen video) and ``view`` (browser viewer, live or replay).

Heavy imports (mujoco, OpenGL, viser) happen only when a command runs. Bad input raises
the CLI's ``refused`` exception, which it prints as one line with exit status 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

_VIDEO_SUFFIXES = (".mp4", ".mov", ".mkv", ".gif")
_CAMERAS = ("follow", "top")  # coopmj.viz.render.CAMERAS, without importing OpenGL here


def prepare_video(out: Path, refused) -> None:
    """Refuse, before anything runs, a video name whose type is unknown or a machine where
    no off-screen OpenGL works (shared by ``render`` and ``run --video``)."""
    if out.suffix.lower() not in _VIDEO_SUFFIXES:
        raise refused(
            f"--out {out}: the video type comes from the extension, one of "
            f"{', '.join(_VIDEO_SUFFIXES)}"
        )
    from .gl import GLUnavailable, require_backend

    try:
        require_backend()
    except GLUnavailable as exc:
        raise refused(str(exc)) from None


def add_render_parser(sub, load, refused) -> None:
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
    p.set_defaults(func=lambda args: _cmd_render(args, load, refused))


def _cmd_render(args, load, refused) -> int:
    if args.camera not in _CAMERAS:
        raise refused(f"--camera must be one of {', '.join(_CAMERAS)}, not {args.camera!r}")
    for flag, value in (("--width", args.width), ("--height", args.height)):
        if not 16 <= value <= 8192:
            raise refused(f"{flag} must be between 16 and 8192 pixels, not {value}")
    if not 0 < args.fps <= 240:
        raise refused(f"--fps must be in (0, 240], not {args.fps:g}")
    if not 0 < args.speed <= 1000:
        raise refused(f"--speed must be in (0, 1000], not {args.speed:g}")
    if args.duration is not None and not args.duration > 0:
        raise refused(f"--duration must be positive, not {args.duration:g}")
    setup = load(args.file)
    out = Path(args.out) if args.out else Path(f"{setup.scenario.name}.mp4")
    prepare_video(out, refused)
    from .render import render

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
    print(
        f"wrote {result.path} ({result.frames} frames, {args.width}x{args.height}, "
        f"{args.fps:g} fps, t = 0-{result.end_time:g} s)"
    )
    if result.diverged:
        print(f"coopmj: video stopped: {result.diverged}", file=sys.stderr)
        return 1
    return 0


def add_view_parser(sub, load, refused) -> None:
    p = sub.add_parser(
        "view",
        help="live browser viewer of a scenario (viser), or replay of a run directory",
        description="Serve a browser viewer: simulate FILE live (play, pause, step, reset, "
        "speed), or play back RUN_DIR with a time slider. Runs until Ctrl-C.",
    )
    p.add_argument("file", nargs="?", help="scenario YAML file to simulate live")
    p.add_argument("--replay", metavar="RUN_DIR", help="a run directory written by `coopmj run`")
    p.add_argument(
        "--port",
        type=int,
        default=8080,
        help="port (default 8080; the next free one if taken, 0: any free port)",
    )
    p.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to bind (default 127.0.0.1, this machine only; 0.0.0.0: all)",
    )
    # Bounded runs for scripts and tests: stop after this many seconds of wall time.
    p.add_argument("--max-seconds", type=float, help=argparse.SUPPRESS)
    p.set_defaults(func=lambda args: _cmd_view(args, load, refused))


def _cmd_view(args, load, refused) -> int:
    if (args.file is None) == (args.replay is None):
        raise refused("view needs a scenario FILE or --replay RUN_DIR (one of them)")
    if not 0 <= args.port <= 65535:
        raise refused(f"--port must be in 0-65535, not {args.port}")
    from .viewer import load_replay, serve

    if args.replay is not None:
        run_dir = Path(args.replay)
        missing = [f for f in ("timeseries.npz", "scenario.yaml") if not (run_dir / f).is_file()]
        if not run_dir.is_dir():
            raise refused(f"--replay {run_dir}: no such directory")
        if missing:
            raise refused(f"--replay {run_dir}: not a run directory (no {', '.join(missing)})")
        try:
            setup, series = load_replay(run_dir)
        except (ValueError, OSError, KeyError) as exc:  # ScenarioError is a ValueError
            raise refused(f"--replay {run_dir}: {exc}") from None
        if len(series) == 0:
            raise refused(f"--replay {run_dir}: the run recorded no samples")
        name = f"{setup.scenario.name} (replay of {run_dir.name})"
        return serve(
            setup,
            name=name,
            replay=series,
            host=args.host,
            port=args.port,
            max_seconds=args.max_seconds,
        )
    setup = load(args.file)
    return serve(
        setup,
        name=setup.scenario.name,
        host=args.host,
        port=args.port,
        max_seconds=args.max_seconds,
    )
