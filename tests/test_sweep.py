"""``coopmj sweep``: the table, resumption after an interruption, refused specs, Dask."""

from __future__ import annotations

import copy
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from coopmj.cli import main
from coopmj.sweep.execute import convergence_time

from .conftest import SMALL

AXES = {"seed": [0, 1], "controller.initial_estimates.mass": [1.0, 4.0]}


def _write_spec(tmp_path: Path, axes=None, duration: float = 1.0, **extra) -> Path:
    base = copy.deepcopy(SMALL)
    base.update(duration=duration, expect={"after": duration / 2, "formation_error_below": 0.6})
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(base))
    spec = {"base": "base.yaml", "name": "tiny", "axes": axes or AXES, **extra}
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def _rows(out: Path) -> pd.DataFrame:
    return pd.read_csv(out / "results.csv")


def test_table_has_every_point_axis_and_metric(tmp_path, capsys):
    spec, out = _write_spec(tmp_path), tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    csv, parquet = _rows(out), pd.read_parquet(out / "results.parquet")
    assert len(csv) == 4 and csv["point"].tolist() == [0, 1, 2, 3]
    assert set(zip(csv["seed"], csv["controller.initial_estimates.mass"], strict=True)) == {
        (0, 1.0),
        (0, 4.0),
        (1, 1.0),
        (1, 4.0),
    }
    for col in (
        "formation_error_final",
        "centroid_error_tail_max",
        "expect_passed",
        "expect_formation_error_max_after",
        "convergence_time",
        "convergence_time_threshold",
        "mass_estimate_final_max",
        "mass_true_mean",
        "per_robot_json",
        "wall_time_s",
    ):
        assert col in csv, col
    assert csv["error"].isna().all()
    assert (csv["convergence_time_threshold"] == 0.6).all()
    # Each point ran in a worker process, not here.
    assert not csv["worker"].str.endswith(f":{os.getpid()}").any()
    # Per-robot lists are kept whole as JSON beside their summary columns.
    per_robot = json.loads(csv["per_robot_json"][0])
    assert max(per_robot["mass_estimate_final"]) == pytest.approx(csv["mass_estimate_final_max"][0])

    assert list(csv.columns) == list(parquet.columns)
    for col in csv.columns:
        a, b = csv[col], parquet[col]
        if pd.api.types.is_numeric_dtype(a) and pd.api.types.is_numeric_dtype(b):
            np.testing.assert_array_equal(a.to_numpy(float), b.to_numpy(float), err_msg=col)
        else:  # text, and all-empty columns: CSV reads NaN where Parquet keeps None
            assert a.isna().tolist() == b.isna().tolist(), col
            assert a.dropna().astype(str).tolist() == b.dropna().astype(str).tolist(), col

    summary = json.loads((out / "summary.json").read_text())
    assert summary["points"] == 4 and summary["finished"] == 4 and summary["errors"] == 0
    assert summary["expect"]["evaluated"] == 4
    assert summary["expect"]["passed"] == int(csv["expect_passed"].sum())
    assert len(summary["grid"]["cells"]) == 2 and len(summary["grid"]["cells"][0]) == 2
    assert (out / "summary.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "spec.yaml").read_text() == spec.read_text()
    text = capsys.readouterr().out
    assert "expect passed:" in text and "| seed \\ controller.initial_estimates.mass |" in text


def test_resume_runs_only_missing_points(tmp_path, capsys):
    spec, out = _write_spec(tmp_path), tmp_path / "out"
    args = ["sweep", str(spec), "--out", str(out), "--workers", "2", "--quiet"]
    assert main(args) == 0
    first = _rows(out).set_index("key")["finished_at"]
    # Lose two finished points (and the tables), as if the sweep had been killed before them.
    lost = list(first.index[[0, 3]])
    for key in lost:
        (out / "points" / f"{key}.json").unlink()
    (out / "results.csv").unlink()
    capsys.readouterr()
    assert main(args) == 0
    assert "2 already done" in capsys.readouterr().out
    second = _rows(out).set_index("key")["finished_at"]
    assert len(second) == 4
    kept = [k for k in first.index if k not in lost]
    assert (second[kept] == first[kept]).all()
    assert (second[lost] > first.max()).all()
    assert main(args) == 0
    assert "4 already done" in capsys.readouterr().out
    assert (_rows(out).set_index("key")["finished_at"] == second).all()


def test_resume_after_kill_9(tmp_path, capsys):
    # Six points in one worker; the whole process group is killed once two are stored.
    spec = _write_spec(
        tmp_path,
        axes={"seed": [0, 1, 2], "controller.initial_estimates.mass": [1.0, 4.0]},
        duration=4.0,
    )
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "coopmj.cli",
            "sweep",
            str(spec),
            "--out",
            str(out),
            "--workers",
            "1",
            "--quiet",
        ],
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 60
        while len(list((out / "points").glob("*.json"))) < 2 and time.monotonic() < deadline:
            assert proc.poll() is None, "the sweep ended before it could be interrupted"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    stored = {
        p.stem: json.loads(p.read_text())["finished_at"] for p in (out / "points").glob("*.json")
    }
    assert 2 <= len(stored) < 6
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    assert f"{len(stored)} already done" in capsys.readouterr().out
    rows = _rows(out).set_index("key")
    assert len(rows) == 6 and rows["error"].isna().all()
    assert all(rows.loc[k, "finished_at"] == t for k, t in stored.items())


REFUSED = [
    # (description, change to the spec, text the one-line message must contain)
    ("unknown top-level key", {"axis": {"seed": [0]}}, "axis: unknown key in the spec"),
    ("unknown axis key", {"axes": {"robots.mas.spread": [0.1]}}, "axes.robots.mas.spread"),
    ("axis under a value", {"axes": {"seed.x": [1]}}, "axes.seed.x"),
    ("axis not a list", {"axes": {"seed": 3}}, "axes.seed"),
    ("empty axis", {"axes": {"seed": []}}, "axes.seed"),
    ("duplicate value", {"axes": {"seed": [1, 1]}}, "axes.seed"),
    (
        "bad value in one point",
        {"axes": {"seed": [0, 1], "robots.mass.spread": [0.2, 1.5]}},
        "point 1 (seed=0, robots.mass.spread=1.5): robots.mass.spread",
    ),
    (
        "zip of unequal lengths",
        {"zip": [{"controller.K": [[10, 1]], "controller.Gamma": [[5, 1], [1, 1]]}]},
        "zip[0]",
    ),
    (
        "zip row repeated",
        {"zip": [{"controller.K": [[10, 1], [10, 1]], "controller.Gamma": [[5, 1], [5, 1]]}]},
        "zip[0]: row 1 repeats row 0",
    ),
    ("key in set and axes", {"set": {"seed": 3}}, "axes.seed: given more than once"),
    ("unknown set key", {"set": {"durration": 3}}, "set.durration"),
    ("unknown convergence key", {"convergence": {"formation": 0.1}}, "convergence.formation"),
    ("missing base", {"base": "nowhere.yaml"}, "base:"),
]


@pytest.mark.parametrize("what,change,named", REFUSED, ids=[c[0] for c in REFUSED])
def test_refused_spec_one_line_exit_2(tmp_path, capsys, what, change, named):
    path = _write_spec(tmp_path)
    spec = yaml.safe_load(path.read_text())
    spec.update(change)
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("coopmj: error: ") and named in err, err
    assert not out.exists()  # refused before anything ran or was written


def test_workers_and_scheduler_together_refused(tmp_path, capsys):
    spec = _write_spec(tmp_path)
    assert main(["sweep", str(spec), "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_dask_local_cluster(tmp_path):
    from distributed import LocalCluster

    spec, out = _write_spec(tmp_path), tmp_path / "out"
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        assert (
            main(
                [
                    "sweep",
                    str(spec),
                    "--out",
                    str(out),
                    "--scheduler",
                    cluster.scheduler_address,
                    "--quiet",
                ]
            )
            == 0
        )
    rows = _rows(out)
    assert len(rows) == 4 and rows["error"].isna().all()
    assert rows["formation_error_final"].notna().all()
    assert not rows["worker"].str.endswith(f":{os.getpid()}").any()


def test_convergence_time_definition():
    t = np.arange(6.0)
    assert convergence_time(t, np.array([1, 0.1, 1, 0.1, 0.1, 0.1]), 0.5) == 3.0
    assert convergence_time(t, np.full(6, 0.1), 0.5) == 0.0
    assert math.isnan(
        convergence_time(t, np.array([1, 0.1, 0.1, 0.1, 0.1, 1]), 0.5)
    )  # left at the end
    assert (
        convergence_time(t, np.array([1, 0.1, np.nan, 0.1, 0.1, 0.1]), 0.5) == 3.0
    )  # NaN is not below
    assert math.isnan(convergence_time(t, np.full(6, 0.1), None))
    assert math.isnan(convergence_time(t, np.full(6, 0.1), 0.5, complete=False))


def test_failed_point_is_a_row_and_is_retried(tmp_path):
    from coopmj.sweep.execute import PointStore, run_point
    from coopmj.sweep.spec import Point

    bad = Point(
        index=0,
        key="0123456789abcdef",
        values={"seed": 0},
        coords=(0,),
        scenario={"name": "broken"},
        thresholds={},
    )
    row = run_point(bad)  # never raises: the sweep goes on and the table says why
    assert row["error"].startswith("ScenarioError") and row["seed"] == 0
    store = PointStore(tmp_path)
    store.write(row)
    assert store.rows([bad])[0]["error"] == row["error"]
    assert store.done([bad]) == set()  # so the next run tries it again
