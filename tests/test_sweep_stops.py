"""``coopmj sweep`` stopped from outside: a Dask scheduler killed mid-sweep, every worker
killed, SIGINT and SIGTERM, and scheduler addresses that cannot work. Each must end in one
line on stderr (what is stored, and that the same command resumes), with exit status 1 for
a lost cluster, 130 / 143 for the signals and 2 for a refused address; never a traceback.

The scheduler, the workers and the sweep are real processes (``python -m dask scheduler``,
``python -m dask worker``, ``python -m coopmj.cli``) killed with real signals.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from coopmj.sweep.execute import PointStore
from coopmj.sweep.spec import load_spec

from .test_sweep import _write_spec

AXES = {"seed": [0, 1, 2], "controller.initial_estimates.mass": [1.0, 4.0]}
N_POINTS = 6
DURATION = 100.0
"""Simulated seconds per point: about a quarter second of wall time on the ideal plant here,
which leaves the test time to stop the sweep between two points. At 4 s a point took 20 ms,
and CI's loaded host once stored every point between two polls of the store."""

STOP_WITHIN = 180.0
"""Seconds a stopped sweep may take to say so and exit: it writes its tables first (pandas,
matplotlib and a figure, seconds on a busy CI host; once, in a full suite run, more than
the 30 s this was before). A hang still fails here."""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(*args: str) -> subprocess.Popen:
    """A process in its own session (killed as a group, nanny and all)."""
    return subprocess.Popen(
        [sys.executable, *args],
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def _scheduler(port: int) -> subprocess.Popen:
    return _start("-m", "dask", "scheduler", "--port", str(port), "--no-dashboard")


def _worker(port: int) -> subprocess.Popen:
    return _start(
        "-m",
        "dask",
        "worker",
        f"tcp://127.0.0.1:{port}",
        "--nworkers",
        "1",
        "--nthreads",
        "1",
        "--no-nanny",
        "--no-dashboard",
    )


def _kill(*procs: subprocess.Popen) -> None:
    for proc in procs:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def _sweep(spec: Path, out: Path, *args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "coopmj.cli", "sweep", str(spec), "--out", str(out), "--quiet"]
        + list(args),
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _stored(out: Path) -> dict[str, float]:
    """Points stored done (a row with an error is retried, so it does not count)."""
    rows = {p.stem: json.loads(p.read_text()) for p in (out / "points").glob("*.json")}
    return {k: r["finished_at"] for k, r in rows.items() if not r.get("error")}


def _wait_stored(proc: subprocess.Popen, out: Path, n: int, within: float = 40.0) -> None:
    deadline = time.monotonic() + within
    while len(_stored(out)) < n:
        assert proc.poll() is None, f"the sweep ended first: {proc.communicate()}"
        assert time.monotonic() < deadline, "no point was stored in time"
        time.sleep(0.05)


def _one_line(err: str) -> str:
    assert "Traceback" not in err and "Exception ignored" not in err, err
    assert err.count("\n") == 1 and err.startswith("coopmj: "), err
    return err


@pytest.fixture
def spec(tmp_path) -> Path:
    return _write_spec(tmp_path, axes=AXES, duration=DURATION)


def test_lost_scheduler_one_line_and_same_command_resumes(tmp_path):
    # The sweep runs twice here; eight points leave time to kill the scheduler in between.
    spec = _write_spec(tmp_path, axes={**AXES, "seed": [0, 1, 2, 3]}, duration=DURATION)
    n_points = 8
    port, out = _free_port(), tmp_path / "out"
    address = f"tcp://127.0.0.1:{port}"
    # All three at once: the client and the worker retry until the scheduler answers.
    scheduler, worker = _scheduler(port), _worker(port)
    sweep = _sweep(spec, out, "--scheduler", address)
    try:
        _wait_stored(sweep, out, 1)
        scheduler.send_signal(signal.SIGKILL)
        _, err = sweep.communicate(timeout=STOP_WITHIN)
    finally:
        _kill(sweep, scheduler, worker)
    stored = _stored(out)
    assert 1 <= len(stored) < n_points
    assert sweep.returncode == 1, err
    _one_line(err)
    assert f"lost the Dask scheduler at {address}" in err
    assert f"{len(stored)} of {n_points} points stored in {out}, the same command resumes" in err

    # The same command, on a scheduler brought back at the same address, runs the rest only.
    scheduler, worker = _scheduler(port), _worker(port)
    sweep = _sweep(spec, out, "--scheduler", address)
    try:
        text, err = sweep.communicate(timeout=STOP_WITHIN)
    finally:
        _kill(sweep, scheduler, worker)
    assert sweep.returncode == 0, err
    assert f"{len(stored)} already done" in text
    again = _stored(out)
    assert len(again) == n_points
    assert all(again[k] == t for k, t in stored.items())  # not run again


def test_no_worker_left_gives_up_after_the_timeout(tmp_path, spec):
    port, out = _free_port(), tmp_path / "out"
    scheduler, worker = _scheduler(port), _worker(port)
    sweep = _sweep(spec, out, "--scheduler", f"tcp://127.0.0.1:{port}", "--worker-timeout", "2")
    try:
        _wait_stored(sweep, out, 1)
        worker_killed = time.monotonic()
        os.killpg(worker.pid, signal.SIGKILL)
        _, err = sweep.communicate(timeout=STOP_WITHIN)
        waited = time.monotonic() - worker_killed
    finally:
        _kill(sweep, scheduler, worker)
    stored = _stored(out)
    assert sweep.returncode == 1, err
    _one_line(err)
    assert "no Dask worker for 2 s" in err
    assert f"{len(stored)} of {N_POINTS} points stored in {out}, the same command resumes" in err
    assert waited >= 2.0  # it did wait the stated time for a worker to come back


def test_no_worker_at_all_gives_up(tmp_path, spec):
    port, out = _free_port(), tmp_path / "out"
    scheduler = _scheduler(port)
    sweep = _sweep(spec, out, "--scheduler", f"tcp://127.0.0.1:{port}", "--worker-timeout", "1")
    try:
        _, err = sweep.communicate(timeout=STOP_WITHIN)
    finally:
        _kill(sweep, scheduler)
    assert sweep.returncode == 1, err
    _one_line(err)
    assert f"no Dask worker for 1 s at tcp://127.0.0.1:{port}" in err
    assert f"0 of {N_POINTS} points stored" in err


@pytest.mark.parametrize(
    "sig,group,status,word",
    [
        (signal.SIGINT, True, 130, "interrupted"),  # Ctrl-C: the terminal signals the group
        (signal.SIGTERM, False, 143, "terminated"),  # kill PID
        (signal.SIGTERM, True, 143, "terminated"),  # timeout(1), service managers
    ],
    ids=["SIGINT-group", "SIGTERM", "SIGTERM-group"],
)
def test_signal_one_line_and_store_intact(tmp_path, spec, sig, group, status, word):
    out = tmp_path / "out"
    sweep = _sweep(spec, out, "--workers", "1")
    try:
        _wait_stored(sweep, out, 1)
        (os.killpg if group else os.kill)(sweep.pid, sig)
        _, err = sweep.communicate(timeout=STOP_WITHIN)
    finally:
        _kill(sweep)
    stored = _stored(out)
    assert sweep.returncode == status, err
    _one_line(err)  # also: no worker traceback, no resource-tracker warning
    assert err.startswith(f"coopmj: sweep {word}; {len(stored)} of {N_POINTS} points stored")
    assert "the same command resumes" in err
    assert not list(out.glob(".*.tmp*")) and not list((out / "points").glob(".*"))
    # What a re-run would skip: every stored point, each whole (no half-written file).
    assert len(PointStore(out).done(load_spec(spec).points)) == len(stored)


def _garbage_server() -> tuple[int, threading.Event]:
    """A TCP server that answers like a web server, not a Dask scheduler."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()
    stop = threading.Event()

    def serve() -> None:
        server.settimeout(0.2)
        while not stop.is_set():
            try:
                conn, _ = server.accept()
            except TimeoutError:
                continue
            with conn:
                conn.sendall(b"HTTP/1.1 400 Bad Request\r\n\r\n")
                time.sleep(0.5)
        server.close()

    threading.Thread(target=serve, daemon=True).start()
    return server.getsockname()[1], stop


@pytest.mark.parametrize(
    "address,named",
    [
        ("nonsense://x:1", "unknown address scheme 'nonsense'"),
        ("tcp://127.0.0.1:99999", "port 99999 out of range; allowed: 1-65535"),
        ("garbage", "not a Dask scheduler?"),
    ],
)
def test_refused_address_one_line_exit_2(tmp_path, spec, address, named):
    stop = None
    if address == "garbage":
        port, stop = _garbage_server()
        address = f"tcp://127.0.0.1:{port}"
    out = tmp_path / "out"
    try:
        sweep = _sweep(spec, out, "--scheduler", address)
        _, err = sweep.communicate(timeout=STOP_WITHIN)
    finally:
        if stop is not None:
            stop.set()
    assert sweep.returncode == 2, err
    _one_line(err)  # and no "Exception ignored in Client.__del__" at exit
    assert err.startswith(f"coopmj: error: --scheduler {address}: ") and named in err, err
    assert not out.exists()


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "soon"])
def test_worker_timeout_must_be_positive_seconds(spec, capsys, value):
    from coopmj.cli import main

    with pytest.raises(SystemExit) as info:
        main(["sweep", str(spec), "--scheduler", "tcp://127.0.0.1:1", "--worker-timeout", value])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert f"argument --worker-timeout: got {value!r}; allowed: a number of seconds > 0" in err


def test_worker_timeout_without_scheduler_refused(spec, capsys, tmp_path):
    from coopmj.cli import main

    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--worker-timeout", "5"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--worker-timeout is for --scheduler" in err
    assert not out.exists()


class _LostRow:
    """What ``as_completed`` holds after a point finished and its worker died before the
    row was fetched: the first row arrived, the second never will (Dask waits for a worker
    to run it again), and asking the future for it would block."""

    def __init__(self, row: dict):
        self.queue = [(self, row)]

    def result(self, timeout=None):
        raise AssertionError("the row is taken from as_completed, never waited for")

    def is_empty(self) -> bool:
        return False

    def has_ready(self) -> bool:
        return bool(self.queue)

    def __next__(self):
        return self.queue.pop()


class _NoWorkers:
    status = "running"

    def nthreads(self) -> dict:
        return {}


def test_row_lost_with_its_worker_gives_up_after_the_timeout(monkeypatch):
    # The race behind the killed-worker hang, made certain.
    from coopmj.sweep import cluster

    monkeypatch.setattr(cluster, "WATCH_S", 0.05)
    row = {"point": 0, "error": None}
    finished = _LostRow(row)
    watch = cluster._WorkerWatch(_NoWorkers(), timeout=0.2)
    rows = cluster._rows(finished, {finished: None}, _NoWorkers(), watch)
    assert next(rows) is row
    started = time.monotonic()
    with pytest.raises(cluster.ClusterLost, match="no Dask worker for 0.2 s"):
        next(rows)
    assert time.monotonic() - started >= 0.2


def test_a_point_that_comes_back_restarts_the_wait_for_a_worker(monkeypatch):
    """A worker may connect, run a point and go between two looks at the scheduler: the
    point that came back shows it was there, so the wait for a worker starts again."""
    from coopmj.sweep import cluster

    class Client:
        status = "running"

        def nthreads(self):
            return {}  # never a worker when looked at

    clock = [100.0]
    monkeypatch.setattr(cluster.time, "monotonic", lambda: clock[0])
    watch = cluster._WorkerWatch(Client(), timeout=2.0)
    watch.check()  # no worker seen: the wait starts at 100 s
    clock[0] = 101.5
    watch.progress()  # a point came back at 101.5 s
    clock[0] = 102.6
    watch.check()  # 1.1 s since a worker was last known to be there: no give-up
    clock[0] = 103.7
    watch.check()
    clock[0] = 104.8
    with pytest.raises(cluster.ClusterLost, match="no Dask worker for 2 s"):
        watch.check()
