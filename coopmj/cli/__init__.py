"""coopmj: validate, run, compare, plot, render, view and sweep cooperative-control scenarios,
and export their runs."""

from __future__ import annotations

import argparse
import sys

from . import compare, export, plot, render, run, signals, sweep, view
from .errors import CliError

__all__ = ["CliError", "main"]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="coopmj", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    run.add_parsers(sub)
    compare.add_parser(sub)
    plot.add_parser(sub)
    export.add_parser(sub)
    render.add_parser(sub)
    view.add_parser(sub)
    sweep.add_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    """Run one ``coopmj`` command.

    Parameters
    ----------
    argv
        The arguments after the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status: 0 done (and ``expect`` passed), 1 an ``expect`` failed or the run
        diverged, 2 bad input (a :class:`CliError`, printed as one line), 130 interrupted by
        Ctrl-C, 143 by SIGTERM (:mod:`.signals`).
    """
    args = _parser().parse_args(argv)
    with signals.handle_signals():
        try:
            return args.func(args)
        except CliError as exc:
            print(f"coopmj: error: {exc}", file=sys.stderr)
            return 2
        except BaseException:
            # An interrupt may surface as another exception (module docstring); without
            # one, a real error keeps its traceback.
            if signals.received() is None:
                raise
            print(f"coopmj: interrupted ({signals.name()})", file=sys.stderr)
            return signals.exit_status()
