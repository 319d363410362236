"""``coopmj export RUN_DIR --format csv|mat``: every array of ``timeseries.npz`` comes back
from the CSV tables and the .mat file exactly, and bad input is refused in one line."""

from __future__ import annotations

import csv
import os

import numpy as np
import pytest
from scipy.io import loadmat

from coopmj.cli import main
from coopmj.scenario import build, load_scenario
from coopmj.sim.output import write_run
from coopmj.sim.runner import simulate
from coopmj.sim.timeseries import Timeseries


@pytest.fixture(params=["ideal", "mujoco", "network"])
def run_dir(request, tmp_path):
    scenario = request.getfixturevalue("small" if request.param == "ideal" else "mj")
    scenario["duration"] = 0.3
    if request.param == "network":  # the (e, 2), (n, e) and (n, e, 2) series of issue 14
        scenario["graph"].update(packet_loss=0.3, jitter=0.03)
        scenario["faults"] = [{"robot": 1, "at": 0.1, "kind": "remove"}]
    setup = build(load_scenario(scenario))
    return write_run(tmp_path / "run", setup, simulate(setup, progress=False))


def _read(path):
    with open(path, newline="") as f:
        header = next(csv.reader(f))
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def test_csv_tables_hold_every_array_bit_for_bit(run_dir, capsys):
    assert main(["export", str(run_dir), "--format", "csv"]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {run_dir / 'csv'}"
    ts = Timeseries.load(run_dir / "timeseries.npz")
    n, m = len(ts), ts.pose.shape[1]
    s_head, samples = _read(run_dir / "csv" / "samples.csv")
    r_head, robots = _read(run_dir / "csv" / "robots.csv")
    assert samples.shape == (n, len(s_head)) and robots.shape == (n * m, len(r_head))
    np.testing.assert_array_equal(robots[:, r_head.index("robot")], np.tile(np.arange(m), n))
    with open(run_dir / "csv" / "columns.csv", newline="") as f:
        columns = list(csv.DictReader(f))
    described = {(c["file"], c["column"]) for c in columns}
    tables = [("samples.csv", s_head, samples, n), ("robots.csv", r_head, robots, n * m)]
    if ts.links is not None:
        e = len(ts.links)
        l_head, links = _read(run_dir / "csv" / "links.csv")
        assert links.shape == (n * e, len(l_head))
        tables.append(("links.csv", l_head, links, n * e))
        np.testing.assert_array_equal(links[:, l_head.index("links_j")], np.tile(ts.links[:, 1], n))
        np.testing.assert_array_equal(
            links[:, l_head.index("message_age_at_j")], ts.message_age[..., 1].ravel()
        )
    else:
        assert not (run_dir / "csv" / "links.csv").exists()
    assert described == {(file, c) for file, head, _, _ in tables for c in head}
    for name, a in ts.arrays().items():
        mine = [c for c in columns if c["array"] == name]
        assert mine and all(c["unit"] and c["meaning"] for c in mine), name
        for file, head, table, rows in tables:
            cols = [head.index(c["column"]) for c in mine if c["file"] == file]
            if cols and name == "links":
                np.testing.assert_array_equal(table[:, cols], np.tile(a, (n, 1)), err_msg=name)
            elif cols and not (name == "time" and file != "samples.csv"):
                np.testing.assert_array_equal(table[:, cols], a.reshape(rows, -1), err_msg=name)
    np.testing.assert_array_equal(robots[:, r_head.index("time")], np.repeat(ts.time, m))
    np.testing.assert_array_equal(robots[:, r_head.index("torque_left")], ts.torque[..., 1].ravel())


def test_mat_file_holds_every_array(run_dir, tmp_path, capsys):
    out = tmp_path / "run.mat"
    assert main(["export", str(run_dir), "--format", "mat", "--out", str(out)]) == 0
    mat = loadmat(out)
    ts = Timeseries.load(run_dir / "timeseries.npz")
    for name, a in ts.arrays().items():
        want = a[:, None] if a.ndim == 1 else a  # (n,) as a column
        np.testing.assert_array_equal(mat[name], want, err_msg=name)
    assert str(mat["units"]["torque"][0, 0][0]) == "N m"
    assert out.stat().st_mode & 0o044  # readable as any written file, not mkstemp's 0600
    capsys.readouterr()
    assert main(["export", str(run_dir), "--format", "mat", "--out", str(out)]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["export", str(run_dir), "--format", "mat", "--out", str(out), "--force"]) == 0


def test_bad_input_is_refused_in_one_line(small, tmp_path, capsys):
    small["duration"] = 0.1
    setup = build(load_scenario(small))
    run = write_run(tmp_path / "run", setup, simulate(setup, progress=False))
    (tmp_path / "empty").mkdir()
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "timeseries.npz").write_bytes(b"not a zip")
    (run / "csv").mkdir()
    (run / "csv" / "x").write_text("keep")
    cases = [
        (["export", str(tmp_path / "missing"), "--format", "csv"], "does not exist"),
        (["export", str(tmp_path / "empty"), "--format", "mat"], "holds no timeseries.npz"),
        (["export", str(tmp_path / "broken"), "--format", "csv"], "not a readable npz"),
        (["export", str(run), "--format", "csv"], "not empty"),
        (["export", str(run), "--format", "mat", "--out", str(tmp_path / "no/x.mat")], "folder"),
        (["export", str(run), "--format", "mat", "--out", str(tmp_path)], "is a directory"),
    ]
    for argv, message in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert err.startswith("coopmj: error: ") and message in err and "\n" not in err, err
    assert (run / "csv" / "x").read_text() == "keep"
    assert [p.name for p in tmp_path.rglob(".*")] == []  # no partial files left


def test_outputs_get_the_umask_mode_not_the_staging_one(small, tmp_path):
    # Run directories and exports are staged in mkdtemp/mkstemp areas, private to the user
    # (0700 / 0600); what lands must carry the mode any new file would (umask 022 here).
    small["duration"] = 0.05
    setup = build(load_scenario(small))
    old = os.umask(0o022)
    try:
        run_dir = write_run(tmp_path / "run", setup, simulate(setup, progress=False))
        assert main(["export", str(run_dir), "--format", "csv"]) == 0
        assert main(["export", str(run_dir), "--format", "mat"]) == 0
    finally:
        os.umask(old)
    for path in (run_dir, run_dir / "csv"):
        assert path.stat().st_mode & 0o777 == 0o755, path
    for path in (
        run_dir / "metrics.json",
        run_dir / "csv" / "samples.csv",
        run_dir / "timeseries.mat",
    ):
        assert path.stat().st_mode & 0o777 == 0o644, path
