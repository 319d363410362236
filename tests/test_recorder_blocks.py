"""The recorder's derived per-robot series (V's terms, the estimate error, the excitation
integral) for many robots, computed 64 robots at a time to keep a large run's memory
down: the same numbers as one pass over all robots, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from coopmj.cli.load import load_setup
from coopmj.control.controller import ControlOutput
from coopmj.kernels.layout import WIDTH
from coopmj.plants.base import Samples
from coopmj.sim import recorder as recorder_module
from coopmj.sim.recorder import Recorder

from .conftest import SCENARIOS

DERIVED = ("lyapunov", "lyapunov_kinematic", "estimate_error", "excitation")


def _series(m: int, n: int, faults: bool):
    rng = np.random.default_rng(m)
    setup = load_setup(SCENARIOS / "mujoco_circle.yaml")
    extras = {"robot_active": (m,)} if faults else None
    rec = Recorder(n, m, rng.normal(size=(m, 2)), setup.trajectory, np.array([5.0, 0.5]), extras)
    active = (rng.random((n, m)) > 0.2).astype(float)
    rec.add_samples(
        Samples(
            t=np.linspace(0.0, 4.0, n),
            pose=rng.normal(size=(n, m, 3)),
            nu=rng.normal(size=(n, m, 2)),
            a_hat=rng.uniform(0.5, 5.0, size=(n, m, 2)),
            control=ControlOutput(rng.normal(size=(n, m, WIDTH)), np.zeros((n, m, 2), complex)),
            tau=rng.normal(size=(n, m, 2)),
            params_true=rng.uniform(0.5, 5.0, size=(m, 2)),
            extras={"robot_active": active} if faults else {},
        )
    )
    return rec.timeseries()


@pytest.mark.parametrize("faults", [False, True])
@pytest.mark.parametrize("m", [65, 130])
def test_blocks_of_robots_give_the_one_pass_series(monkeypatch, m, faults):
    blocked = _series(m, 300, faults)
    monkeypatch.setattr(recorder_module, "ROBOT_BLOCK", 10**9)  # one pass over all robots
    whole = _series(m, 300, faults)
    for name in DERIVED:
        a, b = getattr(blocked, name), getattr(whole, name)
        assert a.shape == b.shape and np.isfinite(a).all(), name
        np.testing.assert_array_equal(a, b, err_msg=name)
