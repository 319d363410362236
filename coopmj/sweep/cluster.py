"""Running the points on a Dask cluster: connecting, watching the scheduler and the workers,
and closing the client deterministically.

What can go wrong on a cluster, and what the sweep does about it:

- the scheduler goes away (killed, network lost): Dask cancels every pending point at once;
  :func:`run_dask` raises :class:`ClusterLost` at the first cancelled point, so the caller
  can say what is stored; the points already stored stay, and the same command resumes;
- every worker goes away: the scheduler keeps the points waiting for a worker that may never
  come; :func:`run_dask` gives up with :class:`ClusterLost` once no worker has been
  connected for ``worker_timeout`` seconds;
- one worker dies running a point: Dask retries the point elsewhere, and after its
  ``allowed-failures`` gives up on it (``KilledWorker``): that point becomes a row with
  ``error`` set, like any failed point, and is retried when the sweep is run again;
- a worker dies after finishing a point but before its row reached us: the row lived only
  on that worker, so Dask puts the point back to wait for a worker to recompute it. A
  blocking ``Future.result()`` would then wait forever (it did, in 4 of 6 runs of the
  killed-worker test); a timed one leaves Dask's inner gather tasks orphaned, which print
  "Task exception was never retrieved" at exit. Rows are therefore fetched by Dask's own
  loop (``as_completed(with_results=True)``) and the main thread only takes what has
  arrived, with the worker watch between (:func:`_rows`).

Dask's own log records (reconnection attempts, their tracebacks) go to a file of the output
folder while the sweep runs (:func:`dask_log_to`), not to the terminal, so that a lost
cluster reads as the one line the command prints.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Generator, Iterator
from concurrent.futures import CancelledError
from contextlib import contextmanager, suppress
from pathlib import Path

from .execute import failed_row, run_point
from .spec import Point

__all__ = ["ClusterLost", "check_address", "connect", "dask_log_to", "run_dask"]

POLL_S = 0.1
"""How often the main thread looks for finished points (what ``as_completed`` uses inside)."""
WATCH_S = 1.0
"""How often the scheduler is asked how many workers it has."""
LOST = "scheduler-connection-lost"
"""The reason Dask gives the points it cancels when the client loses the scheduler."""


class ClusterLost(RuntimeError):
    """The cluster cannot finish the sweep (scheduler lost, or no worker for too long); the
    message says which, in a few words."""


def check_address(address: str) -> None:
    """Refuse an address Dask cannot parse, or a port out of range, before connecting (which
    would otherwise retry for its whole timeout). ValueError with the reason."""
    from distributed.comm.addressing import get_address_host_port, parse_address
    from distributed.comm.registry import get_backend

    get_backend(parse_address(address)[0])  # ValueError names the known schemes
    try:
        port = get_address_host_port(address)[1]
    except ValueError:
        return  # no port given (Dask's default applies), or a scheme without one
    if not 0 < port < 65536:
        raise ValueError(f"port {port} out of range; allowed: 1-65535")


def connect(address: str, timeout: float = 20.0):
    """A Dask client of the scheduler at ``address``.

    Raises OSError, naming the cause in one line, if nothing answers within ``timeout``
    seconds or what answers is not a Dask scheduler. A client that failed to start is closed
    here, at once: left to the garbage collector it would try to close itself at exit and
    print "Exception ignored in Client.__del__" after the command's own message.
    """
    from distributed import Client

    # Constructed in two steps so that a constructor that raises still leaves us the object
    # to close (Client starts its event-loop thread before it connects).
    client = Client.__new__(Client)
    try:
        # Not the default client: nothing else in the process should pick up this cluster.
        Client.__init__(client, address, set_as_default=False, timeout=timeout)
    except BaseException as exc:
        close(client)
        if not isinstance(exc, Exception):
            raise  # KeyboardInterrupt and the like: the caller says what was stopped
        text = str(exc).strip().splitlines()
        detail = f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__
        if isinstance(exc, OSError):  # nothing answered, or it hung up
            raise OSError(text[0] if text else detail) from None
        raise OSError(f"what answers is not a Dask scheduler? ({detail})") from None
    return client


def close(client, timeout: float = 5.0) -> None:
    """Close ``client`` now, also a half-started one, within about ``timeout`` seconds;
    never raises (what is left is reported by the caller, not by a traceback)."""
    with suppress(Exception):
        client.close(timeout=timeout)
    runner = getattr(client, "_loop_runner", None)  # a client that never connected
    if runner is not None:
        with suppress(Exception):
            runner.stop()


@contextmanager
def dask_log_to(path: Path) -> Iterator[None]:
    """While inside, Dask's log records in this process go to ``path`` instead of stderr.

    distributed attaches stderr handlers (with propagation off) to ``distributed``,
    ``distributed.client``, ``tornado`` and more; every logger of those two trees that has
    handlers gets the one file handler instead, and its own back afterwards.
    """
    handler = logging.FileHandler(path, encoding="utf-8", delay=True)
    handler.setFormatter(logging.Formatter("%(asctime)s %(name)s %(levelname)s %(message)s"))
    saved = {}
    for name, logger in list(logging.Logger.manager.loggerDict.items()):
        tree = name.split(".")[0] in ("distributed", "tornado")
        if tree and isinstance(logger, logging.Logger) and logger.handlers:
            saved[name] = (logger.handlers[:], logger.propagate)
            logger.handlers[:] = [handler]
            logger.propagate = False
    try:
        yield
    finally:
        for name, (handlers, propagate) in saved.items():
            logger = logging.getLogger(name)
            logger.handlers[:] = handlers
            logger.propagate = propagate
        handler.close()


class _WorkerWatch:
    """Raises :class:`ClusterLost` once the scheduler has had no worker for ``timeout``
    seconds, or cannot be asked."""

    def __init__(self, client, timeout: float):
        self.client, self.timeout = client, timeout
        self.next_check = 0.0
        self.empty_since: float | None = None

    def progress(self) -> None:
        """A worker was there (one answered, or a point came back): the wait starts again."""
        self.empty_since = None

    def check(self) -> None:
        now = time.monotonic()
        if now < self.next_check:
            return
        self.next_check = now + WATCH_S
        if self.client.status != "running":  # "connecting" again, or closed
            raise ClusterLost("lost the Dask scheduler")
        try:
            workers = len(self.client.nthreads())
        except Exception:  # noqa: BLE001 - any failure to ask means no scheduler
            raise ClusterLost("lost the Dask scheduler") from None
        if workers:
            self.progress()
        elif self.empty_since is None:
            self.empty_since = now
        elif now - self.empty_since >= self.timeout:
            raise ClusterLost(f"no Dask worker for {self.timeout:g} s")


def _row(result, point: Point, client) -> dict:
    """The row of a point that left Dask's queue, from what ``as_completed`` fetched for it:
    the row itself, an ``(type, exception, traceback)`` triple for a point that raised on
    the cluster, or the ``CancelledError`` of a cancelled one. A point Dask gave up on
    becomes a row with ``error``."""
    if isinstance(result, dict):
        return result
    exc = result[1] if isinstance(result, tuple) else result
    if isinstance(exc, CancelledError):
        # Dask cancels every pending point when it loses the scheduler (reason
        # "scheduler-connection-lost"); a point cancelled otherwise is a failed point.
        if client.status != "running" or getattr(exc, "reason", "") == LOST:
            raise ClusterLost("lost the Dask scheduler")
        return failed_row(point, "cancelled on the cluster")
    # run_point never raises: what is left is the cluster's own failure.
    if client.status != "running":  # any failure once the scheduler is gone is the loss
        raise ClusterLost("lost the Dask scheduler")
    if type(exc).__name__ == "KilledWorker":
        return failed_row(point, "KilledWorker: each worker that ran it died")
    lines = str(exc).strip().splitlines()
    return failed_row(point, f"{type(exc).__name__}: {lines[0] if lines else ''}")


def _rows(finished, futures: dict, client, watch: _WorkerWatch) -> Iterator[dict]:
    """Rows as ``finished`` (an ``as_completed`` with results) hands them over; between them
    the worker watch, which raises :class:`ClusterLost`. Nothing here waits on Dask: a row
    is taken only once Dask's own loop has fetched it."""
    while not finished.is_empty():
        if finished.has_ready():
            future, result = next(finished)
            watch.progress()  # between two checks a worker may have come, run it and gone
            yield _row(result, futures[future], client)
        else:
            watch.check()
            time.sleep(POLL_S)


def run_dask(
    points: list[Point], client, worker_timeout: float = 60.0
) -> Generator[dict, None, None]:
    """Rows as points finish, from the workers of a Dask ``client``; the workers need coopmj
    installed (each point travels as plain data, no files). Raises :class:`ClusterLost` when
    the scheduler is lost or no worker has been connected for ``worker_timeout`` seconds.
    Closes the client at the end, however it ends."""
    from distributed import as_completed

    try:
        futures = {
            client.submit(run_point, p, key=f"coopmj-point-{p.key}", pure=False): p for p in points
        }
        # Rows fetched by Dask's loop (this client's), not by Future.result() here: see the
        # module's notes on a worker that dies holding a finished point's row.
        finished = as_completed(
            list(futures), loop=client.loop, with_results=True, raise_errors=False
        )
        try:
            yield from _rows(finished, futures, client, _WorkerWatch(client, worker_timeout))
        finally:
            pending = [f for f in futures if not f.done()]  # only when stopped early
            if pending and client.status == "running":
                with suppress(Exception):
                    client.cancel(pending)
    finally:
        close(client)
