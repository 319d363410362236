"""Compile the loop's kernels ahead of time (numba's ``pycc``), at install or by hand.

``python -m coopmj.aot.build`` rebuilds the module in place (after an edit of the kernels'
sources, which otherwise makes runs fall back to numba's JIT); the install runs the same
:func:`build` from ``hatch_build.py``. numba is needed here, never at run time.

Each kernel of :data:`.exports.EXPORTS` is compiled from its numba dispatcher's Python
function, so the compiled code is the JIT's: the same functions and options (no
fast-math, so the same arithmetic: the tests compare the runs bit for bit), and, as the
JIT's ``nogil=True``, the GIL released while a kernel runs. It is compiled for the CPU
architecture's baseline (pycc's default), not for this machine's CPU as the JIT is: a
wheel built here then runs on any CPU of the architecture, and the kernels, scalar loops
around MuJoCo's own calls, lose nothing measurable by it. Beside the module,
``<module>.json`` records the digest of the sources it was compiled from
(:func:`.exports.sources_sha256`), the module's file
name and the versions it was compiled with, for :mod:`.load`.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
import tempfile
import time
import warnings
from pathlib import Path

from . import exports
from .exports import record_path

__all__ = ["build", "record_path"]


def numba_type(spec: dict):
    """numba's type of an :func:`.exports.spec`."""
    from numba import types

    kind = spec["kind"]
    if kind == "scalar":
        return {"float64": types.float64, "int64": types.int64, "bool": types.boolean}[
            spec["dtype"]
        ]
    if kind == "array":
        dtype = getattr(types, spec["dtype"])
        return types.Array(dtype, spec["ndim"], spec["layout"], readonly=spec["readonly"])
    if kind == "tuple":
        return types.Tuple([numba_type(item) for item in spec["items"]])
    record = getattr(importlib.import_module(spec["module"]), spec["name"])
    return types.NamedTuple([numba_type(f) for _, f in spec["fields"]], record)


def _signature(sig: dict):
    return numba_type(sig["returns"])(*(numba_type(a) for _, a in sig["args"]))


def _releasing_gil(flags: type) -> type:
    class Flags(flags):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.release_gil = True

    return Flags


def build(folder: Path) -> list[Path]:
    """Compile :data:`.exports.EXPORTS` into ``folder``; returns the files written (the
    module and its record). Raises whatever numba or the C toolchain raise."""
    import numba
    import numpy

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        # pycc is "pending deprecation" (numba 0.57) with no replacement yet.
        warnings.simplefilter("ignore", numba.NumbaPendingDeprecationWarning)
        from numba.pycc import CC, compiler

    digest = exports.sources_sha256()
    kernels = {
        name: getattr(importlib.import_module(e.module), e.function).py_func
        for name, e in exports.EXPORTS.items()
    }
    signatures = {name: exports.signature(function) for name, function in kernels.items()}
    cc = CC(exports.MODULE)
    cc.output_dir = str(folder)
    cc.verbose = False
    for name, function in kernels.items():
        cc.export(name, _signature(signatures[name]))(function)
    # pycc's exports are numba's own CPython wrappers, made with the compile flags, which
    # pycc creates without the one that the JIT's nogil=True sets: set it for them.
    flags = compiler.Flags
    compiler.Flags = _releasing_gil(flags)
    try:
        cc.compile()
    finally:
        compiler.Flags = flags
    module = folder / cc.output_file
    record = {
        "sources_sha256": digest,
        "module": module.name,
        "signatures": signatures,
        "numba": numba.__version__,
        "numpy": numpy.__version__,
        "python": sys.version.split()[0],
    }
    if exports.sources_sha256() != digest:
        raise RuntimeError("the kernels' sources changed while they were compiled")
    record_path(folder).write_text(json.dumps(record, indent=2) + "\n")
    return [module, record_path(folder)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m coopmj.aot.build", description=__doc__.splitlines()[0]
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=Path(__file__).resolve().parent,
        help="the folder to write into (default: this package's, where runs look)",
    )
    args = parser.parse_args(argv)
    start = time.perf_counter()
    # A fresh numba cache: the callees are compiled from the sources present, never taken
    # from a cache of older ones, and nothing is left in the source tree.
    with tempfile.TemporaryDirectory() as cache:
        os.environ["NUMBA_CACHE_DIR"] = cache
        files = build(args.out)
    print(f"compiled {', '.join(map(str, files))} in {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
