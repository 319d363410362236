"""Give the C heap's free memory back to the operating system.

glibc's allocator keeps memory that a program frees in its heap, for the next allocation,
rather than returning it, so a process's resident memory stays at its high-water mark.
Two places free a lot at once and would leave a large run holding it:

- compiling a scene of many robots (:func:`.plants.scene.compose_scene`) goes through
  MuJoCo's spec of every robot: for 500 robots about 100 MB, freed on return (measured:
  resident memory 250 MB after the compile, 155 MB after a trim);
- deriving a spooled run's series (:mod:`.sim.recorder`), chunk by chunk: the chunks'
  temporaries, about 40 MB for a 500-robot minute.

Each trims once after it, so that what follows starts from what the run holds.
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
