"""The loop's kernels as a plant calls them: compiled ahead of time when current, else JIT.

:func:`loop_kernels` hands out one :class:`Kernel` per entry of :data:`.exports.EXPORTS`.
The compiled module (:mod:`.build`) is taken when it is present, was compiled from the
sources present (:func:`.exports.sources_sha256`: the kernels' folder, the export table
and the compiler), by this
Python and with the major version of numpy present, and ``COOPMJ_KERNELS`` is not ``jit``;
otherwise numba's dispatchers are (imported only then). A module that is present but
stale or unloadable is passed over with a warning that says how to rebuild it.

A compiled entry point does not check its arguments (a float32 array would be read as
float64), so a :class:`Kernel` over one checks each argument against its exported type:
the arguments bound once (:meth:`Kernel.bind`) when they are bound, the others at every
call, and raises :class:`TypeError` naming the argument rather than call it.
"""

from __future__ import annotations

import importlib
import json
import operator
import os
import warnings
from functools import cache
from pathlib import Path
from typing import Any, Callable, NamedTuple

import numpy as np

from . import exports

__all__ = ["ENV", "Kernel", "LoopKernels", "loop_kernels"]

ENV = "COOPMJ_KERNELS"
"""``auto`` (default): the compiled module when current, else the JIT; ``jit``: always the
JIT; ``aot``: the compiled module or an error saying why not."""

REBUILD = "python -m coopmj.aot.build"


class Kernel:
    """One kernel: ``bind(constants)`` gives the callable of the remaining arguments."""

    def __init__(self, name: str, function: Callable, compiled: bool):
        self.name, self.function, self.compiled = name, function, compiled
        self._args = exports.EXPORTS[name].args

    def bind(self, constants: tuple) -> Callable[..., Any]:
        """The kernel with its last ``len(constants)`` arguments fixed to ``constants``;
        the returned callable takes the first ones. Compiled: every argument is checked
        (the constants now, the rest at every call: about 0.5 us each) and scalars are
        converted to the exported int or float."""
        function, k = self.function, len(self._args) - len(constants)
        if k < 0:
            raise TypeError(f"{self.name} takes {len(self._args)} arguments")
        if not self.compiled:
            return lambda *first: function(*first, *constants)
        name = self.name
        fixed = tuple(
            _checked(_Check.of(a), v, name) for a, v in zip(self._args[k:], constants, strict=True)
        )
        checks = tuple(_Check.of(a) for a in self._args[:k])

        def call(*first):
            if len(first) != k:
                raise TypeError(f"{name} takes {k} arguments besides the bound ones")
            return function(
                *[_checked(c, v, name) for c, v in zip(checks, first, strict=True)], *fixed
            )

        return call


class LoopKernels(NamedTuple):
    """The MuJoCo loop's kernels, and where they come from."""

    control_period: Kernel
    run_periods: Kernel
    compiled: bool
    """Whether they are the module compiled ahead of time."""
    reason: str
    """Why not, when not ('' when they are)."""


class _Check(NamedTuple):
    """An :class:`.exports.Arg` as it is checked: the values compared, looked up once."""

    arg: exports.Arg
    dtype: np.dtype
    ndim: int
    contiguous: bool
    writeable: bool
    integer: bool

    @classmethod
    def of(cls, arg: exports.Arg) -> _Check:
        dtype = np.dtype(arg.dtype)
        integer = dtype.kind == "i"
        return cls(arg, dtype, arg.ndim, arg.layout == "C", not arg.readonly, integer)


def _checked(check: _Check, value, kernel: str):
    """``value`` if it has the exported type (a scalar converted to it), else raise."""
    if check.ndim == 0:
        if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
            return operator.index(value) if check.integer else float(value)
        if not check.integer and isinstance(value, (float, np.floating)):
            return float(value)
        raise TypeError(
            f"{kernel}: argument {check.arg.name!r} must be {check.arg.dtype}, not "
            f"{type(value).__name__}"
        )
    if (
        type(value) is np.ndarray
        and value.dtype == check.dtype  # (dtype.name would take 6 us)
        and value.ndim == check.ndim
        and value.flags.aligned
        and (value.flags.c_contiguous or not check.contiguous)
        and (value.flags.writeable or not check.writeable)
    ):
        return value
    arg = check.arg
    got = (
        f"{value.dtype.name} {value.ndim}-d, C-contiguous {value.flags.c_contiguous}, "
        f"writeable {value.flags.writeable}, aligned {value.flags.aligned}"
        if isinstance(value, np.ndarray)
        else type(value).__name__
    )
    want = f"{arg.dtype} {arg.ndim}-d, aligned" + (", C-contiguous" if check.contiguous else "")
    raise TypeError(f"{kernel}: argument {arg.name!r} must be {want}, not {got}")


@cache
def _compiled_module() -> tuple[Any, str]:
    """The compiled module, or None and why not."""
    record_file = exports.record_path(Path(__file__).resolve().parent)
    if not record_file.is_file():
        return None, "not compiled (a source checkout, or an install that skipped it)"
    try:
        record = json.loads(record_file.read_text())
    except (OSError, ValueError) as exc:
        return None, _stale(f"its record {record_file.name} is unreadable ({exc})")
    if "failed" in record:  # written by the install when compiling failed
        return None, _stale(f"compiling it at install failed: {record['failed']}")
    if record.get("sources_sha256") != exports.sources_sha256():
        return None, _stale("the kernels' sources changed since it was compiled")
    built = str(record.get("numpy", "")).split(".")[0]
    if built != np.__version__.split(".")[0]:
        return None, _stale(f"it was compiled with numpy {record.get('numpy')}")
    try:
        module = importlib.import_module(f"{__package__}.{exports.MODULE}")
    except ImportError as exc:
        return None, _stale(f"it does not load ({exc})")
    if Path(str(module.__file__)).name != record.get("module"):
        # Another Python's build beside it (one record per folder): not this one's.
        return None, _stale(f"its record is of {record.get('module')}, not of this Python's")
    if not all(hasattr(module, name) for name in exports.EXPORTS):
        return None, _stale("it lacks some of the kernels")
    return module, ""


def _stale(reason: str) -> str:
    warnings.warn(
        f"coopmj: the loop's kernels compiled at install are not used ({reason}): numba "
        f"compiles them instead (correct, slower to start); run `{REBUILD}` to rebuild",
        RuntimeWarning,
        stacklevel=4,
    )
    return reason


def loop_kernels() -> LoopKernels:
    """The MuJoCo loop's kernels, as :data:`ENV` and the installed module allow."""
    choice = os.environ.get(ENV, "auto")
    if choice not in ("auto", "jit", "aot"):
        raise ValueError(f"{ENV}={choice!r}: expected auto, jit or aot")
    module, reason = (None, f"{ENV}=jit") if choice == "jit" else _compiled_module()
    if module is None and choice == "aot":
        raise RuntimeError(f"{ENV}=aot, but the compiled kernels cannot be used: {reason}")
    if module is not None:
        kernels = {name: Kernel(name, getattr(module, name), True) for name in exports.EXPORTS}
    else:
        kernels = {
            name: Kernel(name, getattr(importlib.import_module(e.module), e.function), False)
            for name, e in exports.EXPORTS.items()
        }
    return LoopKernels(compiled=module is not None, reason=reason, **kernels)
