"""Feasibility warnings: ``validate`` and ``run`` say, one line each on stderr and with the
exit status unchanged, when the reference needs more traction or torque than the robots
have."""

from __future__ import annotations

import mujoco
import pytest
import yaml

from coopmj.cli import main
from coopmj.plants import scene
from coopmj.scenario import load_scenario
from coopmj.scenario.feasibility import feasibility_warnings, robot_limits

from .conftest import SCENARIOS

PREFIX = "coopmj: warning: "

# The paper's 40 m circle at 2 rad/s (80 m/s, 160 m/s^2 centripetal) on the MJCF robots,
# with the MuJoCo defaults' 0.5 N m limit.
PAPER_ON_MUJOCO = {
    "name": "paper-on-mujoco",
    "plant": "mujoco",
    "duration": 10.0,
    "robots": {"count": 5, "torque_limit": 0.5},
    "trajectory": {"type": "circle", "radius": 40.0, "rate": 2.0},
}
# A figure-eight fast enough to need more torque than 0.5 N m (up to 3.9 m/s^2 along it and
# 5.3 rad/s^2 of w1') while staying within traction.
FAST_FIGURE8 = {
    "name": "fast-figure8",
    "plant": "mujoco",
    "duration": 10.0,
    "robots": {"count": 4, "torque_limit": 0.5},
    "trajectory": {"type": "figure8", "radius": 3.0, "rate": 1.0},
}


def test_the_papers_circle_on_mujoco_exceeds_traction():
    (warning,) = feasibility_warnings(load_scenario(PAPER_ON_MUJOCO))
    assert warning.startswith("traction:")
    assert "v_d = 80 m/s" in warning and "160 m/s^2" in warning
    assert "coefficient of 16.3" in warning  # 160 / 9.81 against the MJCF's 1


def test_a_uniform_circle_needs_no_torque_however_fast():
    """Model (6): tau = R/2 (m a_t +- I w1' / L) vanishes on a circle (a_t = w1' = 0)."""
    warnings = feasibility_warnings(load_scenario(PAPER_ON_MUJOCO, ["robots.torque_limit=0.01"]))
    assert not any(w.startswith("torque:") for w in warnings)


def test_accelerating_reference_beyond_the_torque_limit_warns():
    (warning,) = feasibility_warnings(load_scenario(FAST_FIGURE8))
    assert warning.startswith("torque:") and "0.697 N m" in warning
    # Just above what it needs: silent. Heavier robots need more.
    assert feasibility_warnings(load_scenario(FAST_FIGURE8, ["robots.torque_limit=0.7"])) == []
    heavier = ["robots.torque_limit=0.7", "robots.mass={nominal: 5.0, spread: 0.5}"]
    heavy = load_scenario(FAST_FIGURE8, heavier)
    assert [w[:7] for w in feasibility_warnings(heavy)] == ["torque:"]


def test_the_limits_are_the_mjcfs_effective_values():
    lim = robot_limits(load_scenario(FAST_FIGURE8))
    # 6 kg at most, plus the two wheels' spin inertia 2 x 1.875e-4 / R^2 = 0.15 kg.
    assert lim.mass_eff == pytest.approx(6.15)
    assert lim.inertia_eff == pytest.approx(0.12 + 2 * 1.875e-4 * 0.16**2 / 0.05**2)
    assert (lim.wheel_radius, lim.half_axle, lim.friction) == pytest.approx((0.05, 0.16, 1.0))
    assert lim.gravity == pytest.approx(9.81)


def test_friction_is_read_from_the_mjcf(monkeypatch):
    """Grippier wheels in the robot's MJCF (MuJoCo takes the larger of the pair) silence the
    traction warning: nothing is hard-coded."""
    original = scene.robot_spec

    def grippy() -> mujoco.MjSpec:
        spec = original()
        for name in scene.WHEELS:
            spec.geom(name).friction = [20.0, 0.005, 0.0001]
        return spec

    monkeypatch.setattr(scene, "robot_spec", grippy)
    assert robot_limits(load_scenario(PAPER_ON_MUJOCO)).friction == 20.0
    assert feasibility_warnings(load_scenario(PAPER_ON_MUJOCO)) == []


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.yaml")), ids=lambda p: p.stem)
def test_shipped_scenarios_do_not_warn(path):
    assert feasibility_warnings(load_scenario(path)) == []


def test_ideal_plant_has_no_limits_to_warn_about():
    data = dict(PAPER_ON_MUJOCO, plant="ideal", robots={"count": 5})
    assert feasibility_warnings(load_scenario(data)) == []


def _warning_lines(err: str) -> list[str]:
    return [line for line in err.splitlines() if line.startswith(PREFIX)]


def test_validate_warns_one_line_each_and_still_exits_0(tmp_path, capsys):
    f = tmp_path / "paper.yaml"
    f.write_text(yaml.safe_dump(PAPER_ON_MUJOCO))
    assert main(["validate", str(f)]) == 0
    out, err = capsys.readouterr()
    assert "ok (mujoco plant" in out
    (line,) = _warning_lines(err)
    assert line.startswith(PREFIX + "traction:")
    assert err.count("\n") == 1  # the warning is all of stderr, on one line

    f.write_text(yaml.safe_dump(dict(PAPER_ON_MUJOCO, trajectory={"type": "circle"})))
    assert main(["validate", str(f)]) == 0
    assert capsys.readouterr().err == ""  # the MuJoCo default circle is feasible


def test_run_warns_and_keeps_its_exit_status(tmp_path, capsys):
    f = tmp_path / "fig8.yaml"
    # The check samples the run's own duration: 1 s holds the first peak (t = 0.58 s).
    f.write_text(yaml.safe_dump(dict(FAST_FIGURE8, duration=1.0)))
    assert main(["run", str(f), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    (line,) = _warning_lines(capsys.readouterr().err)
    assert line.startswith(PREFIX + "torque:")
    # --set reaches the check too: within the limit, silent.
    args = ["run", str(f), "--out", str(tmp_path / "o2"), "--quiet"]
    assert main([*args, "--set", "robots.torque_limit=1.0"]) == 0
    assert _warning_lines(capsys.readouterr().err) == []
