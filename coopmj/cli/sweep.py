"""``coopmj sweep SPEC.yaml``: run a grid of scenario variants, resumably, and summarise it."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import CliError

__all__ = ["add_parser"]

DESCRIPTION = (
    "Run every point of a sweep spec (a base scenario plus axes, see coopmj/sweep/spec.py) in "
    "its own process, store each as it finishes, and write results.csv, results.parquet, "
    "summary.json and summary.png. Points already stored in the output folder are not run "
    "again, so an interrupted sweep resumes with the same command."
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


def _require(*modules: str, extra: str) -> None:
    import importlib.util

    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        raise CliError(f"sweep needs {', '.join(missing)}: pip install 'coopmj[{extra}]'")


def _cmd_sweep(args: argparse.Namespace) -> int:
    from ..sweep.spec import SpecError, load_spec

    if args.scheduler and args.workers:
        raise CliError("--workers sets the local pool; with --scheduler the cluster's workers run")
    _require("pandas", "pyarrow", extra="sweep")
    if args.scheduler:
        _require("distributed", extra="dask")
    try:
        spec = load_spec(args.spec)
    except SpecError as exc:
        raise CliError(f"{args.spec}: {exc}") from None

    import yaml

    from ..sweep.execute import PointStore, connect, run_dask, run_local, run_points

    out = Path(args.out) if args.out else Path("runs") / "sweeps" / spec.name
    if args.dry_run:
        store = PointStore(out) if (out / "points").is_dir() else None
        done = store.done(spec.points) if store else set()
        print(
            f"{args.spec}: ok, {len(spec.points)} points over {', '.join(spec.axis_keys)}; "
            f"{len(done)} already done in {out}"
        )
        return 0
    client = None
    if args.scheduler:
        try:
            client = connect(args.scheduler)
        except (OSError, ValueError) as exc:
            raise CliError(f"--scheduler {args.scheduler}: cannot connect: {exc}") from None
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
    stopped = None
    try:
        runner = run_dask(todo, client) if client else run_local(todo, args.workers)
        if todo:
            run_points(store, runner, on_row=lambda _row: bar.update())
        elif client:
            client.close()
    except KeyboardInterrupt:
        stopped = "interrupted"
    except BrokenProcessPool:
        stopped = "stopped: a worker process died (out of memory? a crash in MuJoCo?)"
    finally:
        bar.close()
        rows, summary = _finish(spec, store, out)  # also when stopped: the table so far
    if stopped:
        print(
            f"coopmj: sweep {stopped}; {summary['finished']} of {summary['points']} points stored "
            f"in {out}, the same command resumes",
            file=sys.stderr,
        )
        if stopped == "interrupted":
            raise KeyboardInterrupt
        return 1
    print(_text(summary), flush=True)
    failed = [r for r in rows if r.get("error")]
    for r in failed[:5]:
        print(f"coopmj: point {r['point']} failed: {r['error']}", file=sys.stderr)
    print(f"wrote {out}")
    return 1 if summary["errors"] else 0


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
