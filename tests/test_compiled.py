"""The compiled twins (numba) compute exactly what the numpy reference implementation does."""

import itertools

import mujoco
import numpy as np
import pytest

from coopmj.control import Circle, ControllerParams, CooperativeController, Figure8, make_graph
from coopmj.plants._compiled import read_robots
from coopmj.plants.scene import compose_scene, read_states, wheel_slip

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


@pytest.mark.parametrize("law,frame,dynamics,adapt", OPTIONS)
@pytest.mark.parametrize(
    "traj", [Circle(40.0, 2.0), Figure8(4.0, 0.3, (1.0, 2.0))], ids=["circle", "figure8"]
)
def test_compiled_controller_matches_numpy(traj, law, frame, dynamics, adapt):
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
    params = ControllerParams(
        law=law,
        k3=0.7,
        mu=rng.uniform(0, 1, m),
        K=np.array([20.0, 2.0]),
        Gamma=np.array([5.0, 0.5]),
        gain_frame=frame,
        dynamics=dynamics,
        adapt=adapt,
    )
    offsets = rng.normal(size=(m, 2))
    delays = rng.uniform(0, 0.2, m)
    ref = CooperativeController(
        params, graph, offsets, 0.05, 0.16, traj, delays=delays, compiled=False
    )
    fast = CooperativeController(
        params, graph, offsets, 0.05, 0.16, traj, delays=delays, compiled=True
    )
    assert fast.compiled and not ref.compiled
    pose = np.column_stack([rng.normal(size=(m, 2)) * 10, rng.normal(size=m)])
    nu = rng.normal(size=(m, 2))
    a_hat = rng.normal(size=(m, 2))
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


def test_compiled_state_read_matches_scene_functions():
    rng = np.random.default_rng(0)
    m = 4
    poses = np.column_stack([rng.uniform(-3, 3, (m, 2)), rng.uniform(-3, 3, m)])
    model, index = compose_scene(np.full(m, 4.0), np.full(m, 0.08), poses)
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
    from coopmj.plants._compiled import floor_contacts_into
    from coopmj.plants.scene import floor_contacts

    m = 3
    poses = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 1.0], [4.0, 0.0, -1.0]])
    model, index = compose_scene(np.full(m, 4.0), np.full(m, 0.08), poses)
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


def test_kernel_column_layouts_match_the_python_side():
    """The kernels index packed buffers by number: those numbers are the named layouts."""
    from coopmj.control import _compiled as law
    from coopmj.control.controller import _COLUMNS, _WIDTH
    from coopmj.plants import _compiled as loop

    assert law.WIDTH == _WIDTH
    assert (law.TAU, law.A_HAT_DOT) == (_COLUMNS["tau"][0], _COLUMNS["a_hat_dot"][0])
    spans = sorted(loop.STATE_COLUMNS.values())
    assert spans[0][0] == 0 and spans[-1][1] == loop.STATE_WIDTH
    assert all(a[1] == b[0] for a, b in itertools.pairwise(spans))  # contiguous, no overlap
    # The numbers the kernels use (see plants/_compiled.py).
    assert loop.STATE_COLUMNS == {
        "pose": (0, 3),
        "nu": (3, 5),
        "slip": (5, 7),
        "raw_heading": (7, 8),
        "a_hat": (8, 10),
        "tau": (10, 12),
        "saturated": (12, 14),
        "contact": (14, 15),
    }
