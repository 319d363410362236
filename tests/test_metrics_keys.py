"""``metrics.json`` holds exactly the keys RunMetrics declares, in its order, so a key added
or renamed in one place and not the other fails here and not in a reader of the file."""

from __future__ import annotations

import pytest

from coopmj.control.network import NetworkMetrics
from coopmj.scenario import build, load_scenario
from coopmj.sim.metrics import ExpectCheck, ExpectResult, PerRobotMetrics, PlantMetrics, RunMetrics
from coopmj.sim.runner import simulate


def _declared(typed_dict) -> list[str]:
    return list(typed_dict.__annotations__)


@pytest.mark.parametrize("plant", ["ideal", "mujoco", "network"])
def test_metrics_keys_are_the_declared_ones_in_order(small, plant):
    if plant == "network":  # the MuJoCo plant with a network model adds its keys
        small["graph"]["packet_loss"] = 0.1
    small.update(plant="mujoco" if plant == "network" else plant, duration=0.3)
    small["expect"] = {"after": 0.1, "formation_error_below": 10.0, "heading_error_below": 10.0}
    m = simulate(build(load_scenario(small)), progress=False).metrics
    required = [k for k in _declared(RunMetrics) if k in RunMetrics.__required_keys__]
    assert list(m)[: len(required)] == required
    plant_keys = list(m)[len(required) :]
    assert plant_keys, "each plant adds its own keys"
    assert plant_keys == [k for k in _declared(PlantMetrics) if k in plant_keys]
    network = [k for k in plant_keys if k.startswith("network_") or k == "robots_active_final"]
    assert network == (list(NetworkMetrics.__annotations__) if plant == "network" else [])
    assert list(m["per_robot"]) == _declared(PerRobotMetrics)
    expect = m["expect"]
    assert expect is not None and list(expect) == _declared(ExpectResult)
    checks = expect["checks"]
    assert list(checks) == ["formation_error", "heading_error"]  # the bounds set, in order
    assert "formation_error" in checks and "heading_error" in checks  # for the type checker
    for check in (checks["formation_error"], checks["heading_error"]):
        assert list(check) == _declared(ExpectCheck)
