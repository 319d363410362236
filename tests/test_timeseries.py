"""``timeseries.npz``: a run's Timeseries saves and loads whole, keeps the keys older run
directories have, and a file that is damaged or incomplete is refused by name."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from coopmj.figures.inputs import FigureInputs
from coopmj.figures.write import write_figures
from coopmj.scenario import build, load_scenario
from coopmj.sim.output import write_run
from coopmj.sim.runner import simulate
from coopmj.sim.timeseries import Timeseries

ROOT = Path(__file__).resolve().parents[1]

# The keys of a timeseries.npz as the recorder wrote them before Timeseries existed (ideal
# plant; the MuJoCo plant adds wheel_slip, saturated, floor_contact after params_true).
KEYS = (
    "time pose velocity torque z e_nu estimates params_true reference lyapunov "
    "lyapunov_kinematic formation_error centroid_error heading_error"
).split()
# Added since: the recorded nu_d_dot after params_true, the derived parameter convergence
# series at the end. Older files lack them and still load.
NOW = KEYS[:8] + ["nu_d_dot"] + KEYS[8:] + ["estimate_error", "excitation"]


@pytest.fixture
def run_dir(small, tmp_path):
    small["duration"] = 0.5
    setup = build(load_scenario(small))
    result = simulate(setup, progress=False)
    write_run(tmp_path / "run", setup, result)
    return tmp_path / "run", result.timeseries


def test_a_run_saves_and_loads_whole(run_dir):
    path, recorded = run_dir
    with np.load(path / "timeseries.npz") as z:
        assert z.files == NOW
    loaded = Timeseries.load(path / "timeseries.npz")
    assert len(loaded) == len(recorded) == 26  # 0.5 s every 0.02 s
    assert loaded.wheel_slip is None and loaded.floor_contact is None  # ideal plant
    for (name, a), (name_b, b) in zip(
        recorded.arrays().items(), loaded.arrays().items(), strict=True
    ):
        assert name == name_b
        np.testing.assert_array_equal(a, b, err_msg=name)


def test_the_diagnostics_round_trip(run_dir, tmp_path):
    _, recorded = run_dir
    n, m = len(recorded), recorded.pose.shape[1]
    diagnostics = {
        "wheel_slip": np.linspace(0, 1, n * m * 2).reshape(n, m, 2),
        "saturated": np.zeros((n, m, 2)),
        "floor_contact": np.ones((n, m)),
    }
    arrays = recorded.arrays()
    # In the order the MuJoCo plant's runs have them: after params_true.
    arrays = {**dict(list(arrays.items())[:9]), **diagnostics, **dict(list(arrays.items())[9:])}
    Timeseries(**arrays).save(tmp_path / "mj.npz")
    with np.load(tmp_path / "mj.npz") as z:
        assert z.files == NOW[:9] + list(diagnostics) + NOW[9:]
    loaded = Timeseries.load(tmp_path / "mj.npz")
    for name, value in diagnostics.items():
        np.testing.assert_array_equal(getattr(loaded, name), value)


def test_an_older_file_loads_with_its_convergence_series_derived(run_dir, tmp_path):
    """A timeseries.npz written before nu_d_dot was recorded: the estimate error is derived
    on load, the excitation (which needs nu_d_dot) is absent, and the figures still draw."""
    _, recorded = run_dir
    np.savez(tmp_path / "old.npz", **{k: recorded.arrays()[k] for k in KEYS})
    loaded = Timeseries.load(tmp_path / "old.npz")
    np.testing.assert_array_equal(loaded.estimate_error, recorded.estimate_error)
    assert loaded.nu_d_dot is None and loaded.excitation is None
    m = loaded.pose.shape[1]
    inputs = FigureInputs("old", offsets=np.zeros((m, 2)), edges=np.zeros((0, 2), int))
    assert "estimate_error.png" in write_figures(loaded, inputs, tmp_path)
    # with nu_d_dot but without the excitation (written in between): derived too
    np.savez(tmp_path / "mid.npz", **{k: recorded.arrays()[k] for k in KEYS + ["nu_d_dot"]})
    mid = Timeseries.load(tmp_path / "mid.npz")
    assert mid.excitation is not None
    np.testing.assert_array_equal(mid.excitation, recorded.excitation)


def test_load_refuses_a_truncated_file(run_dir, tmp_path):
    path, _ = run_dir
    data = (path / "timeseries.npz").read_bytes()
    cut = tmp_path / "cut.npz"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="cut.npz is not a readable npz file"):
        Timeseries.load(cut)


def test_load_names_the_missing_keys(run_dir, tmp_path):
    path, recorded = run_dir
    arrays = recorded.arrays()
    del arrays["lyapunov"], arrays["heading_error"]
    np.savez(tmp_path / "old.npz", **arrays)
    with pytest.raises(ValueError, match=r"^old.npz lacks lyapunov, heading_error$"):
        Timeseries.load(tmp_path / "old.npz")


def test_load_names_the_inconsistent_shapes(run_dir, tmp_path):
    _, recorded = run_dir
    arrays = recorded.arrays()
    arrays["pose"] = arrays["pose"][:-1]  # one sample short
    arrays["estimates"] = arrays["estimates"][:, :2]  # two robots of four
    np.savez(tmp_path / "odd.npz", **arrays)
    with pytest.raises(ValueError, match="odd.npz: inconsistent") as info:
        Timeseries.load(tmp_path / "odd.npz")
    message = str(info.value)
    assert "pose has shape (25, 4, 3)" in message and "estimates has shape (26, 2, 2)" in message
    assert "velocity" not in message


def test_view_refuses_an_incomplete_replay_in_one_line(run_dir):
    path, recorded = run_dir
    arrays = recorded.arrays()
    del arrays["centroid_error"]
    np.savez(path / "timeseries.npz", **arrays)
    done = subprocess.run(
        [sys.executable, "-m", "coopmj.cli", "view", "--replay", str(path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip().count("\n") == 0, done.stderr
    assert "timeseries.npz lacks centroid_error" in done.stderr
