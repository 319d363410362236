"""``settling_time_s`` in ``metrics.json``: when the formation error, eq. (22), last enters
``expect.formation_error_below`` and stays below it to the end."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import yaml

from coopmj.scenario import build, load_scenario
from coopmj.sim.convergence import settling_time
from coopmj.sim.metrics import formation_settling_time
from coopmj.sim.runner import simulate


def test_settling_time_on_a_hand_made_series():
    t = np.linspace(0.0, 5.0, 11)  # 0, 0.5, ..., 5
    e = np.array([2.0, 1.5, 0.8, 0.4, 1.2, 0.9, 0.6, 0.3, 0.2, 0.1, 0.05])
    assert settling_time(t, e, 1.0) == 2.5  # left the bound at 2.0 s, back for good at 2.5 s
    assert settling_time(t, e, 0.7) == 3.0  # 0.9 at 2.5 s is the last sample above
    assert settling_time(t, e, 0.25) == 4.0
    assert settling_time(t, e, 10.0) == 0.0  # always below: the first sample
    assert settling_time(t, e, 0.9) == 3.0  # strictly below: 0.9 itself is not settled
    assert math.isnan(settling_time(t, e, 0.01))  # never below
    e_last_out = e.copy()
    e_last_out[-1] = 3.0
    assert math.isnan(settling_time(t, e_last_out, 1.0))  # left the bound at the end
    e_nan = e.copy()
    e_nan[8] = np.nan
    assert settling_time(t, e_nan, 0.25) == 4.5  # a NaN sample is not below
    assert math.isnan(settling_time(t, e, 1.0, complete=False))
    assert math.isnan(settling_time(t, e, None))


def _brute_force(t: np.ndarray, e: np.ndarray, bound: float) -> float | None:
    for k in range(len(t)):
        if all(x < bound for x in e[k:]):
            return float(t[k])
    return None


def test_settling_time_of_a_short_real_run(small):
    small["expect"] = {"after": 0.5, "formation_error_below": 10.0}
    setup = build(load_scenario(small))
    result = simulate(setup, progress=False)
    m, ts = result.metrics, result.timeseries
    assert m["settling_time_s"] == 0.0  # a 10 m bound holds from the start
    e = ts.formation_error
    assert e[0] > e[-1]  # the formation converges: a bound between them is crossed
    settled = []
    for bound in (float(np.sqrt(e[0] * e[-1])), float(np.median(e)), 0.5 * float(e[-1])):
        expect = dataclasses.replace(setup.scenario.expect, formation_error_below=bound)
        moved = dataclasses.replace(
            setup, scenario=dataclasses.replace(setup.scenario, expect=expect)
        )
        settle = formation_settling_time(moved, ts, None)
        assert settle == _brute_force(ts.time, e, bound)
        if settle is not None:
            assert 0.0 < settle <= ts.time[-1] and np.all(e[ts.time >= settle] < bound)
            settled.append(settle)
    assert len(settled) == 2  # the two bounds above the final error, not the one below
    assert formation_settling_time(moved, ts, "diverged") is None  # an unfinished run


def test_settling_time_is_null_without_a_formation_bound(small):
    small["duration"] = 0.5
    assert simulate(build(load_scenario(small)), progress=False).metrics["settling_time_s"] is None
    small["expect"] = {"after": 0.2, "centroid_error_below": 10.0}
    m = simulate(build(load_scenario(small)), progress=False).metrics
    assert m["expect_passed"] is True and m["settling_time_s"] is None


def test_run_prints_the_settling_time(small, tmp_path, capsys):
    from coopmj.cli import main

    small["expect"] = {"after": 0.5, "formation_error_below": 10.0}
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(small))
    assert main(["run", str(path), "--out", str(tmp_path / "run"), "--no-figures"]) == 0
    lines = [x for x in capsys.readouterr().out.splitlines() if "settling time" in x]
    assert len(lines) == 1 and lines[0].split()[-1] == "0", lines
