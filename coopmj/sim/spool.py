"""Recorded series kept on disk while a run goes: one raw file per field, appended to.

A 500-robot minute records 300 MB of series, as much again as the process holds before
its first sample (docs/performance.md, "Memory of a large run"). With a spool the recorder
keeps a block of samples in memory and appends it to the fields' files when it is full;
what a reader gets back is a read-only :class:`numpy.memmap` per field, whose pages the
kernel loads only where they are read, and which :func:`.npz.write_npz` copies into
``timeseries.npz`` from the file without paging it in.

The files are raw C-order float64 (``<name>.f8``), with no header: the shapes are the
recorder's, and a run that stops early has simply written fewer rows. Each append opens
the files, writes every field's rows and closes them, and is all or nothing: on any error
or interrupt the files are cut back to the rows they held, so they always hold the same
whole samples.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

__all__ = ["Spool", "row_bytes"]

SUFFIX = ".f8"


def row_bytes(shape: tuple[int, ...]) -> int:
    """Bytes of one sample of a field of per-sample ``shape`` (float64)."""
    return 8 * int(np.prod(shape, dtype=np.int64))


class Spool:
    """Raw files of ``shapes`` (name: per-sample shape) in ``folder``, created empty (the
    folder is created if missing; files of another spool in it are an error, FileExistsError)
    and appended to by :meth:`append`."""

    def __init__(self, folder: Path, shapes: dict[str, tuple[int, ...]]):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.shapes = {k: tuple(s) for k, s in shapes.items()}
        self.row_bytes = {k: row_bytes(s) for k, s in self.shapes.items()}
        """Bytes of one sample, per field."""
        self.rows = 0
        """Samples on disk, in every file."""
        for name in self.shapes:
            self.path(name).open("xb").close()

    def path(self, name: str) -> Path:
        return self.folder / f"{name}{SUFFIX}"

    def append(self, blocks: dict[str, np.ndarray]) -> None:
        """Write the same number of rows of every field (float64 arrays of its shape)."""
        count = {len(b) for b in blocks.values()}
        if len(count) != 1 or blocks.keys() != self.shapes.keys():
            raise ValueError("a spool takes the same rows of every field at once")
        name = next(iter(blocks))
        try:
            for name, block in blocks.items():
                data = np.ascontiguousarray(block, dtype=np.float64).data.cast("B")
                with open(self.path(name), "ab", buffering=0) as f:
                    while data:  # a raw write may write less than it was given
                        data = data[f.write(data) :]
            self.rows += count.pop()  # inside: an interrupt after it cuts nothing back
        except BaseException as exc:
            for k in self.shapes:  # back to the samples every file held
                os.truncate(self.path(k), self.rows * self.row_bytes[k])
            if isinstance(exc, OSError) and exc.filename is None:
                # A write's own error (a full disk) names no file, as open()'s does: name
                # it, for the CLI's "cannot write FILE" line.
                raise OSError(exc.errno, exc.strerror, str(self.path(name))) from None
            raise

    def read(self, name: str, start: int, stop: int) -> np.ndarray:
        """Rows ``start:stop`` of a field, read into memory (a plain read: nothing stays
        mapped, so a pass over the spool in chunks holds one chunk at a time)."""
        width = self.row_bytes[name] // 8
        out = np.fromfile(
            self.path(name),
            dtype=np.float64,
            count=(stop - start) * width,
            offset=start * width * 8,
        )
        return out.reshape((stop - start, *self.shapes[name]))

    def mapped(self, name: str) -> np.ndarray:
        """The field's rows on disk as a read-only memmap (an empty array if none). It
        carries the file's identity as ``spool_file`` (path, device, inode, size), which
        :func:`.npz.write_npz` checks before copying the file instead of the array."""
        shape = (self.rows, *self.shapes[name])
        if self.rows == 0:
            return np.zeros(shape)
        path = self.path(name)
        mapped = np.memmap(path, dtype=np.float64, mode="r", shape=shape)
        st = os.stat(path)
        mapped.spool_file = (str(path), st.st_dev, st.st_ino, st.st_size)  # type: ignore[attr-defined]
        return mapped
