"""``coopmj sweep SPEC.yaml``: run a grid of scenario variants, resumably, and summarise it."""

from __future__ import annotations

import argparse
import math
import sys
from contextlib import suppress
from pathlib import Path

from .errors import CliError
from .signals import Terminated

__all__ = ["add_parser"]

CONNECT_TIMEOUT = 20.0
"""Seconds to wait for the scheduler to answer at the start."""
DEFAULT_WORKER_TIMEOUT = 60.0
"""Seconds without any worker on the scheduler before the sweep gives up (--worker-timeout):
long enough for a worker's nanny to restart it or a batch system to bring new ones."""

DESCRIPTION = (
    "Run every point of a sweep spec (a base scenario plus axes, see coopmj/sweep/spec.py) in "
    "its own process, store each as it finishes, and write results.csv, results.parquet, "
    "summary.json and summary.png. Points already stored in the output folder are not run "
    "again, so an interrupted sweep resumes with the same command. A stop says in one line "
    "how many points are stored: Ctrl-C exits 130, SIGTERM 143, a lost Dask scheduler or no "
    "Dask worker for --worker-timeout seconds 1 (like a failed point); bad input exits 2."
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``sweep`` on the ``coopmj`` subparsers."""
    p = sub.add_parser(
        "sweep", help="run a parameter sweep (resumable) and summarise it", description=DESCRIPTION
    )
    p.add_argument("spec", help="sweep spec (YAML): base scenario, axes, ...")
    p.add_argument("--out", help="output folder (default runs/sweeps/<name>/)")
    p.add_argument(
        "--workers",
        type=_positive,
        metavar="N",
        help="local worker processes (default: one per core)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on this Dask distributed scheduler (e.g. tcp://host:8786) instead",
    )
    p.add_argument(
        "--worker-timeout",
        type=_seconds,
        metavar="S",
        help="with --scheduler: give up after S seconds without any worker "
        f"(default {DEFAULT_WORKER_TIMEOUT:g})",
    )
    p.add_argument(
        "--dry-run", action="store_true", help="check the spec, count the points, run none"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_sweep)


def _positive(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"got {text!r}; allowed: an integer >= 1")
    return n


def _seconds(text: str) -> float:
    try:
        s = float(text)
    except ValueError:
        s = math.nan
    if not (math.isfinite(s) and s > 0):
        raise argparse.ArgumentTypeError(f"got {text!r}; allowed: a number of seconds > 0")
    return s


def _require(*modules: str, extra: str) -> None:
    import importlib.util

    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        raise CliError(f"sweep needs {', '.join(missing)}: pip install 'coopmj[{extra}]'")


STOPS = {KeyboardInterrupt: ("interrupted", 130), Terminated: ("terminated", 143)}
# (exact types: Terminated is a KeyboardInterrupt, raised by .signals for SIGTERM)
"""A signal, what the one line calls it and the exit status (128 + the signal number)."""


def _cmd_sweep(args: argparse.Namespace) -> int:
    # SIGTERM raises Terminated (.signals, installed by main): before anything is stored
    # main says so in one line; afterwards _run says what is stored.
    from ..sweep.spec import SpecError, load_spec

    if args.scheduler and args.workers:
        raise CliError("--workers sets the local pool; with --scheduler the cluster's workers run")
    if args.worker_timeout is not None and not args.scheduler:
        raise CliError("--worker-timeout is for --scheduler (the local pool's workers are ours)")
    _require("pandas", "pyarrow", extra="sweep")
    if args.scheduler:
        _require("distributed", extra="dask")
    try:
        spec = load_spec(args.spec)
    except SpecError as exc:
        raise CliError(f"{args.spec}: {exc}") from None

    from ..sweep.execute import PointStore

    out = Path(args.out) if args.out else Path("runs") / "sweeps" / spec.name
    if args.dry_run:
        store = PointStore(out) if (out / "points").is_dir() else None
        done = store.done(spec.points) if store else set()
        print(
            f"{args.spec}: ok, {len(spec.points)} points over {', '.join(spec.axis_keys)}; "
            f"{len(done)} already done in {out}"
        )
        return 0
    client = _connect(args.scheduler) if args.scheduler else None
    try:
        return _run(args, spec, out, client)
    finally:
        if client is not None:  # closed already unless stopped before the points ran
            from ..sweep.cluster import close

            close(client)


def _run(args: argparse.Namespace, spec, out: Path, client) -> int:
    """Run the points not yet stored, then write the tables; the exit status."""
    import yaml

    from ..sweep.execute import PointStore, run_local, run_points

    store = PointStore(out)
    (out / "spec.yaml").write_text(spec.text)
    (out / "base.yaml").write_text(yaml.safe_dump(spec.base_scenario, sort_keys=False))
    done = store.done(spec.points)
    todo = [p for p in spec.points if p.key not in done]
    where = f"Dask scheduler {args.scheduler}" if client else "local processes"
    print(
        f"sweep {spec.name}: {len(spec.points)} points, {len(done)} already done in {out}, "
        f"running {len(todo)} on {where}",
        flush=True,
    )

    from concurrent.futures.process import BrokenProcessPool

    from tqdm import tqdm

    bar = tqdm(
        total=len(spec.points),
        initial=len(done),
        unit="point",
        desc=spec.name,
        disable=True if args.quiet else None,
        file=sys.stderr,
    )
    stopped: tuple[str, int] | None = None
    try:
        if client is not None:
            from ..sweep.cluster import ClusterLost, dask_log_to, run_dask

            log = out / "dask-client.log"
            timeout = DEFAULT_WORKER_TIMEOUT if args.worker_timeout is None else args.worker_timeout
            try:
                with dask_log_to(log):
                    run_points(
                        store, run_dask(todo, client, timeout), on_row=lambda _: bar.update()
                    )
            except ClusterLost as exc:
                more = f" (Dask's log: {log})" if log.exists() else ""
                stopped = (f"stopped: {exc} at {args.scheduler}{more}", 1)
        else:
            run_points(store, run_local(todo, args.workers), on_row=lambda _row: bar.update())
    except (KeyboardInterrupt, Terminated) as exc:
        stopped = STOPS[type(exc)]
    except BrokenProcessPool:
        stopped = ("stopped: a worker process died (out of memory? a crash in MuJoCo?)", 1)
    finally:
        bar.close()
    stopped_running = stopped is not None
    if not stopped_running:
        try:
            rows, summary = _finish(spec, store, out)
        except (KeyboardInterrupt, Terminated) as exc:
            stopped = STOPS[type(exc)]  # while writing the tables: the points are stored
    if stopped is not None:
        what, status = stopped
        print(
            f"coopmj: sweep {what}; {len(store.done(spec.points))} of {len(spec.points)} points "
            f"stored in {out}, the same command resumes",
            file=sys.stderr,
            flush=True,
        )
        if stopped_running:
            # The table so far, for a look before resuming; a second Ctrl-C skips it (the
            # next run rebuilds the tables from the stored points anyway).
            with suppress(KeyboardInterrupt, Terminated):
                _finish(spec, store, out)
        return status
    print(_text(summary), flush=True)
    failed = [r for r in rows if r.get("error")]
    for r in failed[:5]:
        print(f"coopmj: point {r['point']} failed: {r['error']}", file=sys.stderr)
    print(f"wrote {out}")
    return 1 if summary["errors"] else 0


def _connect(address: str):
    from ..sweep.cluster import check_address, connect

    try:
        check_address(address)
    except ValueError as exc:
        raise CliError(f"--scheduler {address}: {exc}") from None
    try:
        return connect(address, timeout=CONNECT_TIMEOUT)
    except OSError as exc:
        raise CliError(f"--scheduler {address}: cannot connect: {exc}") from None


def _finish(spec, store, out: Path) -> tuple[list[dict], dict]:
    from ..sweep.summary import summarize, to_frame, write_figure, write_summary, write_table

    rows = store.rows(spec.points)
    write_table(to_frame(rows, spec), out)
    summary = summarize(rows, spec)
    write_summary(summary, out)
    write_figure(rows, summary, out)
    return rows, summary


def _text(summary: dict) -> str:
    from ..sweep.summary import summary_text

    return summary_text(summary)
