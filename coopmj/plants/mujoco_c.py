"""MuJoCo's C library for compiled code: ``mj_step``'s address and views of what ``mjData``
keeps outside the arrays the Python bindings hand out (the contact count and the contacts).

The compiled block loop (:func:`coopmj.kernels.mujoco_loop.run_periods`) calls ``mj_step`` itself, so it
must read after each control period what the plant reads through the bindings today:
``d.ncon`` (a plain int of the struct, not an array view) and ``d.contact`` (an array in
the arena, whose address the struct holds in its ``contact`` field and which MuJoCo may
set anew at every collision pass). The struct's layout comes from the bindings' own
description of MuJoCo's structs (``mujoco.introspect``, generated from the headers of the
installed version), laid out with ctypes, and is checked against the bindings' values on
the plant's own ``MjData`` before it is used: any mismatch means the fast path is not
taken (:class:`Unavailable`), never that it runs on a wrong layout.

A fatal MuJoCo error (not a warning) inside the compiled loop ends the process with
MuJoCo's message: the bindings turn it into a Python exception only around their own
calls. Warnings (an unstable state, a full contact buffer) go through the installed
warning handler as before and stop the run as before (:func:`coopmj.kernels.mujoco_loop.observe`).
"""

from __future__ import annotations

import ctypes
import functools
import sys
from pathlib import Path
from typing import Any, NamedTuple

import mujoco
import numpy as np

__all__ = ["DataViews", "Unavailable", "data_views", "library_path", "mj_step_address"]


class Unavailable(RuntimeError):
    """The C API cannot be used safely here (no library found, or a layout mismatch)."""


_LIBRARY_PATTERNS = {
    "linux": ("libmujoco.so*",),
    "darwin": ("libmujoco*.dylib", "mujoco.framework/Versions/A/mujoco"),
    "win32": ("mujoco.dll",),
}


def library_path() -> Path:
    """The MuJoCo shared library the bindings were built against: it sits beside the
    Python module, in the ``mujoco`` package folder. Raises :class:`Unavailable`."""
    folder = Path(str(mujoco.__file__)).parent
    patterns = _LIBRARY_PATTERNS.get(sys.platform, ("libmujoco.so*",))
    for pattern in patterns:
        found = sorted(folder.glob(pattern))
        if found:
            return found[-1]
    raise Unavailable(f"no MuJoCo library ({', '.join(patterns)}) in {folder}")


@functools.cache
def _library() -> ctypes.CDLL:
    return ctypes.CDLL(str(library_path()))


def mj_step_address() -> int:
    """The address of ``void mj_step(const mjModel*, mjData*)`` in this process (it
    changes from process to process: pass it to compiled code, never compile it in)."""
    try:
        address = ctypes.cast(_library().mj_step, ctypes.c_void_p).value
    except (OSError, AttributeError) as exc:
        raise Unavailable(f"cannot load mj_step from {library_path()}: {exc}") from exc
    if not address:
        raise Unavailable("mj_step has no address")
    return int(address)


_SCALARS: dict[str, Any] = {
    "int": ctypes.c_int,
    "unsigned int": ctypes.c_uint,
    "char": ctypes.c_char,
    "mjtNum": ctypes.c_double,
    "float": ctypes.c_float,
    "double": ctypes.c_double,
    "mjtSize": ctypes.c_int64,
    "size_t": ctypes.c_size_t,
    "uintptr_t": ctypes.c_size_t,
    "uint64_t": ctypes.c_uint64,
    "mjtBool": ctypes.c_ubyte,
    "mjtByte": ctypes.c_ubyte,
}


@functools.cache
def _struct(name: str) -> type[ctypes.Structure]:
    """The ctypes layout of MuJoCo struct ``name`` from the bindings' description."""
    from mujoco.introspect import ast_nodes, structs

    def ctype(t: Any) -> Any:
        if isinstance(t, ast_nodes.PointerType):
            return ctypes.c_void_p
        if isinstance(t, ast_nodes.ArrayType):
            inner = ctype(t.inner_type)
            for extent in reversed(t.extents):
                inner = inner * int(extent)
            return inner
        if isinstance(t, ast_nodes.ValueType):
            if t.name in _SCALARS:
                return _SCALARS[t.name]
            if t.name in structs.STRUCTS:
                return _struct(t.name)
        raise Unavailable(f"{name}: no ctypes layout for a field of type {t}")

    try:
        decl = structs.STRUCTS[name]
    except KeyError as exc:
        raise Unavailable(f"MuJoCo's struct {name} is not described") from exc
    fields = []
    for f in decl.fields:
        if not isinstance(f, ast_nodes.StructFieldDecl):
            raise Unavailable(f"{name}: an anonymous member, not laid out here")
        fields.append((f.name, ctype(f.type)))
    return type(name, (ctypes.Structure,), {"_fields_": fields})


class DataViews(NamedTuple):
    """What the compiled loop reads of one ``mjData`` besides its array views."""

    ncon: np.ndarray
    """(1,) int32: a view of ``d->ncon``."""
    contact: np.ndarray
    """(1,) int64: a view of ``d->contact``, the contacts' address (read every period)."""
    arena: np.ndarray
    """(1,) int64: a view of ``d->arena``, checked against ``layout[0]`` every period."""
    arena_i32: np.ndarray
    """The arena as int32 words (a view) ..."""
    arena_f64: np.ndarray
    """... and as float64 words."""
    layout: np.ndarray
    """(5,) int64: arena address, arena bytes, sizeof(mjContact), and the byte offsets of
    its ``geom`` and ``pos`` fields."""


def _view(address: int, ctype: Any, n: int) -> np.ndarray:
    return np.ctypeslib.as_array((ctype * n).from_address(address))


def data_views(data: mujoco.MjData) -> DataViews:
    """Views of ``data``'s contact count and contact array for compiled code, with the
    layout checked against the bindings' values (``data`` must have contacts, such as the
    settled robots' wheels on the floor). The views live as long as ``data``: keep it.
    Raises :class:`Unavailable` on any mismatch."""
    D, C = _struct("mjData"), _struct("mjContact")
    base = int(data._address)
    raw = D.from_address(base)
    ncon = int(data.ncon)
    contact = data.contact
    warning_number = D.warning.offset + _struct("mjWarningStat").number.offset
    checks = {
        "ncon": raw.ncon == ncon and raw.nefc == data.nefc,
        "qpos": raw.qpos == data.qpos.ctypes.data and raw.qvel == data.qvel.ctypes.data,
        "warning": base + warning_number == data.warning.number.ctypes.data,
        "contacts": ncon > 0,
    }
    if ncon > 0:
        checks["contact"] = (
            raw.contact == contact.dist.ctypes.data
            and raw.contact + C.geom.offset == contact.geom.ctypes.data
            and raw.contact + C.pos.offset == contact.pos.ctypes.data
            and contact.geom.strides[0] == ctypes.sizeof(C)
        )
        arena, narena = int(raw.arena or 0), int(raw.narena)
        checks["arena"] = arena <= raw.contact and raw.contact + ncon * ctypes.sizeof(C) <= (
            arena + narena
        )
        checks["alignment"] = (
            arena % 8 == 0
            and ctypes.sizeof(C) % 8 == 0
            and C.geom.offset % 4 == 0
            and C.pos.offset % 8 == 0
        )
    failed = [name for name, ok in checks.items() if not ok]
    if failed:
        raise Unavailable(f"mjData's layout does not match the bindings ({', '.join(failed)})")
    return DataViews(
        ncon=_view(base + D.ncon.offset, ctypes.c_int32, 1),
        contact=_view(base + D.contact.offset, ctypes.c_int64, 1),
        arena=_view(base + D.arena.offset, ctypes.c_int64, 1),
        arena_i32=_view(arena, ctypes.c_int32, narena // 4),
        arena_f64=_view(arena, ctypes.c_double, narena // 8),
        layout=np.array(
            [arena, narena, ctypes.sizeof(C), C.geom.offset, C.pos.offset], dtype=np.int64
        ),
    )
