"""The kernels (numba) compute what the numpy oracle (tests/oracle.py) does, to rounding."""

import dataclasses
import inspect
import itertools

import mujoco
import numpy as np
import pytest

from coopmj.control import (
    Circle,
    ControllerCfg,
    CooperativeController,
    EstimateBoundsCfg,
    Figure8,
    make_graph,
)
from coopmj.control.config import CommandLimitsCfg, CreepAdaptationCfg
from coopmj.kernels.mujoco_loop import read_robots
from coopmj.plants.scene import compose_scene, read_states, robot_spec

from .oracle import OracleController, controller_class, floor_contacts, wheel_slip

FIELDS = (
    "tau",
    "a_hat_dot",
    "force",
    "z",
    "z_dot",
    "delta",
    "eta",
    "eta_dot",
    "nu_d",
    "nu_d_dot",
    "e_nu",
)
OPTIONS = list(
    itertools.product(
        ["paper", "corrected"], ["body", "chained"], ["adaptive", "kinematic"], [True, False]
    )
)


@pytest.mark.parametrize("limited", [False, True], ids=["", "limited"])
@pytest.mark.parametrize("law,frame,dynamics,adapt", OPTIONS)
@pytest.mark.parametrize(
    "traj", [Circle(40.0, 2.0), Figure8(4.0, 0.3, (1.0, 2.0))], ids=["circle", "figure8"]
)
def test_compiled_controller_matches_numpy(traj, law, frame, dynamics, adapt, limited):
    m = 7
    rng = np.random.default_rng(3)
    graph = make_graph(
        "custom",
        m,
        edges=[
            [0, 1, 0.5],
            [1, 2, 1.0],
            [2, 3, 2.0],
            [3, 4, 1.0],
            [4, 5, 0.3],
            [5, 6, 1.0],
            [6, 0, 1.0],
            [1, 4, 0.7],
        ],
    )
    params = ControllerCfg(
        law=law,
        k=0.7,
        mu=rng.uniform(0, 1, m).tolist(),
        K=[20.0, 2.0],
        Gamma=[5.0, 0.5],
        gain_frame=frame,
        dynamics=dynamics,
        adapt=adapt,
    )
    offsets = rng.normal(size=(m, 2))
    delays = rng.uniform(0, 0.2, m)
    pose = np.column_stack([rng.normal(size=(m, 2)) * 10, rng.normal(size=m)])
    nu = rng.normal(size=(m, 2))
    a_hat = rng.normal(size=(m, 2))
    limits = None
    if limited:  # bounds at the median |nu_d|: the limit acts on some robots, not on others
        plain = OracleController(params, graph, offsets, 0.05, 0.16, traj)
        v, w = np.median(np.abs(plain.evaluate(0.3, pose, nu, a_hat).nu_d), axis=0)
        params.command_limits = limits = CommandLimitsCfg(speed=v, rate=w)
    ref = OracleController(params, graph, offsets, 0.05, 0.16, traj, delays=delays)
    fast = CooperativeController(params, graph, offsets, 0.05, 0.16, traj, delays=delays)
    assert fast.law is not None and ref.law is None
    for k in range(30):  # fill both histories the same way, then compare with delays in play
        t = 0.01 * k
        for c in (ref, fast):
            c.commit(t, c.evaluate(t, pose + 0.01 * k, nu, a_hat))
    a, b = ref.evaluate(0.3, pose, nu, a_hat), fast.evaluate(0.3, pose, nu, a_hat)
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        np.testing.assert_allclose(
            y, x, rtol=1e-10, atol=1e-10 * (1 + np.abs(x).max()), err_msg=name
        )
    np.testing.assert_allclose(b.broadcast, a.broadcast, rtol=1e-12)
    if limits is not None:
        for col, bound in enumerate((limits.speed, limits.rate)):
            inside = np.abs(a.nu_d[:, col]) <= 0.8 * bound
            assert inside.any() and not inside.all() and np.all(np.abs(a.nu_d[:, col]) <= bound)


@pytest.mark.parametrize(
    "bounds,at_limit",
    [(True, True), (False, False), (True, False), (False, "directional"), (True, "directional")],
)
@pytest.mark.parametrize("delayed", [False, True], ids=["current", "delayed"])
def test_compiled_projection_and_freeze_match_numpy(bounds, at_limit, delayed):
    """Projection of (19) onto a box and (19) stopped at the torque limit (wholly or
    directionally): the compiled twin zeroes the same components as the numpy reference,
    and both do zero some."""
    m = 8
    rng = np.random.default_rng(5)
    box = EstimateBoundsCfg(mass=[0.5, 10.0], inertia=[0.005, 0.5])
    params = ControllerCfg(
        mu=0.5,
        estimate_bounds=box if bounds else None,
        adapt_when_saturated=at_limit,
    )
    graph = make_graph("ring", m)
    offsets = rng.normal(size=(m, 2))
    delays = rng.uniform(0, 0.2, m) if delayed else None
    pose = np.column_stack([rng.normal(size=(m, 2)), rng.normal(size=m)])
    nu = rng.normal(size=(m, 2))
    # Estimates inside, at and beyond each bound, so both rate signs meet each case.
    a_hat = np.column_stack(
        [rng.choice([0.4, 0.5, 3.0, 10.0, 11.0], m), rng.choice([0.001, 0.005, 0.1, 0.5, 0.7], m)]
    )
    traj = Circle(4.0, 0.25)

    def make(compiled, limit, cfg=params):
        return controller_class(compiled)(
            cfg, graph, offsets, 0.05, 0.16, traj, delays, torque_limit=limit
        )

    def evaluate(c):  # fill the history, then compare with delays in play
        for k in range(30):
            c.commit(0.01 * k, c.evaluate(0.01 * k, pose + 0.01 * k, nu, a_hat))
        return c.evaluate(0.3, pose, nu, a_hat)

    paper = ControllerCfg(mu=0.5)  # the paper's law: no projection, adapting at the limit
    plain = evaluate(make(False, None, paper))
    limit = float(np.median(np.abs(plain.tau).max(axis=1)))  # about half the robots at it
    a, b = evaluate(make(False, limit)), evaluate(make(True, limit))
    np.testing.assert_array_equal(b.a_hat_dot == 0, a.a_hat_dot == 0)
    np.testing.assert_allclose(b.a_hat_dot, a.a_hat_dot, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(b.tau, a.tau, rtol=1e-10, atol=1e-12)
    zeroed = (a.a_hat_dot == 0) & (plain.a_hat_dot != 0)
    assert zeroed.any() and not zeroed.all()


def test_compiled_state_read_matches_scene_functions():
    rng = np.random.default_rng(0)
    m = 4
    poses = np.column_stack([rng.uniform(-3, 3, (m, 2)), rng.uniform(-3, 3, m)])
    model, index = compose_scene(robot_spec(), np.full(m, 4.0), np.full(m, 0.08), poses)
    data = mujoco.MjData(model)
    data.qvel[:] = rng.normal(size=model.nv)
    mujoco.mj_forward(model, data)
    pose_ref, nu_ref = read_states(model, data, index)
    pose, nu, slip = np.empty((m, 3)), np.empty((m, 2)), np.empty((m, 2))
    # The previous read: a heading 0.1 rad behind, on another branch.
    raw = pose_ref[:, 2] - 0.1
    pose[:, 2] = raw + 4 * np.pi
    robot_adr = np.column_stack(
        [index.qpos_adr, index.qvel_adr, index.wheel_qvel_adr, index.actuator_id]
    )
    read_robots(
        data.qpos,
        data.qvel,
        robot_adr,
        np.ascontiguousarray(index.wheel_y, float),
        index.geometry.wheel_radius,
        raw,
        pose,
        nu,
        slip,
    )
    np.testing.assert_allclose(pose[:, :2], pose_ref[:, :2])
    np.testing.assert_allclose(pose[:, 2], pose_ref[:, 2] + 4 * np.pi, atol=1e-12)
    np.testing.assert_allclose(nu, nu_ref, atol=1e-12)
    np.testing.assert_allclose(slip, wheel_slip(model, data, index), atol=1e-12)


def test_compiled_floor_contacts_match_scene_function():
    from coopmj.kernels.mujoco_loop import floor_contacts_into

    m = 3
    poses = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 1.0], [4.0, 0.0, -1.0]])
    model, index = compose_scene(robot_spec(), np.full(m, 4.0), np.full(m, 0.08), poses)
    data = mujoco.MjData(model)
    # Robot 1 sunk into the floor (chassis contact), robot 2 lying on its side (hub contact).
    q = index.qpos_adr
    data.qpos[q[1] + 2] = 0.0
    data.qpos[q[2] + 2] = 0.05
    data.qpos[q[2] + 3 : q[2] + 7] = [np.cos(np.pi / 4), np.sin(np.pi / 4), 0, 0]
    mujoco.mj_forward(model, data)
    want = floor_contacts(model, data, index)
    got = np.zeros(m)
    geom_info = np.column_stack(
        [index.geom_role, index.geom_robot, model.body_jntadr[model.geom_bodyid]]
    )
    floor_contacts_into(
        data.ncon,
        data.contact.geom,
        data.contact.pos,
        index.floor_geom,
        geom_info,
        data.xaxis,
        data.xanchor,
        index.geometry.wheel_radius,
        index.geometry.tread_half_width,
        got,
    )
    assert want.tolist() == [False, True, True]
    np.testing.assert_array_equal(got > 0, want)


def test_layouts_are_contiguous_and_named_once():
    """The kernels index packed buffers by the layout constants; the named views are them."""
    from coopmj.control.controller import ControlOutput
    from coopmj.kernels import layout
    from coopmj.kernels import mujoco_loop as loop
    from coopmj.plants import scene

    for columns, width in ((layout.COLUMNS, layout.WIDTH), (loop.STATE_COLUMNS, loop.STATE_WIDTH)):
        spans = list(columns.values())
        assert spans == sorted(spans) and spans[0][0] == 0 and spans[-1][1] == width
        assert all(a[1] == b[0] for a, b in itertools.pairwise(spans))  # contiguous
    assert tuple(layout.COLUMNS) == FIELDS
    # Each named view of ControlOutput is its columns, e.g. z = values[:, Z:Z + 3].
    values = np.arange(2 * layout.WIDTH, dtype=float).reshape(2, layout.WIDTH)
    output = ControlOutput(values, np.zeros((2, 2), complex))
    for name, (a, b) in layout.COLUMNS.items():
        np.testing.assert_array_equal(getattr(output, name).reshape(2, -1), values[:, a:b])
    assert (loop.ROLE_CHASSIS, loop.ROLE_WHEEL) == (scene.ROLE_CHASSIS, scene.ROLE_WHEEL)


def test_loop_kernels_take_named_records():
    """The plant binds the loop kernels' records after their per-call arguments: the
    signatures it relies on (loop_layout.PER_CALL, PER_BLOCK)."""
    from coopmj.kernels import mujoco_loop as loop

    def params(kernel):
        return tuple(inspect.signature(kernel.py_func).parameters)

    records = ("loop", "law", "history", "net")
    assert params(loop.control_period) == (*loop.PER_CALL, *records)
    assert params(loop.run_periods) == (*loop.PER_BLOCK, "mj", *records)


@pytest.mark.parametrize("law", ["paper", "corrected"])
@pytest.mark.parametrize("delayed", [False, True], ids=["current", "delayed"])
@pytest.mark.parametrize(
    "traj", [Circle(4.0, 0.25), Figure8(4.0, 0.3, (1.0, 2.0))], ids=["circle", "figure8"]
)
def test_compiled_creep_estimate_matches_numpy(traj, delayed, law):
    """Creep adaptation (docs/creep.md) in the compiled twin: the same outputs and exact
    time derivatives (z', eta', nu_d', which carry theta_hat' and theta_hat''), the same
    broadcasts and the same rate of theta_hat, its projection included (estimates inside,
    at and beyond both limits), and the same Euler integration between commits."""
    m, limit = 8, 0.05
    rng = np.random.default_rng(11)
    params = ControllerCfg(
        law=law,
        k=0.7,
        mu=0.5,
        creep_adaptation=CreepAdaptationCfg(gain=3.0, limit=limit),
        estimate_bounds=EstimateBoundsCfg(mass=[0.5, 10.0], inertia=[0.005, 0.5]),
    )
    graph = make_graph("ring", m)
    offsets = rng.normal(size=(m, 2))
    delays = rng.uniform(0, 0.2, m) if delayed else None
    pose = np.column_stack([rng.normal(size=(m, 2)), rng.normal(size=m)])
    nu = rng.normal(size=(m, 2))
    a_hat = np.abs(rng.normal(size=(m, 2))) + 0.1
    # theta_hat inside, at and beyond each limit; both rate signs meet each case below.
    theta = np.array([-0.06, -0.05, -0.02, 0.0, 0.01, 0.03, 0.05, 0.06])

    def evaluate(compiled):
        c = controller_class(compiled)(params, graph, offsets, 0.05, 0.16, traj, delays)
        assert (c.law is not None) == compiled
        for k in range(30):  # fill the history (and move theta_hat through its commits)
            c.commit(0.01 * k, c.evaluate(0.01 * k, pose + 0.01 * k, nu, a_hat))
        c._creep_state = (theta, np.zeros(m), 0.3)  # then the chosen estimates at t = 0.3
        out = c.evaluate(0.3, pose, nu, a_hat)
        rate = c._creep_pending[1]
        c.commit(0.3, out)
        return c, out, rate

    (ref, a, rate_a), (fast, b, rate_b) = evaluate(False), evaluate(True)
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        np.testing.assert_allclose(
            y, x, rtol=1e-10, atol=1e-10 * (1 + np.abs(x).max()), err_msg=name
        )
    np.testing.assert_allclose(b.broadcast, a.broadcast, rtol=1e-12)
    np.testing.assert_array_equal(rate_b == 0, rate_a == 0)
    np.testing.assert_allclose(rate_b, rate_a, rtol=1e-10, atol=1e-14)
    stopped = (rate_a == 0) & (np.abs(theta) >= limit)
    assert stopped.any() and (rate_a[np.abs(theta) >= limit] != 0).any()
    assert (rate_a[np.abs(theta) < limit] != 0).all()
    # theta_hat' enters eta2: the law differs from the one without the estimate
    plain = CooperativeController(
        dataclasses.replace(params, creep_adaptation=None), graph, offsets, 0.05, 0.16, traj
    )
    assert np.abs(plain.evaluate(0.3, pose, nu, a_hat).eta_dot - a.eta_dot).max() > 1e-6
    # explicit Euler from the commit, clipped to the limit
    for t in (0.35, 3.0):
        np.testing.assert_allclose(
            fast.creep_estimate(t), ref.creep_estimate(t), rtol=1e-10, atol=1e-16
        )
    np.testing.assert_array_equal(np.abs(ref.creep_estimate(3.0)) <= limit, True)
