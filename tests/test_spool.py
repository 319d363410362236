"""A large run's series spooled to disk while it goes (coopmj/sim/spool.py): the same run,
bit for bit, as one recorded in memory, and the same ``timeseries.npz``, byte for byte;
the spool never reaches the run directory, and a run that stops early keeps its samples.

The threshold and the block are lowered here so that a small run spools, in blocks
smaller than the plant's own blocks of samples (the block grows to take them)."""

from __future__ import annotations

import copy
import filecmp
from pathlib import Path

import numpy as np
import pytest

from coopmj.cli import main
from coopmj.scenario import build, load_scenario
from coopmj.sim import recorder as recorder_module
from coopmj.sim.loop import build_controller, make_plant
from coopmj.sim.npz import write_npz
from coopmj.sim.runner import simulate
from coopmj.sim.timeseries import Timeseries

TIMING = {"wall_time_s", "real_time_factor"}


@pytest.fixture
def spool_everything(monkeypatch):
    monkeypatch.setattr(recorder_module, "SPOOL_ABOVE", 0)
    monkeypatch.setattr(recorder_module, "SPOOL_BLOCK_BYTES", 3000)  # a few samples


def _faulted(mj):
    s = copy.deepcopy(mj)
    s["graph"] = {"topology": "complete", "weight": 0.05, "max_age": 0.5}
    s["faults"] = [
        {"robot": 1, "at": 1.0, "kind": "stop_broadcasting"},
        {"robot": 3, "at": 1.5, "kind": "remove"},
    ]
    return s


def _same_runs(a, b) -> None:
    A, B = a.timeseries.arrays(), b.timeseries.arrays()
    assert A.keys() == B.keys()
    for name in A:
        np.testing.assert_array_equal(A[name], B[name], err_msg=name)
    for key in a.metrics.keys() - TIMING:  # by repr: NaN (no tail of a short run) is NaN
        assert repr(a.metrics[key]) == repr(b.metrics[key]), key


@pytest.mark.parametrize("case", ["mujoco", "faults", "ideal"])
def test_a_spooled_run_is_the_run_in_memory(small, mj, tmp_path, monkeypatch, case):
    scenario = {"mujoco": mj, "faults": _faulted(mj), "ideal": small}[case]
    setup = build(load_scenario(scenario))
    in_memory = simulate(setup)
    monkeypatch.setattr(recorder_module, "SPOOL_ABOVE", 0)
    monkeypatch.setattr(recorder_module, "SPOOL_BLOCK_BYTES", 3000)
    spooled = simulate(setup, spool=tmp_path / "spool")
    assert isinstance(spooled.timeseries.pose, np.memmap)  # it did spool
    assert not isinstance(in_memory.timeseries.pose, np.memmap)
    if case == "faults":
        assert spooled.timeseries.robot_active.min() == 0.0  # a robot did drop out
    _same_runs(in_memory, spooled)
    # The npz copies the spooled files: the same bytes as numpy's savez of the same arrays.
    spooled.timeseries.save(tmp_path / "spooled.npz")
    np.savez(tmp_path / "savez.npz", allow_pickle=False, **in_memory.timeseries.arrays())
    assert filecmp.cmp(tmp_path / "spooled.npz", tmp_path / "savez.npz", shallow=False)


def test_a_run_below_the_threshold_is_not_spooled(mj, tmp_path):
    result = simulate(build(load_scenario(mj)), spool=tmp_path / "spool")
    assert not isinstance(result.timeseries.pose, np.memmap)
    assert not (tmp_path / "spool").exists()


def test_a_diverged_spooled_run_keeps_what_it_recorded(mj, tmp_path, spool_everything):
    """Physics blown up at t = 1 s (as tests/test_mujoco_plant.py does it): the spooled run
    keeps its second of samples, the same as the run recorded in memory."""
    setup = build(load_scenario(mj))

    def run(spool):
        plant = make_plant(setup, build_controller(setup))

        def corrupt(snap):
            if snap.t >= 1.0:
                plant.data.qvel[:] = np.inf

        return simulate(setup, plant=plant, on_sample=corrupt, spool=spool)

    spooled = run(tmp_path / "spool")
    assert spooled.diverged and isinstance(spooled.timeseries.pose, np.memmap)
    assert 0.99 <= spooled.timeseries.time[-1] < 1.02
    recorder_module.SPOOL_ABOVE = 2**62  # the same run, in memory (the fixture restores it)
    _same_runs(run(None), spooled)


def test_the_cli_leaves_no_spool_and_writes_the_series(mj, tmp_path, spool_everything, monkeypatch):
    import yaml

    from coopmj.sim import spool as spool_module

    folders = []
    real = spool_module.Spool.__init__

    def spy(self, folder, shapes):
        folders.append(Path(folder))
        real(self, folder, shapes)

    monkeypatch.setattr(spool_module.Spool, "__init__", spy)
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(mj))
    out = tmp_path / "run"
    assert (
        main(["run", str(tmp_path / "s.yaml"), "--quiet", "--no-figures", "--out", str(out)]) == 0
    )
    assert len(folders) == 1 and folders[0].name == ".series"  # it did spool, in the staging
    assert sorted(p.name for p in out.iterdir()) == [
        "metrics.json",
        "scenario.yaml",
        "timeseries.json",
        "timeseries.npz",
    ]
    assert not any(p.name.startswith(".") for p in tmp_path.iterdir())  # no staging left
    written = Timeseries.load(out / "timeseries.npz")
    again = simulate(build(load_scenario(mj)))  # in memory (the spool is an instruction)
    for name, value in again.timeseries.arrays().items():
        np.testing.assert_array_equal(getattr(written, name), value, err_msg=name)


def test_write_npz_names_and_empty_series(tmp_path):
    arrays = {"a": np.arange(6.0).reshape(2, 3), "b": np.zeros((0, 4)), "c": np.array(1.5)}
    write_npz(tmp_path / "x", arrays)  # ".npz" added, as savez adds it
    with np.load(tmp_path / "x.npz") as z:
        assert z.files == ["a", "b", "c"]
        for name, value in arrays.items():
            np.testing.assert_array_equal(z[name], value)
            assert z[name].shape == value.shape


def test_a_memmap_that_is_part_of_its_file_is_written_as_its_values(tmp_path):
    raw = tmp_path / "raw.f8"
    np.arange(12.0).tofile(raw)
    mapped = np.memmap(raw, dtype=np.float64, mode="r", shape=(4, 3))
    write_npz(tmp_path / "x.npz", {"whole": mapped, "part": mapped[1:3], "col": mapped[:, 1]})
    with np.load(tmp_path / "x.npz") as z:
        np.testing.assert_array_equal(z["whole"], np.arange(12.0).reshape(4, 3))
        np.testing.assert_array_equal(z["part"], np.arange(3.0, 9.0).reshape(2, 3))
        np.testing.assert_array_equal(z["col"], [1.0, 4.0, 7.0, 10.0])


def test_the_spool_folder_lives_in_the_staging_directory(tmp_path):
    from coopmj.sim.output import RunDirectory

    out = RunDirectory(tmp_path / "run")
    assert out.spool.parent == out.staging and out.spool.name.startswith(".")
    out.discard()
    assert list(Path(tmp_path).iterdir()) == []


def test_a_full_disk_while_spooling_is_one_line_and_leaves_nothing(
    mj, tmp_path, spool_everything, monkeypatch, capsys
):
    """The spool's files on a full disk (/dev/full: every write fails with ENOSPC): the
    CLI's usual one-line --out error, exit 2, and no staging folder left."""
    import builtins

    import yaml

    from coopmj.sim import spool as spool_module

    monkeypatch.setattr(
        spool_module,
        "open",
        lambda path, mode, **kw: builtins.open("/dev/full", "wb", **kw),
        raising=False,
    )
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(mj))
    status = main(["run", str(tmp_path / "s.yaml"), "--quiet", "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err.strip()
    assert status == 2
    assert err.startswith("coopmj: error: --out cannot write ") and "No space left" in err
    assert ".series" in err and "\n" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]


def test_figures_draw_from_a_spooled_run(mj, tmp_path, spool_everything):
    """The figures read the spooled series through their maps: the same files as from
    the run in memory."""
    from coopmj.figures.write import FigureInputs, write_figures

    setup = build(load_scenario(mj))
    spooled = simulate(setup, spool=tmp_path / "spool")
    assert isinstance(spooled.timeseries.pose, np.memmap)
    recorder_module.SPOOL_ABOVE = 2**62  # the same run, in memory (the fixture restores it)
    in_memory = simulate(setup)
    for name, result in (("a", spooled), ("b", in_memory)):
        (tmp_path / name).mkdir()
        inputs = FigureInputs.of(setup, result.metrics)
        write_figures(result.timeseries, inputs, tmp_path / name, "svg", workers=1)
    files = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert files and files == sorted(p.name for p in (tmp_path / "b").iterdir())
    for f in files:
        assert filecmp.cmp(tmp_path / "a" / f, tmp_path / "b" / f, shallow=False), f


def test_an_interrupted_spooled_run_keeps_what_it_recorded(mj, tmp_path, spool_everything):
    """Ctrl-C at t = 1 s (keep_on_interrupt, as the CLI runs): the spooled run keeps its
    samples, the same as the run in memory."""
    setup = build(load_scenario(mj))

    def stop(snap):
        if snap.t >= 1.0:
            raise KeyboardInterrupt

    spooled = simulate(setup, on_sample=stop, keep_on_interrupt=True, spool=tmp_path / "s")
    assert spooled.interrupted is not None and isinstance(spooled.timeseries.pose, np.memmap)
    assert 0.99 <= spooled.timeseries.time[-1] < 1.02
    recorder_module.SPOOL_ABOVE = 2**62
    _same_runs(simulate(setup, on_sample=stop, keep_on_interrupt=True), spooled)


def test_an_append_stopped_midway_is_cut_back(tmp_path, monkeypatch):
    """An interrupt between two fields' writes: the files are cut back to the samples all
    of them held."""
    from coopmj.sim import spool as spool_module

    spool = spool_module.Spool(tmp_path / "s", {"a": (2,), "b": (3,)})
    spool.append({"a": np.ones((4, 2)), "b": np.ones((4, 3))})
    real_open, calls = open, []

    def interrupted_open(path, mode, **kw):
        calls.append(path)
        if len(calls) == 2:  # the second field's file
            raise KeyboardInterrupt
        return real_open(path, mode, **kw)

    monkeypatch.setattr(spool_module, "open", interrupted_open, raising=False)
    with pytest.raises(KeyboardInterrupt):
        spool.append({"a": np.full((5, 2), 2.0), "b": np.full((5, 3), 2.0)})
    assert spool.rows == 4
    assert (tmp_path / "s" / "a.f8").stat().st_size == 4 * 2 * 8  # cut back
    assert (tmp_path / "s" / "b.f8").stat().st_size == 4 * 3 * 8
    np.testing.assert_array_equal(spool.mapped("a"), np.ones((4, 2)))


def test_a_block_whose_append_was_interrupted_is_counted_once(tmp_path, monkeypatch):
    """The recorder's block survives an interrupted append: its samples are counted once,
    and the next append writes them."""
    from coopmj.cli.load import load_setup

    from .conftest import SCENARIOS

    monkeypatch.setattr(recorder_module, "SPOOL_ABOVE", 0)
    setup = load_setup(SCENARIOS / "mujoco_circle.yaml")
    rec = recorder_module.Recorder(
        10, 3, np.zeros((3, 2)), setup.trajectory, np.array([5.0, 0.5]), None, None, tmp_path
    )
    rec._row = 2  # two samples in the block
    append = rec._spool.append
    monkeypatch.setattr(
        rec._spool, "append", lambda blocks: (_ for _ in ()).throw(KeyboardInterrupt)
    )
    with pytest.raises(KeyboardInterrupt):
        rec._write_block()
    assert rec.n == 2 and rec._row == 2 and rec._spool.rows == 0
    monkeypatch.setattr(rec._spool, "append", append)
    rec._write_block()
    assert rec.n == 2 and rec._row == 0 and rec._spool.rows == 2


def test_a_spooled_recorder_with_no_samples(tmp_path, spool_everything):
    from coopmj.cli.load import load_setup

    from .conftest import SCENARIOS

    setup = load_setup(SCENARIOS / "mujoco_circle.yaml")
    rec = recorder_module.Recorder(
        10, 3, np.zeros((3, 2)), setup.trajectory, np.array([5.0, 0.5]), None, None, tmp_path
    )
    ts = rec.timeseries()
    assert rec._spool is not None and len(ts) == 0
    assert ts.pose.shape == (0, 3, 3) and ts.excitation.shape == (0, 3)


def test_the_sample_block_cap_changes_nothing(mj, monkeypatch):
    """The MuJoCo plant's compiled blocks of samples capped at one sample each (as 4 MB
    caps them for many robots): the same run, bit for bit."""
    from coopmj.plants import mujoco_plant

    setup = build(load_scenario(mj))
    whole = simulate(setup)
    monkeypatch.setattr(mujoco_plant, "_SAMPLE_BLOCK_BYTES", 1)
    sizes = []
    real = mujoco_plant.MujocoPlant._samples

    def counting(self, *args):
        sizes.append(args[-1])
        return real(self, *args)

    monkeypatch.setattr(mujoco_plant.MujocoPlant, "_samples", counting)
    capped = simulate(setup)
    assert sizes and max(sizes) == 1  # one sample per compiled call
    _same_runs(whole, capped)
