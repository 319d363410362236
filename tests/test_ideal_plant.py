"""The ideal plant's integrator is accurate through the stiff first instants of the paper's
example: halving its tolerances changes the final errors by under 1 %."""

import copy

import yaml

from coopmj.scenario import build, load_scenario
from coopmj.sim.runner import simulate

from .test_shipped_scenarios import SCENARIOS


def _paper(duration, **integrator):
    data = yaml.safe_load(next(p for p in SCENARIOS if p.stem == "paper_fig3").read_text())
    data = copy.deepcopy(data)
    data["duration"] = duration
    data.pop("expect", None)
    data["integrator"].update(integrator)
    return simulate(build(load_scenario(data)), progress=False).metrics


def test_halving_tolerance_changes_final_errors_under_one_percent():
    base = _paper(6.0)
    tight = _paper(6.0, rtol=0.5e-9, atol=0.5e-11)
    for key in ("formation_error_final", "centroid_error_final", "heading_error_final"):
        assert abs(tight[key] - base[key]) < 0.01 * base[key], (key, base[key], tight[key])
