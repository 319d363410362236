"""Build hook: compile the MuJoCo loop's kernels ahead of time while installing.

hatchling runs this for every wheel it builds, including the one behind ``pip install -e``.
It calls :func:`coopmj.aot.build.build` from the source tree: into a temporary folder whose
module and record the wheel then carries in ``coopmj/aot/``, or, for an editable install,
straight into ``coopmj/aot/`` of the tree, where the editable install imports from. If
compiling fails (no C compiler, say) the install goes on without it, with a warning, and
leaves a record saying why, which every run repeats as a warning (pip shows a build's
output only with ``-v``): runs then compile the kernels with numba's JIT on first use, as
from a source checkout. ``COOPMJ_BUILD_AOT=0`` skips it.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from hatchling.builders.hooks.plugin.interface import BuildHookInterface


class AheadOfTimeKernels(BuildHookInterface):
    PLUGIN_NAME = "custom"

    def initialize(self, version: str, build_data: dict) -> None:
        self._temporary: str | None = None
        if self.target_name != "wheel" or os.environ.get("COOPMJ_BUILD_AOT", "1") == "0":
            return
        editable = version == "editable"
        if editable:
            folder = Path(self.root) / "coopmj" / "aot"
        else:
            self._temporary = tempfile.mkdtemp(prefix="coopmj-aot-")
            folder = Path(self._temporary)
        sys.path.insert(0, self.root)
        cache = tempfile.mkdtemp(prefix="coopmj-numba-cache-")
        os.environ["NUMBA_CACHE_DIR"] = cache  # numba reads it when first imported (below)
        start = time.perf_counter()
        scratch, tempfile.tempdir = tempfile.tempdir, cache  # pycc's build folders too
        try:
            from coopmj.aot.build import build, record_path

            files = build(folder)
        except Exception as exc:  # any failure: install without, runs use the JIT
            self.app.display_warning(
                f"coopmj: the loop's kernels were not compiled ahead of time ({exc}); runs "
                "will compile them with numba on first use"
            )
            # pip shows a build's warnings only with -v: the record says it to every run.
            failed = record_path(folder)
            failed.write_text(json.dumps({"failed": f"{type(exc).__name__}: {exc}"}) + "\n")
            if not editable:
                build_data["force_include"][str(failed)] = f"coopmj/aot/{failed.name}"
            return
        finally:
            tempfile.tempdir = scratch
            sys.path.remove(self.root)
            shutil.rmtree(cache, ignore_errors=True)
        self.app.display_info(
            f"coopmj: compiled the loop's kernels ahead of time in "
            f"{time.perf_counter() - start:.0f} s"
        )
        build_data["pure_python"] = False
        build_data["infer_tag"] = True
        if not editable:
            for path in files:
                build_data["force_include"][str(path)] = f"coopmj/aot/{path.name}"

    def finalize(self, version: str, build_data: dict, artifact_path: str) -> None:
        if self._temporary is not None:
            shutil.rmtree(self._temporary, ignore_errors=True)
