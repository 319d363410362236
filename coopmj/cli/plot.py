"""``coopmj plot RUN_DIR``: every figure of a run drawn again from its run directory alone
(``scenario.yaml``, ``timeseries.npz``, ``metrics.json``), in another format or after the
figures changed. matplotlib is imported only when the command runs."""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
from pathlib import Path

from .errors import CliError

__all__ = ["add_parser"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``plot`` on the ``coopmj`` subparsers."""
    p = sub.add_parser(
        "plot",
        help="draw a run directory's figures again (png, pdf or svg)",
        description="Draw every figure of a run directory written by `coopmj run` from its "
        "scenario.yaml, timeseries.npz and metrics.json. They replace the figures of the same "
        "names only once every one is drawn.",
    )
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run directory written by `coopmj run`")
    p.add_argument("--format", default="png", help="file format: png (default), pdf or svg")
    p.add_argument("--out", metavar="DIR", help="write the figures here (default: RUN_DIR)")
    p.set_defaults(func=_cmd_plot)


def _metrics(path: Path) -> dict:
    try:
        metrics = json.loads(path.read_text())
    except OSError as exc:
        raise CliError(f"{path}: cannot read: {exc.strerror}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise CliError(f"{path}: not JSON ({exc})") from None
    if not isinstance(metrics, dict):
        raise CliError(f"{path}: not a JSON object (the metrics.json `coopmj run` writes)")
    return metrics


def _cmd_plot(args: argparse.Namespace) -> int:
    from ..figures.formats import format_error

    if (refusal := format_error(args.format)) is not None:
        raise CliError(refusal)
    run_dir = Path(args.run_dir)
    from ..viz.replay import ReplayError, load_replay

    try:
        setup, series = load_replay(run_dir)
    except ReplayError as exc:
        raise CliError(f"{run_dir}: {exc}") from None
    if len(series) < 2:
        raise CliError(f"{run_dir}: timeseries.npz has {len(series)} sample; nothing to draw")
    if not (run_dir / "metrics.json").is_file():
        raise CliError(f"{run_dir}: not a run directory (no metrics.json)")
    metrics = _metrics(run_dir / "metrics.json")
    out = Path(args.out) if args.out else run_dir
    if out.exists() and not out.is_dir():
        raise CliError(f"--out {out} exists and is not a directory")
    from ..figures.write import FigureInputs, write_figures

    try:
        out.mkdir(parents=True, exist_ok=True)
        # Drawn in a hidden sibling, then renamed over the old figures: an error or an
        # interrupt leaves the previous figures, not half of a new set.
        staging = Path(tempfile.mkdtemp(prefix=".plot-", dir=out))
    except OSError as exc:
        raise CliError(f"--out {out}: cannot write: {exc.strerror}") from None
    try:
        names = write_figures(series, FigureInputs.of(setup, metrics), staging, args.format)
        for name in names:
            os.replace(staging / name, out / name)
    except OSError as exc:
        raise CliError(f"cannot write {exc.filename or out}: {exc.strerror}") from None
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    print(f"wrote {len(names)} figures in {out}: {', '.join(names)}")
    return 0
