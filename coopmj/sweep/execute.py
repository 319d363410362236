"""Running the points: one process per run (a local pool, or a Dask cluster through
:mod:`.cluster`), each finished point stored at once so an interrupted sweep resumes where
it stopped.

Storage: ``<out>/points/<key>.json`` per finished point, written to a temporary name and
renamed (atomic), so a kill -9 loses at most the points that were running. ``key`` hashes
the point's resolved scenario and thresholds: a point is "done" when its file exists and
holds no ``error``; changing the spec's values changes the keys of the points it affects.
``results.csv`` and ``results.parquet`` are rebuilt from these files after every run.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import threading
import time
from collections.abc import Callable, Generator, Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

# A point's convergence time is run's settling_time_s, with the sweep's thresholds.
from ..sim.convergence import settling_time as convergence_time
from .spec import Point

if TYPE_CHECKING:
    from ..sim.timeseries import Timeseries

__all__ = [
    "PointStore",
    "convergence_time",
    "failed_row",
    "flatten_metrics",
    "replace_atomically",
    "run_local",
    "run_point",
    "run_points",
]

ERRORS: dict[str, Callable[[Timeseries], np.ndarray]] = {
    "formation_error_below": lambda ts: ts.formation_error,
    "centroid_error_below": lambda ts: ts.centroid_error,
}
COLUMN = {
    "formation_error_below": "convergence_time",
    "centroid_error_below": "centroid_convergence_time",
}


def _stats(values: list) -> dict[str, float]:
    arr = np.asarray(values, dtype=float)
    if arr.size == 0 or not np.isfinite(arr).any():
        return {"min": math.nan, "mean": math.nan, "max": math.nan}
    return {
        "min": float(np.nanmin(arr)),
        "mean": float(np.nanmean(arr)),
        "max": float(np.nanmax(arr)),
    }


def flatten_metrics(metrics: Mapping[str, Any]) -> dict:
    """``metrics.json`` as scalar columns.

    Top-level scalars keep their names. ``expect`` becomes ``expect_after`` and
    ``expect_<error>_max_after`` / ``_below`` / ``_passed`` per check (``expect_passed`` is
    already top level). Each per-robot list becomes ``<name>_min`` / ``_mean`` / ``_max``,
    and the whole ``per_robot`` mapping is also kept as a JSON string in ``per_robot_json``.
    """
    row = {}
    for key, value in metrics.items():
        if key == "expect":
            if value is not None:
                row["expect_after"] = value["after"]
                for name, check in value["checks"].items():
                    for field, v in check.items():
                        row[f"expect_{name}_{field}"] = v
        elif key == "per_robot":
            for name, values in value.items():
                for stat, v in _stats(values).items():
                    row[f"{name}_{stat}"] = v
            row["per_robot_json"] = json.dumps(value)
        elif isinstance(value, (dict, list)):
            row[f"{key}_json"] = json.dumps(value)  # none today; kept scalar if one appears
        else:
            row[key] = value
    return row


def run_point(point: Point) -> dict:
    """Run one point (in a worker process) and return its table row. Never raises: a failure
    is returned as a row with ``error`` set, so one bad point cannot stop the sweep."""
    # Imported here so that a Dask worker only needs coopmj importable, nothing preloaded.
    from ..plants.mujoco_plant import mujoco_warnings
    from ..scenario import build, load_scenario
    from ..sim.runner import simulate

    row = _head(point)
    try:
        setup = build(load_scenario(point.scenario))
        with mujoco_warnings() as messages:
            result = simulate(setup, progress=False)
        row["mujoco_warnings"] = "; ".join(messages) or None
        ts, m = result.timeseries, result.metrics
        complete = m["completed"]
        for key, threshold in point.thresholds.items():
            row[f"{COLUMN[key]}_threshold"] = threshold
            error = ERRORS[key](ts)
            row[COLUMN[key]] = convergence_time(ts.time, error, threshold, complete)
        # Axis values win over a metric of the same name (e.g. an axis expect.after).
        row.update({k: v for k, v in flatten_metrics(m).items() if k not in row})
        row["error"] = None
    except Exception as exc:  # noqa: BLE001 - reported in the table, the sweep goes on
        row["error"] = f"{type(exc).__name__}: {exc}"
    row["finished_at"] = time.time()
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return row


def _head(point: Point) -> dict:
    return {"point": point.index, "key": point.key, **point.values}


def failed_row(point: Point, error: str) -> dict:
    """The row of a point that could not run where it was sent (its worker died, the cluster
    cancelled it): stored like a failed run, so the next run of the sweep retries it."""
    return {**_head(point), "error": error, "finished_at": time.time(), "worker": None}


def replace_atomically(path: Path, write: Callable[[Path], object]) -> None:
    """``write`` to a temporary name beside ``path``, then rename it there: atomic on POSIX,
    so readers (and a resumed sweep) see the file whole or absent, never half written."""
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)  # interrupted or failed: leave no half-written file
        raise


class PointStore:
    """Finished points of one output folder, one JSON file each."""

    def __init__(self, out: Path):
        self.dir = Path(out) / "points"
        self.dir.mkdir(parents=True, exist_ok=True)

    def _file(self, key: str) -> Path:
        return self.dir / f"{key}.json"

    def load(self, key: str) -> dict | None:
        try:
            return json.loads(self._file(key).read_text())
        except (OSError, ValueError):
            return None  # absent, or a file cut short by a crash outside our atomic rename

    def done(self, points: Iterable[Point]) -> set[str]:
        """Keys of points with a stored row and no error (errors are retried)."""
        return {
            p.key for p in points if (row := self.load(p.key)) is not None and not row.get("error")
        }

    def write(self, row: dict) -> None:
        replace_atomically(self._file(row["key"]), lambda p: p.write_text(json.dumps(row) + "\n"))

    def rows(self, points: Iterable[Point]) -> list[dict]:
        """Stored rows of these points in grid order (points of other specs are ignored);
        a row's point number is renumbered to this grid's."""
        out = []
        for p in points:
            row = self.load(p.key)
            if row is not None:
                out.append({**row, "point": p.index, **p.values})
        return out


def _init_worker() -> None:
    # Ctrl-C goes to the whole process group; the parent alone decides what to stop, so the
    # workers do not each print a traceback.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # tqdm (the runner's bar, disabled here) would create a multiprocessing lock, a named
    # semaphore that a worker terminated mid-point leaves behind for the resource tracker
    # to warn about at exit; a worker's bars are its own, so a thread lock is enough.
    from tqdm import tqdm

    tqdm.set_lock(threading.RLock())
    # A pool worker whose parent was killed (kill -9) would wait for work forever: leave then.
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, name="coopmj-parent-watch", daemon=True).start()


def run_local(points: list[Point], workers: int | None) -> Generator[dict, None, None]:
    """Rows as points finish, from a pool of ``workers`` processes (default: the cores)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    workers = workers or os.cpu_count() or 1
    # spawn: fresh interpreters, as on a cluster; fork would copy tqdm's and MuJoCo's threads.
    pool = ProcessPoolExecutor(
        max_workers=min(workers, len(points)) or 1,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=_init_worker,
    )
    finished = False
    try:
        futures = [pool.submit(run_point, p) for p in points]
        for future in as_completed(futures):
            yield future.result()
        finished = True
    finally:
        if finished:
            pool.shutdown(wait=True)  # idle workers: they exit at once
        else:
            _abandon(pool)


def _abandon(pool) -> None:
    """Stop a pool's workers now, abandoning the points they run (on an interrupt, or a
    worker that died): waiting for them would hold the exit for as long as a point takes."""
    terminate = getattr(pool, "terminate_workers", None)  # Python >= 3.14; shuts down too
    if terminate is not None:
        terminate()
        return
    # Before 3.14 there is no public way: take the processes before shutdown forgets them.
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        proc.terminate()
    for proc in processes:
        proc.join(timeout=5.0)


def run_points(
    store: PointStore,
    runner: Generator[dict, None, None],
    on_row: Callable[[dict], None] | None = None,
) -> None:
    """Store each row as it arrives (the table is rebuilt from the store afterwards)."""
    try:
        for row in runner:
            store.write(row)
            if on_row is not None:
                on_row(row)
    finally:
        runner.close()  # now, not at garbage collection: stops the pool on an interrupt
