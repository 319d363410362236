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
    """One kernel: ``bind(constants)`` gives the callable of the remaining arguments.
    ``signature``: the kernel's types as its module's record holds them
    (:func:`.exports.signature`; None: numba's JIT, which checks its own arguments)."""

    def __init__(self, name: str, function: Callable, signature: dict | None = None):
        self.name, self.function, self.compiled = name, function, signature is not None
        self._args = [] if signature is None else signature["args"]

    def bind(self, constants: tuple) -> Callable[..., Any]:
        """The kernel with its last ``len(constants)`` arguments fixed to ``constants``;
        the returned callable takes the first ones. Compiled: every argument is checked
        (the constants now, the rest at every call: about 0.5 us each) and scalars are
        converted to the exported int, float or bool."""
        function = self.function
        if not self.compiled:
            return lambda *first: function(*first, *constants)
        name, k = self.name, len(self._args) - len(constants)
        if k < 0:
            raise TypeError(f"{name} takes {len(self._args)} arguments")
        fixed = tuple(
            _checked(spec, value, name, arg)
            for (arg, spec), value in zip(self._args[k:], constants, strict=True)
        )
        first_args = self._args[:k]

        def call(*first):
            if len(first) != k:
                raise TypeError(f"{name} takes {k} arguments besides the bound ones")
            checked = [
                _checked(spec, value, name, arg)
                for (arg, spec), value in zip(first_args, first, strict=True)
            ]
            return function(*checked, *fixed)

        return call


class LoopKernels(NamedTuple):
    """The MuJoCo loop's kernels, and where they come from."""

    control_period: Kernel
    run_periods: Kernel
    compiled: bool
    """Whether they are the module compiled ahead of time."""
    reason: str
    """Why not, when not ('' when they are)."""


def _checked(spec: dict, value, kernel: str, arg: str):
    """``value`` if it has the type ``spec`` (:func:`.exports.spec`; a scalar converted to
    it, a record rebuilt from its checked fields), else raise TypeError naming ``arg``."""
    kind = spec["kind"]
    if kind == "scalar":
        dtype = spec["dtype"]
        if dtype == "bool" and isinstance(value, (bool, np.bool_)):
            return bool(value)
        if dtype != "bool" and isinstance(value, (int, np.integer)) and not isinstance(value, bool):
            return operator.index(value) if dtype == "int64" else float(value)
        if dtype == "float64" and isinstance(value, (float, np.floating)):
            return float(value)
        raise TypeError(f"{kernel}: argument {arg!r} must be {dtype}, not {type(value).__name__}")
    if kind == "record":
        fields = spec["fields"]
        if type(value).__name__ != spec["name"] or len(value) != len(fields):
            raise TypeError(
                f"{kernel}: argument {arg!r} must be a {spec['name']}, not {type(value).__name__}"
            )
        return type(value)(
            *(_checked(f, v, kernel, f"{arg}.{n}") for (n, f), v in zip(fields, value, strict=True))
        )
    contiguous, writeable = spec["layout"] == "C", not spec["readonly"]
    if (
        type(value) is np.ndarray
        and value.dtype == spec["dtype"]
        and value.ndim == spec["ndim"]
        and value.flags.aligned
        and (value.flags.c_contiguous or not contiguous)
        and (value.flags.writeable or not writeable)
    ):
        return value
    got = (
        f"{value.dtype.name} {value.ndim}-d, C-contiguous {value.flags.c_contiguous}, "
        f"writeable {value.flags.writeable}, aligned {value.flags.aligned}"
        if isinstance(value, np.ndarray)
        else type(value).__name__
    )
    want = f"{spec['dtype']} {spec['ndim']}-d, aligned" + (", C-contiguous" if contiguous else "")
    raise TypeError(f"{kernel}: argument {arg!r} must be {want}, not {got}")


@cache
def _compiled_module() -> tuple[Any, str, dict]:
    """The compiled module, or None and why not, and the kernels' signatures it was
    compiled with (from its record)."""
    record_file = exports.record_path(Path(__file__).resolve().parent)
    if not record_file.is_file():
        return None, "not compiled (a source checkout, or an install that skipped it)", {}
    try:
        record = json.loads(record_file.read_text())
    except (OSError, ValueError) as exc:
        return None, _stale(f"its record {record_file.name} is unreadable ({exc})"), {}
    if "failed" in record:  # written by the install when compiling failed
        return None, _stale(f"compiling it at install failed: {record['failed']}"), {}
    if record.get("sources_sha256") != exports.sources_sha256():
        return None, _stale("the kernels' sources changed since it was compiled"), {}
    built = str(record.get("numpy", "")).split(".")[0]
    if built != np.__version__.split(".")[0]:
        return None, _stale(f"it was compiled with numpy {record.get('numpy')}"), {}
    try:
        module = importlib.import_module(f"{__package__}.{exports.MODULE}")
    except ImportError as exc:
        return None, _stale(f"it does not load ({exc})"), {}
    if Path(str(module.__file__)).name != record.get("module"):
        # Another Python's build beside it (one record per folder): not this one's.
        return None, _stale(f"its record is of {record.get('module')}, not of this Python's"), {}
    signatures = record.get("signatures", {})
    if not all(hasattr(module, name) and name in signatures for name in exports.EXPORTS):
        return None, _stale("it lacks some of the kernels"), {}
    return module, "", signatures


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
    module, reason, signatures = (None, f"{ENV}=jit", {}) if choice == "jit" else _compiled_module()
    if module is None and choice == "aot":
        raise RuntimeError(f"{ENV}=aot, but the compiled kernels cannot be used: {reason}")
    if module is not None:
        kernels = {
            name: Kernel(name, getattr(module, name), signatures[name]) for name in exports.EXPORTS
        }
    else:
        kernels = {
            name: Kernel(name, getattr(importlib.import_module(e.module), e.function))
            for name, e in exports.EXPORTS.items()
        }
    return LoopKernels(compiled=module is not None, reason=reason, **kernels)
