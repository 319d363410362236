"""Shared fixtures: small scenarios built in code, the shipped scenario folder."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"

SMALL = {
    "name": "small",
    "seed": 0,
    "plant": "ideal",
    "duration": 2.0,
    "control_dt": 0.01,
    "robots": {
        "count": 4,
        "mass": {"nominal": 4.0, "spread": 0.5},
        "inertia": {"nominal": 0.08, "spread": 0.5},
        "initial": {"position_spread": 0.3, "heading_spread": 0.1},
    },
    "formation": {"shape": "polygon", "radius": 1.0},
    "graph": {"topology": "ring"},
    "trajectory": {"type": "circle", "radius": 4.0, "rate": 0.5},
    "controller": {"K": [20.0, 2.0], "Gamma": [5.0, 0.5]},
}


@pytest.fixture
def small():
    """A fresh copy of a small, fast scenario mapping to modify per test."""
    return copy.deepcopy(SMALL)


@pytest.fixture
def mj(small):
    """The small scenario on the MuJoCo plant with the main job's gains and torque limit."""
    small.update(plant="mujoco", control_dt=0.01, physics_dt=0.002, duration=3.0)
    small["robots"]["torque_limit"] = 0.5
    small["controller"].update(mu=0.1, K=[10.0, 1.0])
    small["graph"]["weight"] = 0.1
    return small


def eventful_network(scenario: dict) -> dict:
    """``scenario`` (the MuJoCo one of :func:`mj`) with a network model that has a bit of
    everything: loss, jitter, random link failures, a maximum age and the three faults
    (stop_broadcasting, stop_moving, remove). Modified in place and returned."""
    scenario["graph"].update(
        topology="complete",
        weight=0.05,
        packet_loss=0.2,
        jitter=0.05,
        max_age=0.5,
        switching={"link_failure_rate": 0.5, "dwell": 0.3},
    )
    scenario["faults"] = [
        {"robot": 2, "at": 0.8, "kind": "stop_broadcasting"},
        {"robot": 1, "at": 1.2, "kind": "stop_moving"},
        {"robot": 3, "at": 1.7, "kind": "remove"},
    ]
    return scenario


@pytest.fixture(autouse=True)
def _mujoco_log_in_tmp(tmp_path, monkeypatch):
    """MuJoCo appends its warnings to MUJOCO_LOG.TXT in the working directory: keep that in
    the test's temporary folder, not in the checkout."""
    monkeypatch.chdir(tmp_path)
