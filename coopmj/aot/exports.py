"""The kernels compiled ahead of time, and their types read off their annotations (no
numba here).

A compiled entry point has one signature and, unlike a numba dispatcher, checks nothing
about its arguments: an array of another dtype, rank or layout is read as if it were the
exported one. The types are stated once, as annotations of the kernels' parameters and of
the records' fields (:class:`coopmj.kernels.records.Array`); :func:`signature` turns them
into plain data, which the compiler turns into numba's types (:mod:`.build`) and writes
into the module's record, from which the loader checks every argument (:mod:`.load`).
``tests/test_aot.py`` checks them against ``numba.typeof`` of a live plant's arguments.
"""

from __future__ import annotations

import hashlib
import inspect
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, NamedTuple, get_args, get_origin, get_type_hints

from ..kernels import DIGEST
from ..kernels.records import Array

__all__ = ["EXPORTS", "MODULE", "Export", "record_path", "signature", "sources_sha256", "spec"]

MODULE = "_loop"
"""The extension module's name, inside this package (``coopmj.aot._loop``)."""


class Export(NamedTuple):
    """A kernel compiled ahead of time: ``function`` of the kernels' ``module``."""

    module: str
    function: str


EXPORTS = {
    "control_period": Export("coopmj.kernels.mujoco_loop", "control_period"),
    "run_periods": Export("coopmj.kernels.mujoco_loop", "run_periods"),
}
"""Exported name -> the kernel."""

_SCALARS = {float: "float64", int: "int64", bool: "bool"}


def spec(hint: Any) -> dict:
    """The type ``hint`` (a parameter's or a field's annotation) as plain data: a scalar
    (``float``, ``int``, ``bool``), an array (``Annotated[np.ndarray, Array(...)]``), a
    record (a NamedTuple of such fields) or a tuple of scalars."""
    if hint in _SCALARS:
        return {"kind": "scalar", "dtype": _SCALARS[hint]}
    if get_origin(hint) is Annotated:
        array = next(m for m in hint.__metadata__ if isinstance(m, Array))
        return {"kind": "array", **array._asdict()}
    if get_origin(hint) is tuple:
        return {"kind": "tuple", "items": [spec(h) for h in get_args(hint)]}
    if isinstance(hint, type) and issubclass(hint, tuple) and hasattr(hint, "_fields"):
        hints = get_type_hints(hint, include_extras=True)
        return {
            "kind": "record",
            "module": hint.__module__,
            "name": hint.__name__,
            "fields": [[f, spec(hints[f])] for f in hint._fields],
        }
    raise TypeError(f"no compiled type for the annotation {hint!r}")


def signature(function: Callable) -> dict:
    """A kernel's parameters and result, from its annotations (:func:`spec`)."""
    hints = get_type_hints(function, include_extras=True)
    params = list(inspect.signature(function).parameters)
    return {"args": [[p, spec(hints[p])] for p in params], "returns": spec(hints["return"])}


_AOT = Path(__file__).resolve().parent
_OWN = (_AOT / "exports.py", _AOT / "build.py")
"""The files of this package the compiled module depends on besides the kernels: this
table and the compiler's options."""


def record_path(folder: Path) -> Path:
    """The record written beside the compiled module in ``folder`` (:mod:`.build`), which the
    loader (:mod:`.load`) reads."""
    return Path(folder) / f"{MODULE}.json"


def sources_sha256() -> str:
    """The digest of everything the compiled module is built from: the kernels' folder
    (:data:`coopmj.kernels.DIGEST`), this table and the compiler's options. Recorded at
    build and compared at load: a compiled module is used only with its own sources."""
    digest = hashlib.sha256(DIGEST.encode())
    for path in _OWN:
        digest.update(path.read_bytes().replace(b"\r\n", b"\n") + b"\0")
    return digest.hexdigest()
