"""``coopmj view --replay RUN_DIR`` with a damaged or foreign run directory: each case is
refused by the real command in one line naming the file and what is wrong, exit status 2,
no traceback, before any viewer starts."""

from __future__ import annotations

import copy
import io
import shutil
import subprocess
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from numpy.lib import format as npy

from coopmj.scenario import build, load_scenario
from coopmj.sim.output import write_run
from coopmj.sim.runner import simulate

from .conftest import SMALL

ROOT = Path(__file__).resolve().parents[1]
NPZ = "timeseries.npz"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    """A real run directory (0.5 s of the small scenario: 26 samples of 4 robots)."""
    scenario = copy.deepcopy(SMALL)
    scenario["duration"] = 0.5
    setup = build(load_scenario(scenario))
    out = tmp_path_factory.mktemp("replay") / "run"
    write_run(out, setup, simulate(setup, progress=False))
    return out


def _arrays(run: Path) -> dict[str, np.ndarray]:
    with np.load(run / NPZ) as z:
        return {k: z[k] for k in z.files}


def _rewrite(change: Callable[[dict], None]) -> Callable[[Path], None]:
    def apply(run: Path) -> None:
        arrays = _arrays(run)
        change(arrays)
        np.savez(run / NPZ, **arrays)

    return apply


def _truncate(run: Path) -> None:
    data = (run / NPZ).read_bytes()
    (run / NPZ).write_bytes(data[: len(data) // 2])


def _flip_bytes(run: Path) -> None:
    data = bytearray((run / NPZ).read_bytes())
    data[len(data) // 3] ^= 0xFF  # inside a compressed member: its CRC no longer matches
    (run / NPZ).write_bytes(bytes(data))


def _single_npy(run: Path) -> None:
    pose = _arrays(run)["pose"]
    (run / NPZ).unlink()
    with open(run / NPZ, "wb") as f:
        np.save(f, pose)


def _huge_header(run: Path) -> None:
    # pose.npy's header claims 10^10 samples (3 TB); its data is the real 26 samples.
    arrays = _arrays(run)
    with zipfile.ZipFile(run / NPZ, "w") as archive:
        for name, value in arrays.items():
            buf = io.BytesIO()
            if name == "pose":
                header = {"descr": "<f8", "fortran_order": False, "shape": (10**10, 4, 3)}
                npy.write_array_header_1_0(buf, header)
                buf.write(value.tobytes())
            else:
                np.save(buf, value)
            archive.writestr(f"{name}.npy", buf.getvalue())


def _set_count(count: int) -> Callable[[Path], None]:
    def apply(run: Path) -> None:
        path = run / "scenario.yaml"
        path.write_text(path.read_text().replace("count: 4", f"count: {count}"))

    return apply


def _no_npz(run: Path) -> None:
    (run / NPZ).unlink()


def _npz_a_directory(run: Path) -> None:
    (run / NPZ).unlink()
    (run / NPZ).mkdir()


def _time_backwards(a: dict) -> None:
    a["time"] = a["time"][::-1].copy()


def _object_pose(a: dict) -> None:
    a["pose"] = np.array([{"x": 1.0}] * len(a["time"]), dtype=object)


CASES = [
    # (id, change to a good run directory, text the message must contain)
    ("truncated", _truncate, f"{NPZ}: a damaged or truncated zip file"),
    ("damaged", _flip_bytes, "Bad CRC-32 for file"),  # whichever reader meets it first
    ("text", lambda run: (run / NPZ).write_text("not an archive\n"), f"{NPZ}: not a zip file"),
    ("empty", lambda run: (run / NPZ).write_bytes(b""), f"{NPZ}: not a zip file"),
    ("single npy", _single_npy, f"{NPZ}: a single .npy array"),
    ("object array", _rewrite(_object_pose), f"{NPZ}: pose holds object data"),
    (
        "text array",
        _rewrite(lambda a: a.update(time=a["time"].astype(str))),
        f"{NPZ}: time holds <U32 data; allowed: numbers",
    ),
    ("more robots in scenario", _set_count(6), f"{NPZ}: 4 robots, but scenario.yaml has 6"),
    ("fewer robots in scenario", _set_count(3), f"{NPZ}: 4 robots, but scenario.yaml has 3"),
    ("huge header", _huge_header, f"{NPZ}: pose has shape (10000000000, 4, 3): larger than"),
    ("missing key", _rewrite(lambda a: a.pop("pose")), f"{NPZ} lacks pose"),
    ("time backwards", _rewrite(_time_backwards), f"{NPZ}: time is not finite and increasing"),
    ("no npz", _no_npz, f"not a run directory (no {NPZ})"),
    ("npz is a directory", _npz_a_directory, f"not a run directory (no {NPZ})"),
    (
        "bad scenario",
        lambda run: (run / "scenario.yaml").write_text("name: x\n"),
        "scenario.yaml: duration: required key missing",
    ),
]


def _view(run: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "coopmj.cli", "view", "--replay", str(run)]
        + ["--port", "0", "--max-seconds", "5"],  # bounded, should a refusal be missed
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )


def _refused(done: subprocess.CompletedProcess, run: Path, named: str) -> None:
    err = done.stderr
    assert done.returncode == 2, err
    assert "Traceback" not in err and err.count("\n") == 1, err
    assert err.startswith(f"coopmj: error: --replay {run}: ") and named in err, err
    assert not done.stdout  # no viewer was started


@pytest.mark.parametrize("change,named", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_damaged_run_directory_refused_in_one_line(recorded, tmp_path, change, named):
    run = tmp_path / "run"
    shutil.copytree(recorded, run)
    change(run)
    _refused(_view(run), run, named)


def test_missing_and_not_a_directory(tmp_path):
    _refused(_view(tmp_path / "nowhere"), tmp_path / "nowhere", "no such directory")
    (tmp_path / "file").write_text("x")
    _refused(_view(tmp_path / "file"), tmp_path / "file", "not a directory")


def test_the_good_run_directory_loads(recorded):
    # The refusals above are of changes to this directory, which itself plays back.
    from coopmj.viz.replay import load_replay

    setup, series = load_replay(recorded)
    assert len(series) == 26 and series.pose.shape[1] == setup.size == 4
