"""Defaults sized for the plant: a MuJoCo scenario that names only the robot count runs to
the end and converges; the ideal plant keeps the paper's defaults."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from coopmj.cli import main
from coopmj.scenario import build, load_scenario, to_mapping
from coopmj.scenario.schema import PLANT_DEFAULTS
from coopmj.sim.runner import simulate


def _minimal(plant: str, count: int = 4, duration: float = 10.0) -> dict:
    return {"name": "m", "plant": plant, "duration": duration, "robots": {"count": count}}


def _get(mapping: dict, key: str):
    for part in key.split("."):
        mapping = mapping[part]
    return mapping


def test_ideal_plant_keeps_the_papers_defaults():
    s = to_mapping(load_scenario(_minimal("ideal")))
    assert s["trajectory"]["radius"] == 40.0 and s["trajectory"]["rate"] == 2.0
    assert s["graph"]["weight"] == 1.0
    assert s["controller"]["mu"] == 1.0 and s["controller"]["K"] == [20.0, 2.0]
    assert s["robots"]["torque_limit"] is None


def test_mujoco_defaults_are_the_main_jobs_operating_point():
    s = to_mapping(load_scenario(_minimal("mujoco")))
    for key, value in PLANT_DEFAULTS["mujoco"].items():
        assert _get(s, key) == value, key
    assert s["trajectory"]["radius"] == 4.0 and s["trajectory"]["rate"] == 0.25
    assert s["robots"]["torque_limit"] == 0.5


def test_given_keys_win_over_plant_defaults_even_null():
    data = _minimal("mujoco")
    data["robots"]["torque_limit"] = None
    data["controller"] = {"K": [20.0, 2.0]}
    s = load_scenario(data, ["trajectory.radius=6.0"])
    assert s.robots.torque_limit is None
    assert s.controller.K == [20.0, 2.0] and s.controller.mu == 0.1  # mu still the plant's
    assert s.trajectory.radius == 6.0 and s.trajectory.rate == 0.25


def test_switching_the_plant_by_override_switches_the_defaults():
    s = load_scenario(_minimal("mujoco"), ["plant=ideal"])
    assert s.trajectory.radius == 40.0 and s.robots.torque_limit is None


def test_a_missing_required_section_is_still_reported_as_missing():
    from coopmj.scenario import ScenarioError

    with pytest.raises(ScenarioError) as err:
        load_scenario({"name": "m", "plant": "mujoco", "duration": 1.0})
    assert err.value.path == "robots"


def test_run_writes_the_resolved_plant_defaults(tmp_path, capsys):
    f = tmp_path / "m.yaml"
    f.write_text(yaml.safe_dump(_minimal("mujoco", duration=0.2)))
    assert main(["run", str(f), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    written = yaml.safe_load((tmp_path / "out" / "scenario.yaml").read_text())
    for key, value in PLANT_DEFAULTS["mujoco"].items():
        assert _get(written, key) == value, key
    # The resolved file loads back to the same scenario.
    assert to_mapping(load_scenario(written)) == written


@pytest.mark.parametrize("count", [2, 4, 8])
def test_minimal_mujoco_scenario_runs_and_converges(count):
    """Only ``robots.count`` given: with the paper's defaults this went unstable at 0.05 s
    (peak torque 6e16 N m). Measured (seed 0, 20 s): formation error 0.055 -> 0.011 m (2
    robots), 0.19 -> 0.063 m (4), 0.26 -> 0.061 m (8); centroid error about 0.06 m (the
    MuJoCo-only bias of issue 9), peak torque under 0.07 N m."""
    result = simulate(build(load_scenario(_minimal("mujoco", count, 20.0))), progress=False)
    assert result.diverged is None
    m, ts = result.metrics, result.timeseries
    assert m["sim_time_s"] == pytest.approx(20.0)
    fe = ts.formation_error
    assert fe[-1] < 0.5 * fe[0]
    assert fe[-1] < 0.1 and m["centroid_error_tail_max"] < 0.1
    # Decreasing: every 5 s window ends below where the previous one ended.
    marks = fe[np.searchsorted(ts.time, [0.0, 5.0, 10.0, 15.0, 19.99])]
    assert np.all(np.diff(marks) < 0), marks
    assert m["torque_peak"] <= 0.5 + 1e-12
