"""numba's ``njit`` for this package's kernels, cached under the folder's digest.

numba keys an on-disk cache entry on its defining file alone. The kernels here call each
other across files, so every kernel is decorated with :func:`kernel`, which puts its cache
entries in a folder named by :data:`coopmj.kernels.DIGEST`: an edit of any kernel file
changes the digest, and every process then compiles afresh into a new folder and never
loads a callee compiled from older sources (``tests/test_kernel_cache.py``).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numba

from . import DIGEST, FOLDER

__all__ = ["CACHE_DIR", "kernel"]

_PREFIX = "coopmj-kernels-"


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(folder, os.W_OK)


def _cache_dir() -> Path:
    """``NUMBA_CACHE_DIR`` when set; else this package's ``__pycache__`` (where numba caches
    by default), or the user's cache folder when that is read-only; in it, one folder per
    digest. Older digests' folders in ``__pycache__`` belong to this copy of the package
    alone, so they are removed when a new one is made."""
    given = os.environ.get("NUMBA_CACHE_DIR") or numba.config.CACHE_DIR
    if given:
        return Path(given) / f"{_PREFIX}{DIGEST[:16]}"
    in_tree = FOLDER / "__pycache__"
    if not _writable(in_tree):
        home = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
        return Path(home) / "coopmj" / f"{_PREFIX}{DIGEST[:16]}"
    folder = in_tree / f"{_PREFIX}{DIGEST[:16]}"
    if not folder.exists():
        for old in in_tree.glob(f"{_PREFIX}*"):
            shutil.rmtree(old, ignore_errors=True)
    return folder


CACHE_DIR = str(_cache_dir())
"""The folder of this digest's cache entries."""


def kernel(function=None, **options):
    """``numba.njit(cache=True, nogil=True, **options)``, caching into :data:`CACHE_DIR`.

    numba picks a function's cache folder when it is decorated, from its global
    ``config.CACHE_DIR``; that is set here for the decoration only and then restored."""

    def decorate(f):
        saved = numba.config.CACHE_DIR
        numba.config.CACHE_DIR = CACHE_DIR
        try:
            return numba.njit(cache=True, nogil=True, **options)(f)
        finally:
            numba.config.CACHE_DIR = saved

    return decorate if function is None else decorate(function)
