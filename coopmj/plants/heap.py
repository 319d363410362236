"""Give the C heap's free memory back to the operating system.

Compiling a scene of many robots (:func:`.scene.compose_scene`) goes through MuJoCo's
spec of every robot; for 500 robots that is about 100 MB that MuJoCo frees on return but
glibc's allocator keeps mapped (measured: resident memory 250 MB after the compile, 155 MB
after a trim). The plant trims once after building, so that the run's resident memory is
what it uses, not what the compiler once did.
"""

from __future__ import annotations

import ctypes
import sys

__all__ = ["trim_heap"]


def trim_heap() -> bool:
    """``malloc_trim(0)`` on glibc (Linux); elsewhere nothing. True if it ran."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        trim = ctypes.CDLL(None).malloc_trim  # glibc only (musl has none)
    except (OSError, AttributeError):
        return False
    trim.argtypes, trim.restype = [ctypes.c_size_t], ctypes.c_int
    trim(0)
    return True
