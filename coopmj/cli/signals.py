"""Ctrl-C and SIGTERM end a command with one line and exit status 128 + the signal.

Both signals raise ``KeyboardInterrupt`` in the main thread (SIGTERM as :class:`Terminated`,
a subclass), so every command stops the same way: ``coopmj run`` keeps what it recorded, a
run directory being written is discarded whole. The signal is remembered, because an
interrupt can surface as another exception: one that lands inside a lazy ``import`` leaves a
half-initialised module, and the next import of it raises ``ImportError``.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["Terminated", "exit_status", "handle_signals", "name", "received"]

_received: list[int] = []


class Terminated(KeyboardInterrupt):
    """SIGTERM, delivered like Ctrl-C."""


def _handler(signum, frame):
    _received.append(signum)
    raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


@contextmanager
def handle_signals() -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM raise ``KeyboardInterrupt`` and are recorded
    (:func:`received`); the previous handlers are put back after it."""
    _received.clear()
    previous = {s: signal.signal(s, _handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def received() -> int | None:
    """The first signal received within :func:`handle_signals`, or None."""
    return _received[0] if _received else None


def exit_status(default: int = signal.SIGINT) -> int:
    """128 + the signal received (130 for Ctrl-C, 143 for SIGTERM)."""
    return 128 + (received() or default)


def name(signum: int | None = None) -> str:
    """``SIGINT`` or ``SIGTERM``: the signal received (default: the first one)."""
    return signal.Signals(signum or received() or signal.SIGINT).name
