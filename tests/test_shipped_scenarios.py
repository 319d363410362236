"""Every shipped scenario validates and passes its own ``expect``; MuJoCo ones stay physical."""

import json
from pathlib import Path

import pytest

from coopmj.scenario import build, load_scenario
from coopmj.sim.runner import simulate

from .pins import PINS, mismatches, pinned_view

SCENARIOS = sorted((Path(__file__).resolve().parents[1] / "scenarios").glob("*.yaml"))

CONVERGED = {"mujoco_figure8_estimates"}
"""Scenarios whose estimates identify the effective mass and inertia: each within 10 % of
them, every robot, over the whole last 10 % of the run."""


def test_scenarios_are_shipped():
    names = {p.stem for p in SCENARIOS}
    assert {"paper_fig3", "paper_fig3_delays", "figure8", "mujoco_circle"} <= names
    assert names == set(json.loads(PINS.read_text())), "every shipped scenario is pinned"
    assert CONVERGED <= names


@pytest.mark.slow
@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_shipped_scenario_passes_its_expect(path):
    setup = build(load_scenario(path))
    result = simulate(setup, progress=False)
    m = result.metrics
    assert result.diverged is None, result.diverged
    if setup.scenario.expect is not None:
        assert m["expect_passed"], m["expect"]
    if setup.scenario.plant == "mujoco":
        assert not m["chassis_floor_contact"], "a chassis or wheel hub touched the floor"
        assert m["torque_peak"] <= setup.scenario.robots.torque_limit + 1e-12
    if path.stem in CONVERGED:
        # componentwise relative, so below 0.1 means mass and inertia both within 10 %
        assert max(m["per_robot"]["estimate_error_tail_max"]) < 0.1, m["per_robot"]
        assert min(m["per_robot"]["excitation_tail_min"]) > 0.1, m["per_robot"]
    # Behaviour is pinned: a change that moves these must regenerate the pins (tests/pins.py).
    pinned = json.loads(PINS.read_text())[path.stem]
    assert not mismatches(pinned_view(m), pinned), mismatches(pinned_view(m), pinned)
