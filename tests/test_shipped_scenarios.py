"""Every shipped scenario validates and passes its own ``expect``; MuJoCo ones stay physical."""

import json
from pathlib import Path

import pytest

from coopmj.scenario import build, load_scenario
from coopmj.sim.runner import simulate

from .pins import PINS, mismatches, pinned_view

SCENARIOS = sorted((Path(__file__).resolve().parents[1] / "scenarios").glob("*.yaml"))


def test_scenarios_are_shipped():
    names = {p.stem for p in SCENARIOS}
    assert {"paper_fig3", "paper_fig3_delays", "figure8", "mujoco_circle"} <= names
    assert names == set(json.loads(PINS.read_text())), "every shipped scenario is pinned"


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
    # Behaviour is pinned: a change that moves these must regenerate the pins (tests/pins.py).
    pinned = json.loads(PINS.read_text())[path.stem]
    assert not mismatches(pinned_view(m), pinned), mismatches(pinned_view(m), pinned)
