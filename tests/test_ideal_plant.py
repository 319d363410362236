"""The ideal plant's integrator is accurate through the stiff first instants of the paper's
example: halving its tolerances changes the final errors by under 1 %. With the delays of
(20)-(21) it stays as accurate, and costs little more than without them."""

import copy

import numpy as np
import pytest
import yaml

from coopmj.scenario import build, load_scenario
from coopmj.sim.loop import build_controller, make_plant
from coopmj.sim.runner import simulate

from .test_shipped_scenarios import SCENARIOS


def _paper(duration, stem="paper_fig3", **integrator):
    return _run(duration, stem, **integrator)[0].metrics


def _run(duration, stem, **integrator):
    """The shipped ``stem`` for ``duration`` s: its result and its plant's final state."""
    data = yaml.safe_load(next(p for p in SCENARIOS if p.stem == stem).read_text())
    data = copy.deepcopy(data)
    data["duration"] = duration
    data.pop("expect", None)
    data["integrator"].update(integrator)
    setup = build(load_scenario(data))
    plant = make_plant(setup, build_controller(setup))
    return simulate(setup, plant=plant, progress=False), plant._y


def test_halving_tolerance_changes_final_errors_under_one_percent():
    base = _paper(6.0)
    tight = _paper(6.0, rtol=0.5e-9, atol=0.5e-11)
    for key in ("formation_error_final", "centroid_error_final", "heading_error_final"):
        assert abs(tight[key] - base[key]) < 0.01 * base[key], (key, base[key], tight[key])


def test_delayed_run_is_as_accurate_as_its_tolerance():
    """paper_fig3_delays at its tolerances (rtol 1e-9) ends within 1e-6 of the state's range
    of the same run at rtol 1e-12: the delayed broadcasts are read from each solver step's
    degree-7 interpolant, as accurate as the step. (Cubics between the steps' ends left
    2e-5 of it: their error entered the law delta_i later.)"""
    _, y = _run(6.0, "paper_fig3_delays")
    _, reference = _run(6.0, "paper_fig3_delays", rtol=1e-12, atol=1e-14)
    assert np.abs(y - reference).max() < 1e-6 * np.abs(reference).max()


def test_delays_cost_at_most_one_and_a_half_times_the_evaluations():
    """The delayed scenario needs at most 1.5x the right-hand side evaluations of the same
    scenario without delays (the cost the benchmark times; measured 1.48x, and 2.4x when
    the history interpolated cubics between steps, whose kinks the solver resolved by
    rejecting steps for the first second)."""
    plain = _paper(20.0)["rhs_evaluations"]
    delayed = _paper(20.0, "paper_fig3_delays")["rhs_evaluations"]
    assert delayed <= 1.5 * plain, (delayed, plain)


def _with_history_of(data, step_nodes):
    from coopmj.control.controller import CooperativeController

    data["graph"]["delays"] = 0.05
    setup = build(load_scenario(data))
    controller = build_controller(setup)
    controller.history = type(controller.history)(
        controller.history.delays, controller.history.derivative_scale, step_nodes=step_nodes
    )
    assert isinstance(controller, CooperativeController)
    return setup, controller


def test_ideal_plant_refuses_a_history_of_one_sample_per_step(small):
    setup, controller = _with_history_of(small, 1)
    with pytest.raises(ValueError, match="delay_step_nodes=3"):
        make_plant(setup, controller)


def test_mujoco_plant_refuses_a_history_of_steps(mj):
    setup, controller = _with_history_of(mj, 3)
    with pytest.raises(ValueError, match="delay_step_nodes=1"):
        make_plant(setup, controller)
