"""Recorded series kept on disk while a run goes: one raw file per field, appended to.

A 500-robot minute records 300 MB of series, as much again as the process holds before
its first sample (docs/performance.md, "Memory"). With a spool the recorder keeps a block
of samples in memory and appends it to the fields' files when it is full; what a reader
gets back is a read-only :class:`numpy.memmap` per field, whose pages the kernel loads
only where they are read, and drops again under memory pressure, and which
:func:`.npz.write_npz` copies into ``timeseries.npz`` from the file without paging it in.

The files are raw C-order float64 (``<name>.f8``), with no header: the shapes are the
recorder's, and a run that stops early has simply written fewer rows.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

__all__ = ["Spool"]

SUFFIX = ".f8"


class Spool:
    """Raw files of ``shapes`` (name: per-sample shape) in ``folder`` (created; it must not
    hold them yet), appended to by :meth:`append`."""

    def __init__(self, folder: Path, shapes: dict[str, tuple[int, ...]]):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.shapes = {k: tuple(s) for k, s in shapes.items()}
        self.rows = 0
        """Samples on disk."""
        # Opened once, exclusively: a second recorder into the same folder is a bug.
        self._files = {k: open(self.path(k), "xb") for k in self.shapes}  # noqa: SIM115
        self._writing = next(iter(self.shapes))  # the file being written, for errors

    def path(self, name: str) -> Path:
        return self.folder / f"{name}{SUFFIX}"

    def append(self, blocks: dict[str, np.ndarray]) -> None:
        """Write the same number of rows of every field (C-contiguous float64 arrays)."""
        count = {len(b) for b in blocks.values()}
        if len(count) != 1 or blocks.keys() != self.shapes.keys():
            raise ValueError("a spool takes the same rows of every field at once")
        with self._naming_the_file():
            for name, block in blocks.items():
                self._writing = name
                self._files[name].write(np.ascontiguousarray(block, dtype=np.float64).data)
        self.rows += count.pop()

    def flush(self) -> None:
        with self._naming_the_file():
            for name, f in self._files.items():
                self._writing = name
                f.flush()

    @contextmanager
    def _naming_the_file(self) -> Iterator[None]:
        """An OSError of a write (a full disk) names the file, as one of open() does: a
        write's own carries no file name, and the CLI reports it as a file it could not
        write in the run directory."""
        try:
            yield
        except OSError as exc:
            if exc.filename is not None:
                raise
            raise OSError(exc.errno, exc.strerror, str(self.path(self._writing))) from None

    def read(self, name: str, start: int, stop: int) -> np.ndarray:
        """Rows ``start:stop`` of a field, read into memory (a plain read: nothing stays
        mapped, so a pass over the spool in chunks holds one chunk at a time)."""
        self.flush()
        shape = self.shapes[name]
        width = int(np.prod(shape, dtype=np.int64))
        out = np.fromfile(
            self.path(name),
            dtype=np.float64,
            count=(stop - start) * width,
            offset=start * width * 8,
        )
        return out.reshape((stop - start, *shape))

    def mapped(self, name: str) -> np.ndarray:
        """The field's rows on disk as a read-only memmap (an empty array if none)."""
        self.flush()
        shape = (self.rows, *self.shapes[name])
        if self.rows == 0:
            return np.zeros(shape)
        return np.memmap(self.path(name), dtype=np.float64, mode="r", shape=shape)

    def close(self) -> None:
        for f in self._files.values():
            f.close()
