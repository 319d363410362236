"""Package-level promises: the control layer's imports, and the issue's scenario vocabulary."""

import subprocess
import sys
from pathlib import Path

import yaml

from coopmj.scenario import load_scenario

ISSUE_EXAMPLE = """
name: paper-fig3
seed: 0
plant: ideal                 # ideal | mujoco
duration: 20.0               # s
control_dt: 0.001            # s (mujoco: a multiple of the physics step)
robots:
  count: 5
  mass: {nominal: 4.0, spread: 0.5}
  inertia: {nominal: 0.08, spread: 0.5}
  initial: {position_spread: 0.1, heading_spread: 0.0, velocity: reference}
formation: {shape: polygon, radius: 5.0}
graph: {topology: ring, weight: 1.0, delays: 0.0}
trajectory: {type: circle, radius: 40.0, rate: 2.0, center: [0.0, 0.0]}
controller:
  law: corrected
  k: 1.0
  mu: 1.0
  K: [20.0, 2.0]
  Gamma: [5.0, 0.5]
  initial_estimates: {mass: 1.0, inertia: 0.01}
  adapt: true
expect: {after: 15.0, formation_error_below: 0.001, centroid_error_below: 0.001}
"""


def test_control_layer_imports_neither_mujoco_nor_viser():
    code = (
        "import sys, coopmj.control, coopmj.control.controller; "
        "bad = [m for m in ('mujoco', 'viser') if m in sys.modules]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_the_command_line_parses_without_the_simulation_stack():
    # `coopmj --help` and every refusal of a bad option come before any heavy import.
    code = (
        "import sys, coopmj.cli; coopmj.cli._parser(); "
        "heavy = ('numpy', 'mujoco', 'viser', 'matplotlib', 'coopmj.scenario', 'coopmj.sim', "
        "'coopmj.viz', 'coopmj.sweep'); "
        "bad = [m for m in heavy if m in sys.modules]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    root = Path(__file__).resolve().parents[1]  # this checkout first on the path, as in CI
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=root)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_the_documented_vocabulary_loads():
    s = load_scenario(yaml.safe_load(ISSUE_EXAMPLE))
    assert s.robots.count == 5 and s.controller.law == "corrected" and s.expect.after == 15.0


def test_offsets_are_recentred():
    from coopmj.scenario import build

    data = yaml.safe_load(ISSUE_EXAMPLE)
    data["formation"] = {"shape": "custom", "offsets": [[0, 0], [1, 0], [2, 0], [3, 1], [9, 9]]}
    setup = build(load_scenario(data))
    assert abs(setup.offsets.sum(axis=0)).max() < 1e-12


def test_overrides_set_nested_keys_and_refuse_bad_ones():
    import pytest

    from coopmj.scenario.loader import ScenarioError, apply_overrides

    base = {"controller": {"K": [1.0, 2.0]}, "expect": None, "duration": 5.0}
    out = apply_overrides(
        base, ["controller.adapt=false", "expect.after=1.5", "graph.delays=[0.1, 0.2]"]
    )
    assert out["controller"] == {"K": [1.0, 2.0], "adapt": False}
    assert out["expect"] == {"after": 1.5} and out["graph"] == {"delays": [0.1, 0.2]}
    assert base["expect"] is None  # the input is not modified
    with pytest.raises(ScenarioError, match="duration is not a mapping"):
        apply_overrides(base, ["duration.x=1"])
    with pytest.raises(ScenarioError, match="key.path=value"):
        apply_overrides(base, ["controller.adapt"])
