"""numba's on-disk cache cannot hand the fused control loop a stale law.

numba keys a cached kernel on its own source file only, so a kernel that calls into
another file (the fused loop calls the law) would keep running the old code after that
file is edited. The kernels' cache is therefore keyed on one digest of their folder
(``coopmj/kernels``). This edits a copy of the package and runs it in fresh processes, as
a developer would: first run, edit of the law, second run. The same edit makes the run
pass over the kernels compiled at install (``coopmj.aot``)."""

from __future__ import annotations

import ast
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import coopmj
from coopmj import resources
from coopmj.plants.scene import ROBOT_FILE

# The fused loop's torques at the first control instant (plant construction runs one fused
# control period), and the compiled law evaluated directly on the same state.
PROBE = """
import json, coopmj
from coopmj.scenario import build, load_scenario
from coopmj.sim.loop import build_controller, make_plant
assert coopmj.__file__.startswith({root!r}), coopmj.__file__
scenario = {{
    "name": "probe", "seed": 0, "plant": "mujoco", "duration": 0.1,
    "control_dt": 0.01, "physics_dt": 0.002,
    "robots": {{"count": 3, "mass": {{"nominal": 4.0, "spread": 0.5}},
                "inertia": {{"nominal": 0.08, "spread": 0.5}},
                "initial": {{"position_spread": 0.3, "heading_spread": 0.1}}}},
    "formation": {{"shape": "polygon", "radius": 1.0}},
    "graph": {{"topology": "ring"}},
    "trajectory": {{"type": "circle", "radius": 4.0, "rate": 0.5}},
    "controller": {{"K": [20.0, 2.0], "Gamma": [5.0, 0.5]}},
}}
setup = build(load_scenario(scenario))
plant = make_plant(setup, build_controller(setup))
assert plant.fused and plant.controller.law is not None
snap = plant.snapshot()
direct = plant.controller.evaluate(0.0, snap.pose, snap.nu, snap.a_hat)
print(json.dumps({{"fused": snap.control.tau.tolist(), "direct": direct.tau.tolist(),
                  "ahead": plant.kernels_compiled_ahead}}))
"""


def _probe(root: Path, cache: Path) -> tuple[np.ndarray, np.ndarray, bool]:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(root)}
    run = subprocess.run(
        [sys.executable, "-c", PROBE.format(root=str(root))],
        cwd=root,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout.strip().splitlines()[-1])
    return np.array(result["fused"]), np.array(result["direct"]), result["ahead"]


@pytest.mark.slow
def test_fused_loop_follows_an_edit_of_the_law(tmp_path):
    root, cache = tmp_path / "copy", tmp_path / "numba-cache"
    package = Path(coopmj.__file__).parent
    shutil.copytree(package, root / "coopmj", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(resources.model_path(ROBOT_FILE).parent, root / "models")
    fused, direct, ahead = _probe(root, cache)  # fills the cache
    np.testing.assert_allclose(fused, direct, rtol=1e-9, atol=1e-12)
    assert any(cache.rglob("*.nbi")), "the first run should have filled numba's cache"
    # The copy carries the module compiled at install (coopmj.aot), current until the edit.
    assert ahead, "the fused loop should run the kernels compiled ahead of time"

    law = root / "coopmj" / "kernels" / "law.py"
    text = law.read_text()
    line = "eta1 = -dis1 - mu * s[j, 0] + w1"
    assert text.count(line) == 1, "the law's eta1 line moved: update this test"
    law.write_text(text.replace(line, "eta1 = -dis1 - mu * s[j, 0] + 2.0 * w1"))

    edited_fused, edited_direct, ahead = _probe(root, cache)
    assert not np.allclose(edited_direct, direct, rtol=1e-3), "the edit should change tau"
    np.testing.assert_allclose(edited_fused, edited_direct, rtol=1e-9, atol=1e-12)
    assert not ahead, "a module compiled from the old law must be passed over"


def test_the_kernels_import_nothing_else_from_the_package():
    """The kernels' folder is the ground floor: its files import only each other (and
    third-party packages), so its digest covers every line a kernel can compile in."""
    from coopmj import kernels

    for path in sorted(kernels.FOLDER.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                assert node.level <= 1, f"{path.name}: imports from outside coopmj/kernels"
                assert node.level == 1 or not (node.module or "").startswith("coopmj"), (
                    f"{path.name}: imports {node.module}"
                )
            elif isinstance(node, ast.Import):
                assert not any(a.name.startswith("coopmj") for a in node.names), path.name


def test_an_edit_of_any_kernel_file_changes_the_cache_folder(tmp_path):
    """Every file of the folder is in the digest that names numba's cache folder and that
    the module compiled at install is recorded with."""
    from coopmj import kernels

    copy = tmp_path / "kernels"
    shutil.copytree(kernels.FOLDER, copy, ignore=shutil.ignore_patterns("__pycache__"))
    assert kernels.sources_digest(copy) == kernels.DIGEST
    for path in sorted(copy.glob("*.py")):
        text = path.read_text()
        path.write_text(text + "\n# edited\n")
        assert kernels.sources_digest(copy) != kernels.DIGEST, path.name
        path.write_text(text)


def test_kernels_cache_under_the_digest():
    from coopmj import kernels
    from coopmj.kernels import jit, law

    assert kernels.DIGEST[:16] in jit.CACHE_DIR
    assert law.local_terms._cache._cache_path.startswith(jit.CACHE_DIR)
