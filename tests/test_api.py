"""The Python API (coopmj/api.py): README.md's example runs as printed, and gives the run
``coopmj run`` gives; overrides are refused by key like ``--set``."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

import coopmj
from coopmj.cli import main
from coopmj.figures.write import FIGURES

ROOT = Path(__file__).resolve().parents[1]


def _readme_example() -> str:
    readme = (ROOT / "README.md").read_text()
    block = re.search(r"<!-- api-example -->(.*?)<!-- end -->", readme, re.S)
    assert block, "README.md has no <!-- api-example --> ... <!-- end --> block"
    code = re.search(r"```python\n(.*?)```", block.group(1), re.S)
    assert code, "the api-example block has no python code"
    return code.group(1)


def test_the_readme_example_runs_and_matches_coopmj_run(tmp_path, capsys):
    namespace: dict = {}
    with pytest.warns(UserWarning, match="expect.after scaled with duration"):
        exec(compile(_readme_example(), "README.md api-example", "exec"), namespace)
    run, path = namespace["run"], namespace["path"]
    assert isinstance(run, coopmj.Run) and path == Path("runs/api-example")
    assert run.series.pose.shape == (len(run.series.time), run.setup.size, 3)
    saved = json.loads((tmp_path / path / "metrics.json").read_text())
    assert (tmp_path / path / "timeseries.json").is_file()
    scenario = ROOT / "scenarios" / "paper_fig3.yaml"
    cli_out = tmp_path / "cli"
    main(
        [
            "run",
            str(scenario),
            "--set",
            "duration=2.0",
            "--out",
            str(cli_out),
            "--quiet",
            "--no-figures",
        ]
    )
    cli = json.loads((cli_out / "metrics.json").read_text())
    timing = {"wall_time_s", "real_time_factor"}
    assert {k: v for k, v in saved.items() if k not in timing} == {
        k: v for k, v in cli.items() if k not in timing
    }


def test_overrides_are_python_values_refused_by_key(small):
    s = coopmj.load(small, overrides={"duration": 0.5, "controller.adapt": False, "seed": 3})
    assert (s.duration, s.controller.adapt, s.seed) == (0.5, False, 3)
    assert coopmj.load(small, overrides={"robots.mass.spread": 0.25}).robots.mass.spread == 0.25
    with pytest.raises(coopmj.ScenarioError, match="controller.adapt"):
        coopmj.load(small, overrides={"controller.adapt": "maybe"})
    with pytest.raises(coopmj.ScenarioError, match="controler"):
        coopmj.load(small, overrides={"controler.adapt": False})
    with pytest.raises(coopmj.ScenarioError, match="duration"):
        coopmj.load(small, overrides={"duration": object()})
    with pytest.raises(FileNotFoundError, match="no_such_scenario"):
        coopmj.load("no_such_scenario")


def test_a_run_from_the_api_has_its_metrics_and_series(small, tmp_path):
    small["expect"] = {"after": 0.2, "formation_error_below": 10.0}
    run = coopmj.simulate(coopmj.load(small, overrides={"duration": 0.4, "expect.after": 0.3}))
    assert run.passed is True and run.diverged is None and run.scenario.duration == 0.4
    assert run.metrics["settling_time_s"] == 0.0
    assert run.metrics["formation_error_final"] == run.series.formation_error[-1]
    with pytest.raises(Exception, match="not empty"):
        (tmp_path / "r").mkdir()
        (tmp_path / "r" / "x").write_text("")
        run.save(tmp_path / "r")
    drawn = run.save(tmp_path / "figures")  # with the figures `coopmj run` draws
    assert sorted(p.name for p in drawn.glob("*.png")) == sorted(f"{s}.png" for s in FIGURES)
    assert not list(run.save(tmp_path / "plain", figures=False).glob("*.png"))


def test_import_coopmj_stays_light():
    code = (
        "import sys, coopmj; "
        "heavy = ('numpy', 'mujoco', 'coopmj.api', 'coopmj.scenario', 'coopmj.sim'); "
        "bad = [m for m in heavy if m in sys.modules]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
