"""``coopmj compare``: run scenarios and variants of them, print one markdown table row each.

With ``--out DIR`` every row's run directory is kept under ``DIR/runs/`` (the layout of
``coopmj run``'s), with the table as ``table.csv`` and ``table.json`` and overlay figures
of all rows (:mod:`coopmj.figures.overlay`). ``DIR`` is written like a run directory: staged
beside it and moved into place when the last row and the table are written, so it is whole
or absent (an interrupted comparison leaves nothing).

Exit status 1 when any row fails: its ``expect`` failed, or the run diverged (as ``coopmj
run`` exits 1 for both); stderr names each such row.
"""

from __future__ import annotations

import argparse
import csv
import json
import re
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import CliError
from .load import load_setup

if TYPE_CHECKING:
    from ..figures.overlay import OverlayRow
    from ..scenario.build import Setup
    from ..sim.metrics import RunMetrics
    from ..sim.output import RunDirectory

__all__ = ["COLUMNS", "FIELDS", "add_parser", "table_row"]

COLUMNS = [
    "scenario",
    "variant",
    "formation error, last 10 % max [m]",
    "centroid error, last 10 % max [m]",
    "formation error, final [m]",
    "control steps at torque limit",
    "peak wheel slip [m/s]",
    "expect",
]
"""The printed table's columns."""

FIELDS = [
    "row",
    "scenario",
    "file",
    "variant",
    "run_dir",
    "formation_error_tail_max",
    "centroid_error_tail_max",
    "formation_error_final",
    "centroid_error_final",
    "heading_error_final",
    "torque_peak",
    "torque_saturation_fraction",
    "wheel_slip_peak",
    "settling_time_s",
    "expect_passed",
    "completed",
    "diverged",
    "sim_time_s",
    "wall_time_s",
]
"""The keys of each row of ``table.json`` and the columns of ``table.csv``, in order: the
printed columns unformatted, plus the run's settling time, peak torque and timings. Values
are the run's ``metrics.json`` values (errors in m, times in s, torques in N m, fractions
in [0, 1]); ``torque_saturation_fraction`` and ``wheel_slip_peak`` are null (CSV: empty)
on the ideal plant."""


def table_row(
    index: int, file: str, overrides: list[str], metrics: RunMetrics, run_dir: str | None
) -> dict[str, Any]:
    """One row of ``table.json`` (:data:`FIELDS`)."""
    m: dict[str, Any] = dict(metrics)
    row: dict[str, Any] = {
        "row": index,
        "scenario": m["scenario"],
        "file": file,
        "variant": "; ".join(overrides),
        "run_dir": run_dir,
    }
    row.update({k: m.get(k) for k in FIELDS if k not in row})
    return row


def _markdown(row: dict[str, Any]) -> str:
    def g(x: float | None, scale: float = 1.0, unit: str = "") -> str:
        return "-" if x is None else f"{scale * x:.3g}{unit}"

    sat = row["torque_saturation_fraction"]
    cells = [
        row["scenario"],
        row["variant"] or "-",
        g(row["formation_error_tail_max"]),
        g(row["centroid_error_tail_max"]),
        g(row["formation_error_final"]),
        "-" if sat is None else f"{100 * sat:.2g} %",
        g(row["wheel_slip_peak"]),
        {None: "-", True: "pass", False: "fail"}[row["expect_passed"]],
    ]
    return "| " + " | ".join(cells) + " |"


def _failure(row: dict[str, Any]) -> str | None:
    """Why the row fails the comparison, or None."""
    if row["diverged"]:
        return f"diverged ({row['diverged']})"
    if row["expect_passed"] is False:
        return "failed its expect" + ("" if row["completed"] else " (did not complete)")
    return None


def _slug(k: int, setup: Setup, overrides: list[str]) -> str:
    """``runs/<NN>-<scenario>[-<variant>]``: a file name from the row's overrides."""
    name = f"{k:02d}-{setup.scenario.name}"
    if overrides:
        name += "-" + "_".join(overrides)
    return re.sub(r"[^A-Za-z0-9._=+-]+", "_", name)[:80]


def _write_table(rows: list[dict[str, Any]], out: Path) -> None:
    # The stdlib's csv rather than the sweep's pandas writer: pandas is an optional extra
    # (``sweep``), and this table is a few plain rows.
    from ..sim.json_safe import json_safe

    safe = [json_safe(r) for r in rows]
    (out / "table.json").write_text(json.dumps(safe, indent=2) + "\n")
    with open(out / "table.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=FIELDS)
        writer.writeheader()
        writer.writerows({k: "" if v is None else v for k, v in r.items()} for r in safe)


def _out_dir(args) -> RunDirectory | None:
    if not args.out:
        return None
    from ..sim.output import OutputError, RunDirectory

    try:
        return RunDirectory(Path(args.out), force=args.force)
    except OutputError as exc:
        raise CliError(f"--out {exc}") from None


def _cmd_compare(args) -> int:
    from ..sim.runner import simulate

    if args.force and not args.out:
        raise CliError("--force replaces an --out directory; give --out DIR")
    jobs = [(f, []) for f in args.files] + [
        (f, [kv for kv in v.split(";") if kv]) for v in args.variant for f in args.files
    ]
    setups = [(f, o, load_setup(f, o)) for f, o in jobs]  # refuse bad input before running any
    out = _out_dir(args)  # and an --out that cannot be written
    print("| " + " | ".join(COLUMNS) + " |")
    print("|" + "---|" * len(COLUMNS), flush=True)
    rows: list[dict[str, Any]] = []
    overlays: list[OverlayRow] = []
    try:
        for k, (file, overrides, setup) in enumerate(setups, start=1):
            result = simulate(setup, progress=None)
            run_dir = None
            if out is not None:
                run_dir = _keep_run(out, k, setup, overrides, result, overlays, args.no_figures)
            rows.append(table_row(k, file, overrides, result.metrics, run_dir))
            del result  # one row's series in memory at a time
            print(_markdown(rows[-1]), flush=True)
        if out is not None:
            out.write_files(lambda d: _finish(d, rows, overlays, figures=not args.no_figures))
    except BaseException:
        if out is not None:
            out.discard()
        raise
    if out is not None:
        print(f"wrote {out.path}")
    failed = [(r, why) for r in rows if (why := _failure(r)) is not None]
    for r, why in failed:
        variant = f" with {r['variant']}" if r["variant"] else ""
        print(f"coopmj: compare: row {r['row']}, {r['file']}{variant}: {why}", file=sys.stderr)
    return 1 if failed else 0


def _keep_run(out, k, setup, overrides, result, overlays, no_figures) -> str:
    """Write the row's run directory under the staged ``--out`` and keep its overlay
    series; returns its path relative to ``--out``."""
    from ..figures.overlay import reduce_run
    from ..sim.output import OutputError, RunDirectory

    rel = Path("runs") / _slug(k, setup, overrides)
    figures = None
    if not no_figures:
        from ..figures.write import run_figures

        figures = run_figures(setup, result)
    try:
        RunDirectory(out.staging / rel).write(setup, result, figures=figures)
    except OutputError as exc:
        raise CliError(f"--out {exc}") from None
    e = setup.scenario.expect
    label = f"{k}: {setup.scenario.name}" + (f"; {'; '.join(overrides)}" if overrides else "")
    overlays.append(
        reduce_run(
            label[:70],
            result.timeseries,
            formation_bound=None if e is None else e.formation_error_below,
            centroid_bound=None if e is None else e.centroid_error_below,
            torque_limit=setup.scenario.robots.torque_limit,
        )
    )
    return rel.as_posix()


def _finish(d: Path, rows, overlays, *, figures: bool) -> None:
    _write_table(rows, d)
    if figures:
        from ..figures.overlay import write_overlays  # matplotlib: only here

        write_overlays(overlays, d)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``compare`` on the ``coopmj`` subparsers."""
    c = sub.add_parser(
        "compare",
        help="run scenarios (and variants of them) and print a table; exit 1 if a row fails",
    )
    c.add_argument("files", nargs="+")
    c.add_argument(
        "--variant",
        action="append",
        default=[],
        metavar="KEY=VALUE[;KEY=VALUE]",
        help="also run each file with these overrides (repeatable)",
    )
    c.add_argument(
        "--out",
        help="keep every row's run directory under DIR/runs/, the table as table.csv and "
        "table.json, and overlay figures; new or empty, written whole at the end or not at all",
    )
    c.add_argument("--force", action="store_true", help="replace a non-empty --out directory")
    c.add_argument("--no-figures", action="store_true", help="with --out: skip the PNG figures")
    c.set_defaults(func=_cmd_compare)
