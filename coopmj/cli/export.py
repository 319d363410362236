"""``coopmj export RUN_DIR --format csv|mat``: a run's ``timeseries.npz`` for other tools.

``csv`` writes a directory of two tidy tables, split by what a row is:

- ``samples.csv``: one row per sample, the series of shape (n,) and (n, k) (time, errors,
  Lyapunov functions, the reference pose as ``reference_x`` ...);
- ``robots.csv``: one row per sample and robot (``time``, ``robot``, then ``pose_x``,
  ``pose_y``, ``pose_theta``, ``torque_right`` ...: every (n, m) and (n, m, k) series);
- ``links.csv``, only with a network model (docs/network.md): one row per sample and link
  (``time``, ``link``, the link's robots ``links_i``, ``links_j``, then ``link_active``,
  ``message_age_at_i`` ...: every (n, e) and (n, e, k) series);
- ``columns.csv``: each column's file, array, unit and meaning (from the same description
  as ``timeseries.json``, :mod:`coopmj.sim.series_doc`).

Two tables rather than one per array (twenty files, m times k columns each) or one long
table (every per-sample value repeated m times): each loads with one ``read_csv`` and the
two join on ``time``. Values are written with 17 significant digits, so they read back
bit for bit.

``mat`` writes one MATLAB file (``scipy.io.savemat``, format 5): every array under its own
name, (n,) ones as columns, and a struct ``units`` with each array's unit. scipy is
imported by this command only.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import CliError

if TYPE_CHECKING:
    from ..sim.timeseries import Timeseries

__all__ = ["add_parser", "csv_tables"]


def _load(run_dir: Path) -> Timeseries:
    from ..sim.timeseries import Timeseries

    if not run_dir.is_dir():
        what = "is not a directory" if run_dir.exists() else "does not exist"
        raise CliError(f"{run_dir} {what}; allowed: a run directory (coopmj run --out)")
    npz = run_dir / "timeseries.npz"
    if not npz.is_file():
        raise CliError(f"{run_dir} holds no timeseries.npz; allowed: a run directory")
    try:
        return Timeseries.load(npz)
    except (ValueError, OSError) as exc:
        raise CliError(f"{run_dir}: {exc}") from None


def _columns(name: str, d: dict[str, Any]) -> list[tuple[str, str]]:
    """(column, unit) of an array's entries along its last axis."""
    unit, comps = d["unit"], d["components"]
    if comps is None:
        return [(name, unit)]
    units = unit if isinstance(unit, list) else [unit] * len(comps)
    return [(f"{name}_{c}", u) for c, u in zip(comps, units, strict=True)]


def csv_tables(ts: Timeseries) -> dict[str, tuple[list[str], Any]]:
    """``samples``, ``robots``, ``links`` (with a network model) and ``columns``: each a
    header and its rows (a 2-D float array, a list of string rows for ``columns``)."""
    import numpy as np

    from ..sim.series_doc import describe

    described = describe()
    n, m = len(ts), int(ts.pose.shape[1])
    samples: list[tuple[str, np.ndarray]] = []
    robots: list[tuple[str, np.ndarray]] = [
        ("time", np.repeat(ts.time, m)),
        ("robot", np.tile(np.arange(m, dtype=float), n)),
    ]
    e = 0 if ts.links is None else len(ts.links)
    links: list[tuple[str, np.ndarray]] = [
        ("time", np.repeat(ts.time, e)),
        ("link", np.tile(np.arange(e, dtype=float), n)),
    ]
    info = [["file", "column", "array", "unit", "meaning"]]
    info.append(["robots.csv", "robot", "", "1", "robot index j, 0-based"])
    if e:
        info.append(["links.csv", "link", "", "1", "link index, 0-based (a row of links)"])
    for name, a in ts.arrays().items():
        d = described[name]
        per_robot = len(d["shape"]) > 1 and d["shape"][1] == "m"
        if d["shape"][0] == "e":  # the links themselves: beside every sample's rows
            flat, target, file = np.tile(a, (n, 1)), links, "links.csv"
        elif len(d["shape"]) > 1 and d["shape"][1] == "e":
            flat, target, file = a.reshape(n * e, -1), links, "links.csv"
        elif per_robot:
            flat, target, file = a.reshape(n * m, -1), robots, "robots.csv"
        else:
            flat, target, file = a.reshape(n, -1), samples, "samples.csv"
        for k, (column, unit) in enumerate(_columns(name, d)):
            target.append((column, flat[:, k]))
            info.append([file, column, name, unit, d["meaning"]])
        if name == "time":  # also the key of robots.csv (and links.csv), listed there
            info.insert(1, ["robots.csv", "time", "time", d["unit"], d["meaning"]])
            if e:
                info.insert(2, ["links.csv", "time", "time", d["unit"], d["meaning"]])
    tables: dict[str, tuple[list[str], Any]] = {
        "samples": ([c for c, _ in samples], np.column_stack([v for _, v in samples])),
        "robots": ([c for c, _ in robots], np.column_stack([v for _, v in robots])),
    }
    if e:
        tables["links"] = ([c for c, _ in links], np.column_stack([v for _, v in links]))
    tables["columns"] = (info[0], info[1:])
    return tables


def _write_csv(ts: Timeseries, out: Path) -> None:
    import csv

    import numpy as np

    tables = csv_tables(ts)
    for name in ("samples", "robots", "links"):
        if name not in tables:
            continue
        header, values = tables[name]
        np.savetxt(
            out / f"{name}.csv",
            values,
            fmt="%.17g",
            delimiter=",",
            header=",".join(header),
            comments="",
        )
    header, rows = tables["columns"]
    with open(out / "columns.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)


def _write_mat(ts: Timeseries, path: Path) -> None:
    from scipy.io import savemat

    from ..sim.series_doc import describe

    described = describe()
    arrays = ts.arrays()
    units = {}
    for name in arrays:
        unit = described[name]["unit"]
        units[name] = ", ".join(unit) if isinstance(unit, list) else unit
    savemat(
        path, {**arrays, "units": units}, oned_as="column", do_compression=True, appendmat=False
    )


def _cmd_export(args) -> int:
    run_dir = Path(args.run_dir)
    csv = args.format == "csv"
    out = Path(args.out) if args.out else run_dir / ("csv" if csv else "timeseries.mat")
    ts = _load(run_dir)  # refuse a bad run directory before touching --out
    if csv:
        from ..sim.output import OutputError, RunDirectory

        try:  # the same whole-or-nothing directory as a run's
            RunDirectory(out, force=args.force).write_files(lambda d: _write_csv(ts, d))
        except OutputError as exc:
            raise CliError(f"--out {exc}") from None
    else:
        _replace_file(out, args.force, lambda p: _write_mat(ts, p))
    print(f"wrote {out}")
    return 0


def _replace_file(out: Path, force: bool, write) -> None:
    """Write ``out`` through a temporary sibling renamed into place (whole or absent), as
    the sweep writes its files (:func:`coopmj.sweep.execute.replace_atomically`)."""
    from ..sweep.execute import replace_atomically

    if out.is_dir() or out.is_symlink():
        raise CliError(f"--out {out} is a directory or a link; allowed: a file name")
    if out.exists() and not force:
        raise CliError(f"--out {out} exists; allowed: a new file (--force replaces it)")
    if not out.parent.is_dir():
        raise CliError(f"--out {out}: folder {out.parent} does not exist")
    try:
        replace_atomically(out, write)
    except OSError as exc:
        raise CliError(f"--out cannot write {out}: {exc.strerror}") from None


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``export`` on the ``coopmj`` subparsers."""
    e = sub.add_parser(
        "export", help="write a run's timeseries.npz as CSV tables or a MATLAB .mat file"
    )
    e.add_argument("run_dir", metavar="RUN_DIR", help="a run directory (coopmj run --out)")
    e.add_argument(
        "--format",
        required=True,
        choices=["csv", "mat"],
        help="csv: samples.csv, robots.csv and columns.csv in a directory; mat: one file",
    )
    e.add_argument(
        "--out", help="default RUN_DIR/csv/ or RUN_DIR/timeseries.mat; written whole or not at all"
    )
    e.add_argument("--force", action="store_true", help="replace an existing --out")
    e.set_defaults(func=_cmd_export)
