"""``coopmj compare``: the table on stdout, exit 1 when a row fails, and with ``--out`` every
row's run directory, the table as CSV and JSON and the overlay figures, whole or absent."""

from __future__ import annotations

import csv
import json

import pytest
import yaml

from coopmj.cli import main
from coopmj.cli.compare import FIELDS


@pytest.fixture
def scenario(small, tmp_path):
    small["duration"] = 0.5
    small["expect"] = {"after": 0.2, "formation_error_below": 10.0}
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(small))
    return path


FAIL = "expect.formation_error_below=1e-6"  # a bound no 0.5 s run meets


def _table(out: str) -> list[str]:
    return [line for line in out.splitlines() if line.startswith("|")]


def test_without_out_exit_status_follows_the_rows(scenario, tmp_path, capsys):
    assert main(["compare", str(scenario), "--variant", "controller.adapt=false"]) == 0
    captured = capsys.readouterr()
    lines = _table(captured.out)
    assert len(lines) == 4 and "pass" in lines[2] and "controller.adapt=false" in lines[3]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]  # nothing written
    assert main(["compare", str(scenario), "--variant", FAIL]) == 1
    captured = capsys.readouterr()
    assert _table(captured.out)[2].endswith("| pass |") and _table(captured.out)[3].endswith(
        "| fail |"
    )
    assert captured.err.strip().splitlines()[-1] == (
        f"coopmj: compare: row 2, {scenario} with {FAIL}: failed its expect"
    )


def test_out_keeps_every_run_the_table_and_the_overlays(scenario, tmp_path, capsys):
    out = tmp_path / "cmp"
    status = main(["compare", str(scenario), "--variant", FAIL, "--out", str(out)])
    assert status == 1
    printed = _table(capsys.readouterr().out)
    runs = sorted(p.name for p in (out / "runs").iterdir())
    assert runs == ["01-small", "02-small-expect.formation_error_below=1e-6"]
    for name in runs:  # the layout of `coopmj run`'s directory
        names = {p.name for p in (out / "runs" / name).iterdir()}
        assert {"metrics.json", "timeseries.npz", "timeseries.json", "scenario.yaml"} <= names
        assert "errors.png" in names
    table = json.loads((out / "table.json").read_text())
    with open(out / "table.csv", newline="") as f:
        reader = csv.DictReader(f)
        assert reader.fieldnames == FIELDS
        rows = list(reader)
    assert [r["row"] for r in table] == [1, 2] and [r["row"] for r in rows] == ["1", "2"]
    for r, c, line in zip(table, rows, printed[2:], strict=True):
        metrics = json.loads((out / r["run_dir"] / "metrics.json").read_text())
        for key in ("formation_error_tail_max", "settling_time_s", "expect_passed"):
            assert r[key] == metrics[key], key
        assert float(c["formation_error_final"]) == metrics["formation_error_final"]
        assert c["wheel_slip_peak"] == "" and r["wheel_slip_peak"] is None  # ideal plant
        assert f"| {metrics['formation_error_tail_max']:.3g} |" in line
    assert table[0]["expect_passed"] is True and table[1]["expect_passed"] is False
    assert table[1]["variant"] == FAIL and table[0]["variant"] == ""
    for png in ("errors.png", "estimate_error.png", "torque.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_out_is_refused_before_running_and_left_absent_when_interrupted(
    scenario, tmp_path, capsys, monkeypatch
):
    out = tmp_path / "cmp"
    out.mkdir()
    (out / "old").write_text("keep")
    assert main(["compare", str(scenario), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("coopmj: error: --out") and "not empty" in err and "\n" not in err
    assert main(["compare", str(scenario), "--force"]) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["compare", str(scenario), "--variant", "robots.count=x"]) == 2
    assert "robots.count" in capsys.readouterr().err

    import coopmj.sim.runner as runner

    real, calls = runner.simulate, []

    def second_row_interrupted(*a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(runner, "simulate", second_row_interrupted)
    with pytest.raises(KeyboardInterrupt):
        main(["compare", str(scenario), "--variant", "seed=1", "--out", str(out), "--force"])
    assert [p.name for p in out.iterdir()] == ["old"]  # the old directory, untouched
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no staging
