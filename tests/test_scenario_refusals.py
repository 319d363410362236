"""Malformed scenarios are refused before anything runs: one line naming the key, exit 2."""

import copy
import subprocess
import sys

import pytest
import yaml

from coopmj.cli import main

from .conftest import SMALL


def _set(d, path, value):
    keys = path.split(".")
    for k in keys[:-1]:
        d = d.setdefault(k, {})
    if value is _DELETE:
        del d[keys[-1]]
    else:
        d[keys[-1]] = value


_DELETE = object()

CASES = [
    # (description, key to change, new value, the key path the message must name)
    ("unknown top-level key", "robts", {"count": 3}, "robts"),
    ("unknown nested key", "robots.mass.nominl", 4.0, "robots.mass.nominl"),
    ("text for a number", "duration", "long", "duration"),
    ("boolean for a number", "control_dt", True, "control_dt"),
    ("spread out of range", "robots.mass.spread", 1.5, "robots.mass.spread"),
    ("one robot", "robots.count", 1, "robots.count"),
    ("unknown plant", "plant", "gazebo", "plant"),
    ("unknown law", "controller.law", "magic", "controller.law"),
    ("K of wrong size", "controller.K", [1.0], "controller.K"),
    ("negative Gamma", "controller.Gamma", [5.0, -1.0], "controller.Gamma"),
    ("mu all zero", "controller.mu", 0.0, "controller.mu"),
    ("mu list of wrong length", "controller.mu", [1.0, 1.0], "controller.mu"),
    ("negative delay", "graph.delays", [0.1, -0.1, 0.0, 0.0], "graph.delays"),
    (
        "disconnected custom graph",
        "graph",
        {"topology": "custom", "edges": [[0, 1, 1.0], [2, 3, 1.0]]},
        "graph",
    ),
    (
        "self-loop",
        "graph",
        {"topology": "custom", "edges": [[0, 1, 1.0], [1, 2, 1.0], [2, 3, 1.0], [3, 3, 1.0]]},
        "graph",
    ),
    (
        "asymmetric weights",
        "graph",
        {"topology": "custom", "edges": [[0, 1, 1.0], [1, 0, 2.0], [1, 2, 1.0], [2, 3, 1.0]]},
        "graph",
    ),
    (
        "edge to a missing robot",
        "graph",
        {"topology": "custom", "edges": [[0, 1, 1.0], [1, 2, 1.0], [2, 9, 1.0]]},
        "graph.edges[2]",
    ),
    ("straight line reference", "trajectory", {"type": "line", "speed": 1.0}, "trajectory"),
    (
        "expect after the end",
        "expect",
        {"after": 5.0, "formation_error_below": 0.1},
        "expect.after",
    ),
    ("poses of wrong length", "robots.initial.poses", [[0, 0, 0]], "robots.initial.poses"),
    ("missing duration", "duration", _DELETE, "duration"),
    ("custom formation without offsets", "formation", {"shape": "custom"}, "formation.offsets"),
    ("mujoco control period not a multiple", "plant", "mujoco", "control_dt"),
    (
        "compiled integrator with another method",
        "integrator",
        {"method": "RK45", "backend": "compiled"},
        "integrator.backend",
    ),
    ("unknown integrator backend", "integrator", {"backend": "fortran"}, "integrator.backend"),
    ("noise on the ideal plant", "sensing", {"noise": {"position": 0.01}}, "sensing.noise"),
    (
        "creep adaptation on the ideal plant",
        "controller.creep_adaptation",
        {"gain": 1.0, "limit": 0.003},
        "controller.creep_adaptation",
    ),
    (
        "creep adaptation without a limit",
        "controller.creep_adaptation",
        {"gain": 1.0},
        "controller.creep_adaptation.limit",
    ),
    (
        "negative creep gain",
        "controller.creep_adaptation",
        {"gain": -1.0, "limit": 0.003},
        "controller.creep_adaptation.gain",
    ),
    ("unknown noise key", "sensing", {"noise": {"positon": 0.01}}, "sensing.noise.positon"),
    (
        "estimate bounds reversed",
        "controller.estimate_bounds",
        {"mass": [10.0, 0.5], "inertia": [0.005, 0.5]},
        "controller.estimate_bounds.mass",
    ),
    (
        "estimate bound not positive",
        "controller.estimate_bounds",
        {"mass": [0.5, 10.0], "inertia": [0.0, 0.5]},
        "controller.estimate_bounds.inertia",
    ),
    (
        "estimate bounds of three numbers",
        "controller.estimate_bounds",
        {"mass": [0.5, 5.0, 10.0], "inertia": [0.005, 0.5]},
        "controller.estimate_bounds.mass",
    ),
    (
        "initial estimate outside its bounds",
        "controller.estimate_bounds",
        {"mass": [2.0, 10.0], "inertia": [0.005, 0.5]},
        "controller.estimate_bounds.mass",
    ),
    (
        "estimate bounds without inertia",
        "controller.estimate_bounds",
        {"mass": [0.5, 10.0]},
        "controller.estimate_bounds.inertia",
    ),
    (
        "text for an estimate bound",
        "controller.estimate_bounds",
        {"mass": ["low", 10.0], "inertia": [0.005, 0.5]},
        "controller.estimate_bounds.mass[0]",
    ),
]


@pytest.mark.parametrize("what,key,value,named", CASES, ids=[c[0] for c in CASES])
def test_refused_with_key_named(tmp_path, capsys, what, key, value, named):
    data = copy.deepcopy(SMALL)
    _set(data, key, value)
    if what.startswith("mujoco"):
        data["physics_dt"] = 0.003
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert (
        f": {named}" in err and "allowed" in err or f": {named}" in err and "Assumption" in err
    ), err


def test_straight_line_says_why(tmp_path, capsys):
    data = copy.deepcopy(SMALL)
    data["trajectory"] = {"type": "line", "speed": 1.0}
    path = tmp_path / "line.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "Assumption 2" in err and "persistently exciting" in err


@pytest.mark.parametrize(
    "text", ["robots: [1, 2\n", "- just\n- a list\n"], ids=["bad-yaml", "not-a-mapping"]
)
def test_not_a_scenario(tmp_path, capsys, text):
    path = tmp_path / "x.yaml"
    path.write_text(text)
    assert main(["validate", str(path)]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_run_refuses_without_traceback_or_output(tmp_path):
    """The real command line: exit 2, one line on stderr, no run directory written."""
    data = copy.deepcopy(SMALL)
    data["robots"]["mass"]["spread"] = -0.2
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "coopmj.cli", "run", str(path), "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().count("\n") == 0 and "robots.mass.spread" in proc.stderr
    assert not out.exists()
