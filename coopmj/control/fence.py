"""The kernels' cache fence: a hash of the files a kernel module compiles in, recorded in it.

numba's on-disk cache keys a kernel on the contents of its own file only. A kernel that
calls a kernel, or folds a constant, from another file would keep running the old code
after that file is edited, both from numba's cache and from the kernels compiled ahead of
time at install (:mod:`coopmj.aot`). Each kernel module therefore lists those files
(``SOURCES``) and records their hash (``SOURCES_SHA256``) in its own file; the tests fail
while a recorded hash is stale. Nothing here imports numba.
"""

from __future__ import annotations

import hashlib
import re
import warnings
from collections.abc import Iterable
from pathlib import Path

__all__ = ["REHASH", "cache_while_current", "record_sha256", "sources_sha256"]

REHASH = "python -m coopmj.plants._compiled --rehash"
"""The command that records the current hashes in kernel modules (the law's and the plants')."""


def sources_sha256(paths: Iterable[Path]) -> str:
    """SHA-256 over the files' contents, in order (line endings normalised, so that a
    checkout with CRLF endings hashes the same)."""
    digest = hashlib.sha256()
    for path in paths:
        digest.update(Path(path).read_bytes().replace(b"\r\n", b"\n"))
        digest.update(b"\0")
    return digest.hexdigest()


def cache_while_current(module: str, sources: Iterable[Path], recorded: str) -> bool:
    """Whether ``module``'s kernels may use numba's on-disk cache: only while ``recorded``
    (the module's ``SOURCES_SHA256``) is the hash of the other files its kernels compile in.

    numba checks a cached kernel against its own file only. A kernel that calls a kernel or
    folds a constant from another file would otherwise keep running the old code after that
    file is edited. Recording the hash in the module's own file closes the gap: updating it
    (:data:`REHASH`) changes the file, and so invalidates its cache entries; until then the
    kernels compile afresh in every process (correct, only slower), with a warning."""
    sources = tuple(sources)
    if sources_sha256(sources) == recorded:
        return True
    names = ", ".join(f"{Path(p).parent.name}/{Path(p).name}" for p in sources)
    warnings.warn(
        f"{module}: {names} changed since its SOURCES_SHA256 was recorded, so its kernels "
        f"compile without numba's cache (correct, but slower); run `{REHASH}`",
        RuntimeWarning,
        stacklevel=2,
    )
    return False


def record_sha256(path: Path, sources: Iterable[Path]) -> bool:
    """Write the current hash of ``sources`` into the ``SOURCES_SHA256 = "..."`` line of
    the module at ``path``; returns whether it changed."""
    path = Path(path)
    text = path.read_text()
    line = f'SOURCES_SHA256 = "{sources_sha256(sources)}"'
    new, n = re.subn(r'^SOURCES_SHA256 = "[0-9a-f]*"$', line, text, flags=re.MULTILINE)
    if n != 1:
        raise ValueError(f"{path}: expected one SOURCES_SHA256 line, found {n}")
    if new != text:
        path.write_text(new)
    return new != text
