"""``timeseries.npz`` written as :func:`numpy.savez` writes it (stored, one ``.npy`` per
array), except that a recorder's spooled series (a :class:`numpy.memmap` of a whole raw
file, :mod:`.spool`) is copied from its file in chunks instead of being read through its
mapping: the copy costs no resident memory, where ``savez`` would page
in all of it (300 MB for a 500-robot minute). Arrays in memory are written from their own
bytes, without ``savez``'s buffered copies (32 MB at a time).
"""

from __future__ import annotations

import os
import shutil
import zipfile
from pathlib import Path

import numpy as np

__all__ = ["write_npz"]

_CHUNK = 1 << 20  # bytes per read of a copied file, and per write: the temporary is one chunk


def _whole_file(a: np.ndarray) -> str | None:
    """The file ``a`` maps, if ``a`` is a spool's map of all of it (:meth:`.spool.Spool.
    mapped`) and the file is still that one (same device, inode and size); else None."""
    source = getattr(a, "spool_file", None)
    if source is None or not isinstance(a, np.memmap) or not a.flags.c_contiguous:
        return None
    path, device, inode, size = source
    try:
        st = os.stat(path)
    except OSError:  # removed: the map still holds the values
        return None
    if (st.st_dev, st.st_ino, st.st_size) != (device, inode, size) or size != a.nbytes:
        return None
    return path


def write_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write ``arrays`` to ``path`` (``.npz`` added if its name lacks it, as ``savez`` does);
    ``np.load`` reads it back as it reads ``savez``'s files."""
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    with zipfile.ZipFile(path, mode="w", compression=zipfile.ZIP_STORED, allowZip64=True) as z:
        for name, value in arrays.items():
            value = np.asanyarray(value)
            source = _whole_file(value)
            with z.open(f"{name}.npy", "w", force_zip64=True) as entry:
                if not value.flags.c_contiguous or value.dtype.hasobject:
                    np.lib.format.write_array(entry, value, allow_pickle=False)
                    continue
                # numpy's header, then the bytes as they are: from the file, or straight
                # from the array (write_array would copy it through two 16 MB buffers).
                header = np.lib.format.header_data_from_array_1_0(value)
                np.lib.format.write_array_header_1_0(entry, header)
                if source is not None:
                    with open(source, "rb") as raw:
                        shutil.copyfileobj(raw, entry, _CHUNK)
                    continue
                data = value.reshape(-1).data.cast("B")
                for start in range(0, len(data), _CHUNK):
                    entry.write(data[start : start + _CHUNK])
