"""The kernels compiled ahead of time and their argument types (no numba here).

A compiled entry point has one signature and, unlike a numba dispatcher, checks nothing
about its arguments: an array of another dtype, rank or layout is read as if it were the
exported one. The types are therefore written here once, as the plant makes its arguments
(``tests/test_aot.py`` checks them against ``numba.typeof`` of a live plant's arguments),
and serve both the compiler (:mod:`.build`) and the checks of the loader (:mod:`.load`).
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import NamedTuple

from ..kernels import DIGEST

__all__ = ["EXPORTS", "MODULE", "Arg", "Export", "record_path", "sources_sha256"]

MODULE = "_loop"
"""The extension module's name, inside this package (``coopmj.aot._loop``)."""


class Arg(NamedTuple):
    """One argument: a scalar (``ndim`` 0: an int64 or float64) or an array of ``dtype`` and
    ``ndim``, C-contiguous (``layout`` "C") or any (``layout`` "A"), which the kernel writes
    unless ``readonly``."""

    name: str
    dtype: str
    ndim: int = 0
    layout: str = "C"
    readonly: bool = False


class Export(NamedTuple):
    """A kernel compiled ahead of time: ``function`` of ``module``, with ``args`` in order,
    returning ``returns`` (``"bool"`` or ``"int64x3"``: a tuple of three)."""

    module: str
    function: str
    args: tuple[Arg, ...]
    returns: str


def _array(name: str, dtype: str, ndim: int, layout: str = "C", readonly: bool = False) -> Arg:
    return Arg(name, dtype, ndim, layout, readonly)


_F8, _I8, _I4, _C16 = "float64", "int64", "int32", "complex128"

# LoopArgs (kernels/loop_layout.py), in order.
_LOOP = (
    _array("warnings", _I4, 1, "A"),  # a strided view of MjData's warning structs
    _array("qpos", _F8, 1),
    _array("qvel", _F8, 1),
    _array("xaxis", _F8, 2),
    _array("xanchor", _F8, 2),
    _array("ctrl", _F8, 1),
    _array("robot_adr", _I8, 2),
    _array("wheel_y", _F8, 2, readonly=True),  # the scene index's own, read-only array
    _array("geom_info", _I8, 2),
    Arg("R", _F8),
    Arg("tread", _F8),
    Arg("floor", _I8),
    Arg("slip_threshold", _F8),
    _array("warnings0", _I4, 1),
    Arg("limit", _F8),
    Arg("back_emf", _F8),
    Arg("dt", _F8),
    _array("state", _F8, 2),
    _array("counters", _F8, 1),
    _array("out", _F8, 2),
    _array("s", _C16, 2),
)
# LawConstants (kernels/records.py), in order.
_LAW = (
    _array("gains", _F8, 1),
    _array("flags", _I8, 1),
    _array("bounds", _F8, 2),
    _array("robot", _F8, 2),
    _array("indptr", _I8, 1),
    _array("cols", _I8, 1),
    _array("weights", _F8, 1),
)

EXPORTS = {
    "control_period": Export(
        "coopmj.kernels.mujoco_loop",
        "control_period",
        (
            Arg("ncon", _I8),
            _array("contact_geom", _I4, 2, "A"),  # fields of MjData's contact structs
            _array("contact_pos", _F8, 2, "A"),
            _array("ref", _F8, 1),
            *_LOOP,
            *_LAW,
        ),
        "bool",
    ),
    "run_periods": Export(
        "coopmj.kernels.mujoco_loop",
        "run_periods",
        (
            Arg("n", _I8),
            _array("refs", _F8, 2),
            Arg("first", _I8),
            _array("marks", _I8, 1),
            _array("taken_state", _F8, 3),
            _array("taken_out", _F8, 3),
            _array("taken_s", _C16, 3),
            _array("step", _I8, 1),
            _array("ncon", _I4, 1),
            _array("contact", _I8, 1),
            _array("arena", _I8, 1),
            _array("arena_i32", _I4, 1),
            _array("arena_f64", _F8, 1),
            _array("arena_layout", _I8, 1),
            *_LOOP,
            *_LAW,
        ),
        "int64x3",
    ),
}
"""Exported name -> the kernel and its types."""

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
