"""``coopmj view``: the browser viewer (viser), of a scenario simulated live or of a run
directory played back.

viser is imported only when the command runs.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .errors import CliError
from .load import load_setup

__all__ = ["add_parser"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``view`` on the ``coopmj`` subparsers."""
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
    p.set_defaults(func=_cmd_view)


def _cmd_view(args: argparse.Namespace) -> int:
    if (args.file is None) == (args.replay is None):
        raise CliError("view needs a scenario FILE or --replay RUN_DIR (one of them)")
    if not 0 <= args.port <= 65535:
        raise CliError(f"--port must be in 0-65535, not {args.port}")
    if args.replay is not None:
        from ..viz.replay import ReplayError, load_replay

        run_dir = Path(args.replay)
        try:
            setup, series = load_replay(run_dir)
        except ReplayError as exc:
            raise CliError(f"--replay {run_dir}: {exc}") from None
        from ..viz.viewer import serve  # viser: only once there is something to serve

        name = f"{setup.scenario.name} (replay of {run_dir.name})"
        return serve(
            setup,
            name=name,
            replay=series,
            host=args.host,
            port=args.port,
            max_seconds=args.max_seconds,
        )
    setup = load_setup(args.file)
    from ..viz.viewer import serve

    return serve(
        setup,
        name=setup.scenario.name,
        host=args.host,
        port=args.port,
        max_seconds=args.max_seconds,
    )
