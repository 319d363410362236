"""Desired trajectories: analytic derivatives, the nonholonomic constraint, Assumption 2,
and the communication graphs' Assumption 1."""

import numpy as np
import pytest

from coopmj.control import (
    AssumptionError,
    Circle,
    Figure8,
    GraphError,
    Line,
    Trajectory,
    check_assumption2,
    make_graph,
)

TRAJECTORIES = [Circle(40.0, 2.0), Circle(4.0, -0.25, (1.0, 2.0)), Figure8(5.0, 0.3, (2.0, -1.0))]


@pytest.mark.parametrize("traj", TRAJECTORIES, ids=["paper", "clockwise-offset", "figure8"])
def test_jet_derivatives_match_finite_differences(traj):
    t = np.linspace(0.0, 25.0, 250001)
    dt = t[1] - t[0]
    j = traj.jet(t)

    def d(a):
        return np.gradient(a, dt)[5:-5]

    def close(a, b):
        np.testing.assert_allclose(a, b[5:-5], atol=1e-6 * (1 + np.abs(b).max()))

    close(d(j.pose[:, 2]), j.w1)
    close(d(j.w1), j.w1_dot)
    close(d(j.w1_dot), j.w1_ddot)
    close(d(j.qd[:, 1]), j.w2)
    close(d(j.w2), j.w2_dot)
    close(d(j.qd[:, 2]), j.w1 * j.qd[:, 1])  # eq. (8): q_d3' = w1 q_d2
    # Nonholonomic constraint: the reference moves along its heading.
    th = j.pose[5:-5, 2]
    np.testing.assert_allclose(
        d(j.pose[:, 0]) * np.sin(th) - d(j.pose[:, 1]) * np.cos(th), 0, atol=1e-6
    )
    check_assumption2(traj, 25.0)


def test_circle_closed_form_equals_generic_jet():
    t = np.linspace(0, 10, 11)
    for c in (Circle(40.0, 2.0), Circle(4.0, -0.25, (1.0, 2.0)), Circle(3.0, 0.5)):
        fast, generic = c.jet(t), Trajectory._jet(c, t)
        for name in ("pose", "speed", "qd", "w1", "w1_dot", "w1_ddot", "w2", "w2_dot"):
            np.testing.assert_allclose(getattr(fast, name), getattr(generic, name), atol=1e-9)
            for k, tk in enumerate(t):  # the scalar path used in the control loop
                np.testing.assert_allclose(
                    getattr(c.jet(float(tk)), name), getattr(generic, name)[k], atol=1e-9
                )


def test_paper_reference_in_chained_form():
    """(40 sin 2t, -40 cos 2t, 2t) gives q_d = (2t, 0, 40), w1 = 2, w2 = 0 (docs/math.md section 2)."""
    j = Circle(40.0, 2.0).jet(np.array([0.0, 0.7, 3.1]))
    np.testing.assert_allclose(j.qd, [[0, 0, 40], [1.4, 0, 40], [6.2, 0, 40]], atol=1e-12)
    np.testing.assert_allclose(j.w1, 2.0)
    np.testing.assert_allclose(j.w2, 0.0, atol=1e-12)


def test_straight_line_violates_assumption2():
    with pytest.raises(AssumptionError, match="persistently exciting"):
        check_assumption2(Line(1.0, 0.3), 20.0)


def test_figure8_heading_is_continuous():
    t = np.linspace(0, 100, 100001)
    theta = Figure8(4.0, 0.3).jet(t).pose[:, 2]
    assert np.abs(np.diff(theta)).max() < 0.01


@pytest.mark.parametrize(
    "topology,lam2",
    [
        ("ring", 2 * (1 - np.cos(2 * np.pi / 5))),
        ("complete", 5.0),
        ("star", 1.0),
        ("line", 2 * (1 - np.cos(np.pi / 5))),
    ],
)
def test_graph_lambda2(topology, lam2):
    g = make_graph(topology, 5)
    g.validate(np.ones(5))
    assert g.algebraic_connectivity() == pytest.approx(lam2)
    L = g.laplacian().toarray()
    np.testing.assert_allclose(L, L.T)
    np.testing.assert_allclose(L.sum(axis=1), 0, atol=1e-12)


def test_graph_refusals():
    with pytest.raises(GraphError, match="not connected"):
        make_graph("custom", 4, edges=[[0, 1, 1.0], [2, 3, 1.0]]).validate(np.ones(4))
    with pytest.raises(GraphError, match="self-loop"):
        make_graph("custom", 3, edges=[[0, 1, 1.0], [1, 2, 1.0], [2, 2, 1.0]]).validate(np.ones(3))
    with pytest.raises(GraphError, match="weight"):
        make_graph("custom", 3, edges=[[0, 1, 1.0], [1, 2, -1.0]]).validate(np.ones(3))
    with pytest.raises(GraphError, match="sum"):
        make_graph("ring", 3).validate(np.zeros(3))


def test_neighbour_sum_is_the_sparse_product():
    rng = np.random.default_rng(0)
    for topology in ("ring", "line", "star", "complete"):
        g = make_graph(topology, 9, weight=0.7)
        s = rng.normal(size=(9, 2)) + 1j * rng.normal(size=(9, 2))
        np.testing.assert_allclose(g.disagreement(s), g.laplacian() @ s)


def test_circle_chained_reference_closed_form():
    """The control loop's per-step reference read equals the generic jet's."""
    for c in (Circle(40.0, 2.0), Circle(4.0, -0.25, (1.0, 2.0)), Circle(-3.0, 0.5, (2.0, -1.0))):
        for t in (0.0, 1.3, 7.7):
            np.testing.assert_allclose(
                c.chained_reference(t), Trajectory.chained_reference(c, t), atol=1e-9
            )
        # ... and in blocks of instants, as the MuJoCo loop reads it, row by row the same.
        times = np.arange(300) * 0.01
        block = c.chained_reference(times)
        assert block.shape == (300, 8)
        np.testing.assert_allclose(block, Trajectory.chained_reference(c, times), atol=1e-9)
        np.testing.assert_allclose(
            block[137], c.chained_reference(float(times[137])), rtol=1e-14, atol=1e-14
        )
