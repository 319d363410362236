"""A run directory read for playback (``coopmj view --replay RUN_DIR``).

Everything that can be wrong with a directory handed over by hand is refused as one
:class:`ReplayError` naming the file and what is wrong: a missing directory or file, a
``timeseries.npz`` that is not an npz archive (truncated, a single ``.npy``, text),
arrays of Python objects or of text, arrays larger than the scenario records or of other
robots than ``scenario.yaml`` has, a series that does not match itself
(:class:`coopmj.sim.timeseries.Timeseries`), sample times that do not increase.

The archive's ``.npy`` headers are read (numpy's own reader) before any array is, so that
a file whose header claims a huge shape is refused from the scenario's own numbers, not by
allocating it.
"""

from __future__ import annotations

import math
import zipfile
import zlib
from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.lib import format as npy

from ..sim.timeseries import Timeseries

if TYPE_CHECKING:
    from ..scenario.build import Setup

__all__ = ["ReplayError", "load_replay"]

SCENARIO, SERIES = "scenario.yaml", "timeseries.npz"
NUMERIC = "biuf"
"""dtype kinds a series may have: bool, integers, floats."""


class ReplayError(ValueError):
    """A run directory cannot be played back; the message names the file."""


def load_replay(run_dir: Path) -> tuple[Setup, Timeseries]:
    """The setup (from ``scenario.yaml``) and time series (``timeseries.npz``) of a run
    directory written by ``coopmj run``.

    Raises
    ------
    ReplayError
        The directory, or a file in it, cannot be played back: the message says which and
        why, in one line.
    """
    from ..scenario import ScenarioError, build, load_scenario

    run_dir = Path(run_dir)
    if not run_dir.exists():
        raise ReplayError("no such directory")
    if not run_dir.is_dir():
        raise ReplayError("not a directory (a run directory written by `coopmj run`)")
    missing = [f for f in (SERIES, SCENARIO) if not (run_dir / f).is_file()]
    if missing:
        raise ReplayError(f"not a run directory (no {', '.join(missing)})")
    try:
        setup = build(load_scenario(run_dir / SCENARIO))
    except ScenarioError as exc:
        raise ReplayError(f"{SCENARIO}: {exc}") from None
    except OSError as exc:
        raise ReplayError(f"{SCENARIO}: cannot read: {exc.strerror}") from None
    series = _load_series(run_dir / SERIES, setup)
    if len(series) == 0:
        raise ReplayError(f"{SERIES}: the run recorded no samples")
    return setup, series


def _load_series(path: Path, setup: Setup) -> Timeseries:
    from ..sim.runner import record_times

    try:
        shapes = _shapes(path)
        n_max, m = len(record_times(setup)), setup.size
        # e: the scenario's links or, for a record whose scenario has no network model, at
        # most one link per pair of robots
        e = m * (m - 1) // 2 if setup.links is None else len(setup.links)
        _check_sizes(shapes, n_max, m, e)
        series = Timeseries.load(path)
    except ReplayError as exc:
        raise ReplayError(f"{path.name}: {exc}") from None
    except ValueError as exc:  # Timeseries.load: its message names the file already
        raise ReplayError(str(exc)) from None
    except OSError as exc:
        raise ReplayError(f"{path.name}: cannot read: {exc.strerror or exc}") from None
    t = series.time
    if not (np.isfinite(t).all() and (np.diff(t) > 0).all()):
        raise ReplayError(f"{path.name}: time is not finite and increasing")
    return series


def _shapes(path: Path) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """Shape and dtype of each series in the archive, from the ``.npy`` headers alone."""
    names = {f.name for f in fields(Timeseries)}
    if not zipfile.is_zipfile(path):
        with open(path, "rb") as file:
            start = file.read(len(npy.MAGIC_PREFIX))
        what = (
            "a single .npy array"
            if start == npy.MAGIC_PREFIX
            else "a damaged or truncated zip file"
            if start.startswith(b"PK\x03\x04")
            else "not a zip file"
        )
        raise ReplayError(f"{what}; allowed: an npz archive (a zip of .npy arrays)")
    out = {}
    try:
        with zipfile.ZipFile(path) as archive:
            for info in archive.infolist():
                name = info.filename.removesuffix(".npy")
                if name not in names or not info.filename.endswith(".npy"):
                    continue  # not a series: Timeseries.load ignores it too
                with archive.open(info) as f:
                    out[name] = _header(f, name)
    except (zipfile.BadZipFile, zlib.error, EOFError) as exc:
        raise ReplayError(f"damaged npz archive ({exc})") from None
    return out


def _header(f, name: str) -> tuple[tuple[int, ...], np.dtype]:
    readers = {(1, 0): npy.read_array_header_1_0, (2, 0): npy.read_array_header_2_0}
    try:
        version = npy.read_magic(f)
        if version not in readers:
            raise ValueError(f"format version {version}; allowed: 1.0 or 2.0")
        shape, _fortran, dtype = readers[version](f)
    except ValueError as exc:
        raise ReplayError(f"{name}: not a readable .npy array ({exc})") from None
    if dtype.hasobject or dtype.kind not in NUMERIC:
        raise ReplayError(f"{name} holds {dtype} data; allowed: numbers (no objects, no text)")
    return shape, dtype


def _check_sizes(shapes: dict, n_max: int, m: int, e: int = 0) -> None:
    """Refuse, before anything is read, a series of other robots than the scenario's or one
    larger than its field can be in a run of this scenario (``n_max`` samples of ``m``
    robots and ``e`` network links); the exact shapes are :class:`Timeseries`'s to check
    once read."""
    pose = shapes.get("pose", ((), None))[0]
    if len(pose) == 3 and pose[1] != m:
        raise ReplayError(f"{pose[1]} robots, but {SCENARIO} has {m}")
    spec = {f.name: f.metadata["shape"] for f in fields(Timeseries)}
    sizes = {"n": n_max, "m": m, "e": e}
    for name, (shape, _dtype) in shapes.items():
        most = math.prod(sizes.get(d, 0) if isinstance(d, str) else d for d in spec[name])
        first = sizes.get(spec[name][0], n_max) if isinstance(spec[name][0], str) else n_max
        if len(shape) == 0 or shape[0] > first or math.prod(shape) > most:
            links = f", at most {e} links" if "e" in spec[name] else ""
            raise ReplayError(
                f"{name} has shape {shape}: larger than a run of {SCENARIO} records "
                f"({n_max} samples of {m} robots{links})"
            )
