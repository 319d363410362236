"""Checks of the MuJoCo robot model against the paper's reduced model (6), measured on the
compiled scene: open-loop push and turn, mass/inertia composition, floor contacts, read-out."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from coopmj.plants.scene import (
    compose_scene,
    effective_parameters,
    read_states,
    robot_geometry,
    robot_spec,
    settle,
)

from .oracle import floor_contacts, wheel_slip

SETTLE = 0.2  # s at rest before torques start: the contacts settle their penetration
WINDOW = 0.2  # s over which the acceleration is fitted


def _open_loop(tau_right: float, tau_left: float, mass=3.0, inertia=0.08):
    """Forward and yaw acceleration of one robot from rest under constant wheel torques."""
    model, index = compose_scene(robot_spec(), [mass], [inertia], [[0.5, -0.3, 0.4]])
    data = mujoco.MjData(model)
    settle(model, data, SETTLE)
    data.ctrl[index.actuator_id[0]] = [tau_right, tau_left]
    times, nus, slips = [], [], []
    for _ in range(round(WINDOW / model.opt.timestep)):
        mujoco.mj_step(model, data)
        times.append(data.time)
        nus.append(read_states(model, data, index)[1][0])
        slips.append(wheel_slip(model, data, index)[0])
    acc = np.polyfit(np.array(times), np.array(nus), 1)[0]
    m_eff, i_eff = effective_parameters(model, index)
    return acc, m_eff[0], i_eff[0], index.geometry, np.max(slips)


def test_timestep_and_geometry():
    model, index = compose_scene(robot_spec(), [3.0], [0.08], [[0, 0, 0]])
    assert model.opt.timestep == pytest.approx(0.002)
    geo = robot_geometry()
    assert geo == index.geometry
    assert geo.wheel_radius == pytest.approx(0.05)
    assert 0.15 <= geo.half_axle <= 0.2
    # The visible tyre has the rolling radius of the contact sphere.
    assert model.geom("robot0/wheel_right_tyre").size[0] == pytest.approx(geo.wheel_radius)


def test_open_loop_push_matches_reduced_model():
    tau = 0.1
    acc, m_eff, _, geo, slip = _open_loop(tau, tau)
    expected = (2 * tau / geo.wheel_radius) / m_eff
    # Measured: +0.19 % (soft contacts: the wheels sink 0.15 mm, shortening the lever R;
    # +0.36 % and 0.36 mm with MuJoCo's default contact time constant 0.02 s).
    assert acc[0] == pytest.approx(expected, rel=0.03)
    assert abs(acc[1]) < 1e-6
    assert slip < 2e-3  # m/s: creep of the soft friction constraint only


def test_open_loop_turn_matches_reduced_model():
    tau = 0.05
    acc, _, i_eff, geo, slip = _open_loop(tau, -tau)  # right forward, left back: turn left
    expected = (2 * tau * geo.half_axle / geo.wheel_radius) / i_eff
    # Measured: +0.13 % (+0.32 % with the default 0.02 s). Point (sphere) wheel contacts
    # do not scrub; with cylinder contacts this came out at -33 % (10 mm tread) and -92 %
    # (30 mm tread).
    assert acc[1] == pytest.approx(expected, rel=0.01)
    assert abs(acc[0]) < 1e-6
    assert slip < 2e-3


def _coast_on_circle(radius: float, speed: float, mass: float, seconds: float = 3.0):
    """One robot set rolling on a left-hand circle (pure rolling: wheel rates (v +- L omega)
    / R) and left to coast with zero torques, which the reduced model (6) keeps on the
    circle. Returns the outward lateral velocity of the axle midpoint (body -y for a left
    turn) over the last second [m/s], the speed at the end, and the settled height [m]."""
    model, index = compose_scene(robot_spec(), [mass], [0.08], [[radius, 0.0, np.pi / 2]])
    data = mujoco.MjData(model)
    settle(model, data, SETTLE)
    height = data.qpos[index.qpos_adr[0] + 2]
    geo, d, omega = index.geometry, index.qvel_adr[0], speed / radius
    data.qvel[d : d + 6] = [0.0, speed, 0.0, 0.0, 0.0, omega]
    rolling = (speed + np.array([1.0, -1.0]) * geo.half_axle * omega) / geo.wheel_radius
    data.qvel[index.wheel_qvel_adr[0]] = rolling
    outward = []
    steps = round(seconds / model.opt.timestep)
    for k in range(steps):
        mujoco.mj_step(model, data)
        if k >= steps - round(1.0 / model.opt.timestep):
            theta = read_states(model, data, index)[0][0, 2]
            vx, vy = data.qvel[d : d + 2]
            outward.append(np.sin(theta) * vx - np.cos(theta) * vy)
    return np.array(outward), read_states(model, data, index)[1][0, 0], height


# The stated bound on sideslip: a velocity-level friction constraint with the stiffest time
# constant MuJoCo accepts (2 physics steps) lets a wheel on a curve creep outward at
# a_c dmax dt = 0.475 mm/s for a_c = v omega = 0.25 m/s^2 at dt = 0.002 (docs/contact.md).
# MuJoCo's default 0.02 s gives 2.4 mm/s, whatever the mass; the chained form reads the
# creep as a lateral disturbance and mujoco_circle's centroid keeps a 58 mm bias.
SIDESLIP_BOUND = 0.6e-3  # m/s at 1 m/s on a 4 m circle


@pytest.mark.parametrize("mass", [2.0, 6.0])
def test_sideslip_on_a_circle_is_within_the_bound(mass):
    outward, speed, _ = _coast_on_circle(radius=4.0, speed=1.0, mass=mass)
    # Measured: 0.48 mm/s for both masses, steady (the friction constraint settles within
    # a few time constants); outward, as a centripetal load makes a real tyre drift.
    assert np.all(outward > 0)
    assert outward.mean() <= SIDESLIP_BOUND, f"{1e3 * outward.mean():.3f} mm/s"
    assert np.ptp(outward) < 0.05 * SIDESLIP_BOUND
    assert speed == pytest.approx(1.0, abs=1e-3)  # the contact does not brake the wheels


def test_wheels_sink_a_small_fraction_of_the_radius():
    """The normal penetration under the weight shortens the rolling radius R."""
    geo = robot_geometry()
    for mass in (2.0, 6.0):
        _, _, height = _coast_on_circle(radius=4.0, speed=1.0, mass=mass, seconds=0.0)
        # Measured: 0.12 mm (2 kg) and 0.20 mm (6 kg); 0.31 and 0.40 mm at 0.02 s.
        assert 0.0 < geo.wheel_radius - height < 0.25e-3  # 0.5 % of R


def test_composition_sets_total_mass_and_yaw_inertia():
    masses = np.array([2.0, 3.5, 6.0])
    inertias = np.array([0.05, 0.09, 0.2])
    poses = np.array([[0.0, 0.0, 0.0], [2.0, -1.0, 1.0], [-3.0, 4.0, -2.5]])
    model, index = compose_scene(robot_spec(), masses, inertias, poses)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)

    np.testing.assert_allclose(model.body_subtreemass[index.chassis_body], masses, rtol=1e-12)
    # Free-joint blocks of the joint-space inertia: M[0,0] = total mass, M[5,5] = yaw
    # inertia about the body z axis through the body origin (axle midpoint), wheels locked.
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    adr = index.qvel_adr
    np.testing.assert_allclose(full[adr, adr], masses, rtol=1e-10)
    np.testing.assert_allclose(full[adr + 5, adr + 5], inertias, rtol=1e-10)

    # Reduced model: nu = (v, omega) -> qvel through the rolling constraint;
    # S^T M S must equal diag(m_eff, I_eff) as reported by effective_parameters.
    m_eff, i_eff = effective_parameters(model, index)
    geo = index.geometry
    for j in range(index.n_robots):
        theta = poses[j, 2]
        S = np.zeros((model.nv, 2))
        S[adr[j], 0], S[adr[j] + 1, 0] = np.cos(theta), np.sin(theta)
        S[adr[j] + 5, 1] = 1.0
        S[index.wheel_qvel_adr[j]] = np.array([[1, geo.half_axle], [1, -geo.half_axle]])
        S[index.wheel_qvel_adr[j]] /= geo.wheel_radius
        reduced = S.T @ full @ S
        np.testing.assert_allclose(reduced, np.diag([m_eff[j], i_eff[j]]), atol=1e-9)
    assert np.all(m_eff > masses) and np.all(i_eff > inertias)

    # Initial poses, resting on the wheels.
    pose, nu = read_states(model, data, index)
    np.testing.assert_allclose(pose, poses, atol=1e-12)
    np.testing.assert_allclose(data.qpos[index.qpos_adr + 2], geo.wheel_radius)

    # Every robot's elements carry its own prefix, and names are unique.
    names = [model.body(b).name for b in range(1, model.nbody)]
    assert len(set(names)) == len(names)
    for j in range(3):
        assert all(
            model.body(b).name.startswith(f"robot{j}/")
            for b in np.flatnonzero(model.body_rootid == index.chassis_body[j])
        )
    all_ids = np.concatenate(
        [index.wheel_geom.ravel(), index.caster_geom.ravel(), index.chassis_geom.ravel()]
    )
    assert len(set(all_ids)) == all_ids.size


def test_infeasible_parameters_name_the_robot():
    with pytest.raises(ValueError, match="robot 1"):
        compose_scene(robot_spec(), [3.0, 0.2], [0.08, 0.08], np.zeros((2, 3)))
    with pytest.raises(ValueError, match="robot 0"):
        compose_scene(robot_spec(), [3.0], [1e-4], np.zeros((1, 3)))


def test_no_chassis_or_hub_floor_contact_while_driving():
    poses = np.array([[0, 0, 0], [3, 0, 1], [0, 3, 2], [3, 3, -1.0]])
    model, index = compose_scene(robot_spec(), [2.0, 3.0, 4.5, 6.0], [0.05, 0.08, 0.12, 0.2], poses)
    data = mujoco.MjData(model)
    settle(model, data)
    pose0, _ = read_states(model, data, index)
    np.testing.assert_allclose(pose0, poses, atol=1e-9)  # settling does not move them
    # Drive straight, turn on the spot, arc, and a hard start with full reversals.
    torques = np.array([[0.15, 0.15], [0.1, -0.1], [0.2, 0.05], [0.4, 0.4]])
    max_slip = 0.0
    for k in range(round(2.0 / model.opt.timestep)):
        sign = 1.0 if (k * model.opt.timestep) % 1.0 < 0.5 else -1.0
        data.ctrl[index.actuator_id] = sign * torques
        mujoco.mj_step(model, data)
        assert not floor_contacts(model, data, index).any(), f"at t = {data.time:.3f}"
        max_slip = max(max_slip, wheel_slip(model, data, index).max())
    # Within traction (mu m g / 2 per wheel well above 2 tau / R): creep only.
    assert max_slip < 0.01, max_slip
    # Still upright: the chassis only rocks between its casters (1 mm clearance at rest,
    # 1 mm / 0.13 m = 8 mrad).
    quat = data.qpos[index.qpos_idx[:, 3:]]
    tilt = 2 * np.arcsin(np.hypot(quat[:, 1], quat[:, 2]))
    assert np.all(tilt < 0.015)
    # Casters are frictionless: their contacts carry normal force only.
    n = data.ncon
    is_caster = np.isin(data.contact.geom[:n], index.caster_geom).any(axis=1)
    assert is_caster.any() and np.all(data.contact.dim[:n][is_caster] == 1)
    assert np.all(data.contact.dim[:n][~is_caster] == 3)


def test_robots_collide_only_when_asked():
    for collide in (False, True):
        model, index = compose_scene(
            robot_spec(), [3.0, 3.0], [0.08, 0.08], [[0, 0, 0], [0.2, 0, 0]], collide_robots=collide
        )
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        owners = index.geom_robot[data.contact.geom[: data.ncon]]
        between_robots = np.any(
            (owners[:, 0] >= 0) & (owners[:, 1] >= 0) & (owners[:, 0] != owners[:, 1])
        )
        assert between_robots == collide
        assert np.all(owners[:, 0] != owners[:, 1])  # never a robot against itself


def test_floor_contact_detector_flags_chassis_and_hub():
    poses = [[0, 0, 0], [2, 0, 0], [4, 0, 0]]
    model, index = compose_scene(robot_spec(), [3.0] * 3, [0.08] * 3, poses)
    data = mujoco.MjData(model)
    a = index.qpos_adr
    data.qpos[a[0] + 2] = 0.02  # robot 0 sunk: the chassis box meets the floor
    # Robot 1 rolled 90 deg about x, resting on the side of its right wheel only (the
    # chassis is 9 cm up): the contact point lies a full R off the wheel plane.
    data.qpos[a[1] + 2] = index.geometry.half_axle + index.geometry.wheel_radius - 0.001
    data.qpos[a[1] + 3 : a[1] + 7] = [np.cos(np.pi / 4), np.sin(np.pi / 4), 0, 0]
    mujoco.mj_forward(model, data)  # robot 2 rests normally on wheels and casters
    touching = data.contact.geom[: data.ncon]
    robot1 = touching[np.isin(touching, index.wheel_geom[1]).any(axis=1)]
    assert robot1.size and not np.isin(touching, index.chassis_geom[1]).any()
    np.testing.assert_array_equal(floor_contacts(model, data, index), [True, True, False])


def test_read_states_and_slip_match_set_state():
    model, index = compose_scene(robot_spec(), [3.0, 4.0], [0.08, 0.1], [[0, 0, 0], [1, 1, 0]])
    data = mujoco.MjData(model)
    geo = index.geometry
    theta = np.array([3.5, -0.7])  # 3.5 rad must come back wrapped
    v = np.array([0.4, -0.25])
    omega = np.array([0.3, -1.2])
    a, d = index.qpos_adr, index.qvel_adr
    for j in range(2):
        data.qpos[a[j] : a[j] + 3] = [1.5 * j, -2.0, geo.wheel_radius]
        data.qpos[a[j] + 3 : a[j] + 7] = [np.cos(theta[j] / 2), 0, 0, np.sin(theta[j] / 2)]
        data.qvel[d[j] : d[j] + 3] = [v[j] * np.cos(theta[j]), v[j] * np.sin(theta[j]), 0]
        data.qvel[d[j] + 3 : d[j] + 6] = [0, 0, omega[j]]
        # Pure rolling for robot 0; robot 1's right wheel spins 0.1 m/s too fast.
        rates = (v[j] + np.array([1, -1]) * geo.half_axle * omega[j]) / geo.wheel_radius
        rates[0] += 0.1 * j / geo.wheel_radius
        data.qvel[index.wheel_qvel_adr[j]] = rates
    mujoco.mj_forward(model, data)

    pose, nu = read_states(model, data, index)
    np.testing.assert_allclose(pose[:, 2], np.angle(np.exp(1j * theta)), atol=1e-12)
    np.testing.assert_allclose(pose[:, :2], [[0, -2], [1.5, -2]], atol=1e-12)
    np.testing.assert_allclose(nu, np.column_stack([v, omega]), atol=1e-12)
    # Independent check of the free-joint velocity frames: MuJoCo's own object velocity
    # (world frame: angular, then linear) of the chassis frame.
    for j in range(2):
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(
            model, data, mujoco.mjtObj.mjOBJ_BODY, int(index.chassis_body[j]), vel, 0
        )
        assert vel[2] == pytest.approx(omega[j])
        assert vel[3:5] @ [np.cos(theta[j]), np.sin(theta[j])] == pytest.approx(v[j])

    np.testing.assert_allclose(wheel_slip(model, data, index), [[0, 0], [0.1, 0]], atol=1e-12)


# A robot of other dimensions, inline, as a test fixture: R = 0.08 m, L = 0.25 m.
_INLINE_ROBOT = """
<mujoco model="inline">
  <default><default class="c"><geom contype="2" conaffinity="1" density="0"/></default></default>
  <worldbody>
    <body name="chassis">
      <inertial pos="0 0 0" mass="2" diaginertia="0.02 0.02 0.03"/>
      <geom name="box" class="c" type="box" size="0.2 0.15 0.03" pos="0 0 0.02"/>
      <body name="wheel_right" pos="0 -0.25 0">
        <joint name="wheel_right" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="0.2" diaginertia="3.5e-4 6.4e-4 3.5e-4"/>
        <geom name="wheel_right" class="c" type="sphere" size="0.08"/>
        <geom name="wheel_right_tyre" type="cylinder" size="0.08 0.02" zaxis="0 1 0"
              contype="0" conaffinity="0"/>
      </body>
      <body name="wheel_left" pos="0 0.25 0">
        <joint name="wheel_left" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="0.2" diaginertia="3.5e-4 6.4e-4 3.5e-4"/>
        <geom name="wheel_left" class="c" type="sphere" size="0.08"/>
        <geom name="wheel_left_tyre" type="cylinder" size="0.08 0.02" zaxis="0 1 0"
              contype="0" conaffinity="0"/>
      </body>
      <body name="caster_front" pos="0.15 0 -0.059">
        <geom name="caster_front" class="c" type="sphere" size="0.02" mass="0.05" condim="1"
              priority="1" friction="0 0 0"/>
      </body>
      <body name="caster_rear" pos="-0.15 0 -0.059">
        <geom name="caster_rear" class="c" type="sphere" size="0.02" mass="0.05" condim="1"
              priority="1" friction="0 0 0"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="motor_right" joint="wheel_right"/>
    <motor name="motor_left" joint="wheel_left"/>
  </actuator>
</mujoco>
"""


def test_compose_scene_takes_an_inline_robot_spec():
    """Any robot spec with the named parts composes: its own R and L are read from it, the
    true mass lands in the model, and an open-loop push accelerates it as F / m_eff."""
    robot = mujoco.MjSpec.from_string(_INLINE_ROBOT)
    model, index = compose_scene(robot, [5.0, 6.0], [0.2, 0.25], [[0, 0, 0], [2, 0, 0]])
    assert index.geometry.wheel_radius == pytest.approx(0.08)
    assert index.geometry.half_axle == pytest.approx(0.25)
    m_eff, _ = effective_parameters(model, index)
    R = 0.08
    np.testing.assert_allclose(m_eff, np.array([5.0, 6.0]) + 2 * 6.4e-4 / R**2, rtol=1e-6)
    data = mujoco.MjData(model)
    settle(model, data, SETTLE)
    data.ctrl[index.actuator_id[0]] = [0.2, 0.2]
    v0 = read_states(model, data, index)[1][0, 0]
    for _ in range(round(WINDOW / model.opt.timestep)):
        mujoco.mj_step(model, data)
    acc = (read_states(model, data, index)[1][0, 0] - v0) / WINDOW
    assert acc == pytest.approx(2 * 0.2 / R / m_eff[0], rel=0.03)
    assert robot.body("chassis").mass == pytest.approx(2.0)  # the caller's spec is untouched
