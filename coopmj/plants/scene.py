"""MuJoCo scene composition for m differential-drive robots, and vectorised state read-out.

The arena (``models/arena.xml``) and one robot (``models/diffdrive.xml``) are loaded as
``mujoco.MjSpec``; robot j is a copy of the robot spec attached with prefix ``robot{j}/`` at a
frame holding its initial pose, its root body ``chassis`` gets a freejoint. The robot's true
mass and yaw inertia (the paper's unknown a_j = (m_j, I_j)) are written into the chassis'
explicit inertial of that copy, so they exist only in the compiled model.

Every id and address is resolved once after compiling into a frozen :class:`SceneIndex`;
the read-out functions use numpy fancy indexing over all robots at once.

Conventions (MuJoCo free joint): qpos = (position, quaternion w x y z) of the chassis frame
(the axle midpoint); qvel = (linear velocity in the world frame, angular velocity in the
body frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from coopmj.resources import model_path

ROBOT_FILE = "diffdrive.xml"
ARENA_FILE = "arena.xml"
WHEELS = ("wheel_right", "wheel_left")
MOTORS = ("motor_right", "motor_left")
CASTERS = ("caster_front", "caster_rear")
_ROBOT_ROOT = "chassis"
_FLOOR = "floor"
# MuJoCo collides geoms a, b when contype(a) & conaffinity(b) or contype(b) & conaffinity(a).
# Robot geoms have contype 2, conaffinity 1 and the floor 1, 1: robots touch the floor only.
# Adding bit 2 to the robots' conaffinity makes them collide with each other too.
_ROBOT_CONTYPE = 2
ROLE_CHASSIS, ROLE_WHEEL, ROLE_CASTER = 1, 2, 3


@dataclass(frozen=True)
class RobotGeometry:
    """Kinematic constants of the robot model, read from its MJCF spec."""

    wheel_radius: float
    """R (m): radius of the wheel contact sphere, equal to the tyre's."""
    half_axle: float
    """L (m): distance from the axle midpoint to each wheel's mid-plane."""
    tread_half_width: float
    """Half width (m) of the tyre; floor contacts further off the wheel plane are hub ones."""


@dataclass(frozen=True)
class SceneIndex:
    """Ids and addresses of a composed scene, resolved once after compiling (m robots).

    Pairs are ordered (right, left), matching the paper's B matrix (column 1 = right wheel).
    """

    n_robots: int
    qpos_adr: np.ndarray
    """(m,) free-joint qpos address: qpos[a:a+3] position, qpos[a+3:a+7] quaternion."""
    qvel_adr: np.ndarray
    """(m,) free-joint qvel address: qvel[a:a+3] world linear, qvel[a+3:a+6] body angular."""
    wheel_qvel_adr: np.ndarray
    """(m, 2) wheel hinge qvel addresses."""
    actuator_id: np.ndarray
    """(m, 2) motor actuator ids (ctrl indices)."""
    chassis_body: np.ndarray
    """(m,) chassis body ids (root of each robot's subtree)."""
    wheel_body: np.ndarray
    """(m, 2) wheel body ids."""
    wheel_geom: np.ndarray
    """(m, 2) wheel collision geom ids."""
    caster_geom: np.ndarray
    """(m, 2) caster geom ids (front, rear)."""
    chassis_geom: np.ndarray
    """(m, k) collidable geoms of each chassis body: any floor contact of these is a fault."""
    floor_geom: int
    geometry: RobotGeometry
    qpos_idx: np.ndarray
    """(m, 7) free-joint qpos indices, for one fancy-index gather."""
    qvel_idx: np.ndarray
    """(m, 6) free-joint qvel indices."""
    geom_robot: np.ndarray
    """(ngeom,) robot owning each geom, -1 for the arena's."""
    geom_role: np.ndarray
    """(ngeom,) ROLE_CHASSIS / ROLE_WHEEL / ROLE_CASTER for collidable robot geoms, else 0."""
    wheel_y: np.ndarray
    """(m, 2) lateral position of each wheel centre in its chassis frame (-L, +L)."""


# --------------------------------------------------------------------------------------------
# Robot model facts


def robot_spec() -> mujoco.MjSpec:
    """A fresh spec of the shipped robot (``models/diffdrive.xml``), for :func:`compose_scene`."""
    return mujoco.MjSpec.from_file(str(model_path(ROBOT_FILE)))


def robot_geometry(robot: mujoco.MjSpec | None = None) -> RobotGeometry:
    """Wheel radius R, half axle L and tread half width of a robot spec (default: the
    shipped robot), read from the spec itself: no model is compiled, so the ideal plant,
    which models the same robot, gets its R and L without MuJoCo simulating anything."""
    robot = robot_spec() if robot is None else robot
    contact = [robot.geom(w) for w in WHEELS]
    tyres = [robot.geom(w + "_tyre") for w in WHEELS]
    bodies = [robot.body(w) for w in WHEELS]
    for g in contact:
        if g.type != mujoco.mjtGeom.mjGEOM_SPHERE:
            raise ValueError(f"wheel contact geom {g.name!r} must be a sphere")
    radius = {float(g.size[0]) for g in contact}
    half_width = {float(g.size[1]) for g in tyres}
    # The wheels sit at y = -L (right) and y = +L (left) in the chassis frame.
    half_axle = {abs(float(b.pos[1])) for b in bodies}
    if len(radius) != 1 or len(half_axle) != 1 or len(half_width) != 1:
        raise ValueError("left and right wheels of the robot model are not symmetric")
    return RobotGeometry(radius.pop(), half_axle.pop(), half_width.pop())


def parts_mass_and_yaw_inertia(robot: mujoco.MjSpec | None = None) -> tuple[float, float]:
    """Mass [kg] and yaw inertia about the axle midpoint [kg m^2] of a robot's wheels and
    casters (default: the shipped robot): a robot's total must exceed them, since the
    chassis takes what they leave (:func:`compose_scene`)."""
    return _parts_mass_and_yaw_inertia((robot_spec() if robot is None else robot).compile())


def _parts_mass_and_yaw_inertia(model: mujoco.MjModel) -> tuple[float, float]:
    """Mass and yaw inertia (about the chassis z axis) of everything but the chassis body,
    measured on the compiled robot alone."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    chassis = model.body(_ROBOT_ROOT).id
    parts = np.flatnonzero((model.body_rootid == chassis) & (np.arange(model.nbody) != chassis))
    yaw = _yaw_terms(model, data, chassis, parts).sum()
    return float(model.body_mass[parts].sum()), float(yaw)


def _yaw_terms(model: mujoco.MjModel, data: mujoco.MjData, root: int, bodies: np.ndarray):
    """Each body's yaw inertia about the root's z axis: own zz term plus parallel axis."""
    rc = data.xmat[root].reshape(3, 3)
    ipos = (data.xipos[bodies] - data.xpos[root]) @ rc  # rows: R_c^T (p - p_c)
    # Inertial frame axes in the root frame; (Q diag(I) Q^T)_zz = sum_k Q_zk^2 I_k.
    rot = np.einsum("ji,bjk->bik", rc, data.ximat[bodies].reshape(-1, 3, 3))
    own = np.einsum("bk,bk->b", rot[:, 2, :] ** 2, model.body_inertia[bodies])
    return own + model.body_mass[bodies] * (ipos[:, 0] ** 2 + ipos[:, 1] ** 2)


# --------------------------------------------------------------------------------------------
# Composition


def _yaw_quat(theta: float) -> np.ndarray:
    return np.array([np.cos(theta / 2), 0.0, 0.0, np.sin(theta / 2)])


def compose_scene(
    robot: mujoco.MjSpec,
    masses: np.ndarray,
    inertias: np.ndarray,
    poses: np.ndarray,
    *,
    collide_robots: bool = False,
) -> tuple[mujoco.MjModel, SceneIndex]:
    """Compile the arena with one copy of ``robot`` per row of ``poses``.

    Parameters
    ----------
    robot
        The robot's spec (:func:`robot_spec` for the shipped one; tests may pass
        ``mujoco.MjSpec.from_string`` of inline MJCF): a root body ``chassis``, wheel
        bodies, hinges and sphere contact geoms named as in :data:`WHEELS` (with ``*_tyre``
        visual geoms), motors :data:`MOTORS` and casters :data:`CASTERS`. Not modified.
    masses
        (m,) each robot's total mass [kg] (chassis + wheels + casters).
    inertias
        (m,) each robot's total yaw inertia [kg m^2] about the vertical axis through the
        axle midpoint, wheels not spinning. The chassis' explicit inertial takes whatever
        the parts leave.
    poses
        (m, 3) initial (x, y, theta) of each robot's axle midpoint.
    collide_robots
        Let the robots' geoms collide with each other too (off by default: the paper has
        no collision avoidance, so robots may pass through each other).

    Returns
    -------
    (MjModel, SceneIndex)
        The compiled model and its ids and addresses, resolved once.

    Raises
    ------
    ValueError
        Naming the robot whose mass or inertia does not exceed its parts'.
    """
    masses = np.asarray(masses, dtype=float).reshape(-1)
    inertias = np.asarray(inertias, dtype=float).reshape(-1)
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    m = poses.shape[0]
    if masses.shape != (m,) or inertias.shape != (m,):
        raise ValueError(
            f"need one mass and one inertia per pose: {m} poses, "
            f"{masses.size} masses, {inertias.size} inertias"
        )
    if m == 0:
        raise ValueError("a scene needs at least one robot")

    robot_model = robot.copy().compile()
    parts_mass, parts_yaw = _parts_mass_and_yaw_inertia(robot_model)
    base = robot.body(_ROBOT_ROOT)
    base_mass = float(base.mass)
    base_roll_pitch = float(base.inertia[0] + base.inertia[1]) / 2
    geometry = robot_geometry(robot)
    base_height = geometry.wheel_radius

    arena = mujoco.MjSpec.from_file(str(model_path(ARENA_FILE)))
    for j in range(m):
        chassis_mass = masses[j] - parts_mass
        chassis_izz = inertias[j] - parts_yaw
        if not np.isfinite(chassis_mass) or chassis_mass <= 1e-6:
            raise ValueError(
                f"robot {j}: total mass {masses[j]:.6g} kg must exceed the wheels' and "
                f"casters' {parts_mass:.6g} kg"
            )
        if not np.isfinite(chassis_izz) or chassis_izz <= 1e-9:
            raise ValueError(
                f"robot {j}: total yaw inertia {inertias[j]:.6g} kg m^2 must exceed the "
                f"wheels' and casters' {parts_yaw:.6g} kg m^2 about the axle midpoint"
            )
        copy = robot.copy()
        chassis = copy.body(_ROBOT_ROOT)
        chassis.mass = chassis_mass
        # Roll/pitch inertia is outside the planar model; scale it with the mass and keep
        # it large enough for the triangle inequality (ixx + iyy >= izz) MuJoCo enforces.
        roll_pitch = max(base_roll_pitch * chassis_mass / base_mass, 0.5 * chassis_izz)
        chassis.inertia = [roll_pitch, roll_pitch, chassis_izz]
        if collide_robots:
            for geom in copy.geoms:
                if geom.contype & _ROBOT_CONTYPE:
                    geom.conaffinity = int(geom.conaffinity) | _ROBOT_CONTYPE
        x, y, theta = poses[j]
        # Axle midpoint at wheel-radius height: the wheels rest on the floor (z = 0).
        frame = arena.worldbody.add_frame(pos=[x, y, base_height], quat=_yaw_quat(theta))
        arena.attach(copy, prefix=f"robot{j}/", frame=frame)
        arena.body(f"robot{j}/{_ROBOT_ROOT}").add_freejoint(name=f"robot{j}/root")

    model = arena.compile()
    return model, _build_index(model, m, geometry)


def settle(model: mujoco.MjModel, data: mujoco.MjData, seconds: float = 0.2) -> None:
    """Step with zero torques for ``seconds`` so the soft contacts take the robots' weight,
    then reset ``data.time`` to 0.

    Robots are composed just touching the floor; the contact force builds up over about
    the contacts' time constant (0.004 s for the wheels), and a wheel torque applied
    before that spins the wheels (0.05 m/s of slip on the first step at 0.1 N m). Poses do
    not change.
    """
    data.ctrl[:] = 0.0
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
    data.time = 0.0


def _build_index(model: mujoco.MjModel, m: int, geometry: RobotGeometry) -> SceneIndex:
    def ids(kind, names_per_robot):
        return np.array(
            [
                [mujoco.mj_name2id(model, kind, f"robot{j}/{n}") for n in names_per_robot]
                for j in range(m)
            ],
            dtype=np.int64,
        )

    obj = mujoco.mjtObj
    body, geom, joint = obj.mjOBJ_BODY, obj.mjOBJ_GEOM, obj.mjOBJ_JOINT
    chassis_body = ids(body, [_ROBOT_ROOT])[:, 0]
    root_joint = ids(joint, ["root"])[:, 0]
    wheel_joint = ids(joint, WHEELS)
    index_arrays = {
        "qpos_adr": model.jnt_qposadr[root_joint],
        "qvel_adr": model.jnt_dofadr[root_joint],
        "wheel_qvel_adr": model.jnt_dofadr[wheel_joint],
        "actuator_id": ids(obj.mjOBJ_ACTUATOR, MOTORS),
        "chassis_body": chassis_body,
        "wheel_body": ids(body, WHEELS),
        "wheel_geom": ids(geom, WHEELS),
        "caster_geom": ids(geom, CASTERS),
        "chassis_geom": np.array(
            [
                np.flatnonzero((model.geom_bodyid == b) & (model.geom_contype != 0))
                for b in chassis_body
            ],
            dtype=np.int64,
        ),
    }
    index_arrays["qpos_idx"] = index_arrays["qpos_adr"][:, None] + np.arange(7)
    index_arrays["qvel_idx"] = index_arrays["qvel_adr"][:, None] + np.arange(6)
    robot_of_root = {int(b): j for j, b in enumerate(chassis_body)}
    root = model.body_rootid[model.geom_bodyid]
    index_arrays["geom_robot"] = np.array([robot_of_root.get(int(r), -1) for r in root])
    role = np.zeros(model.ngeom, dtype=np.int64)
    role[index_arrays["chassis_geom"].ravel()] = ROLE_CHASSIS
    role[index_arrays["wheel_geom"].ravel()] = ROLE_WHEEL
    role[index_arrays["caster_geom"].ravel()] = ROLE_CASTER
    index_arrays["geom_role"] = role
    for name, arr in index_arrays.items():
        if name != "geom_robot" and np.any(arr < 0):
            raise RuntimeError(f"scene index {name}: a name did not resolve")
        arr = np.array(arr, dtype=np.int64)
        arr.flags.writeable = False
        index_arrays[name] = arr
    wheel_y = model.body_pos[index_arrays["wheel_body"], 1].copy()
    wheel_y.flags.writeable = False
    return SceneIndex(
        n_robots=m,
        wheel_y=wheel_y,
        floor_geom=mujoco.mj_name2id(model, geom, _FLOOR),
        geometry=geometry,
        **index_arrays,
    )


# --------------------------------------------------------------------------------------------
# Read-out


def effective_parameters(model: mujoco.MjModel, index: SceneIndex) -> tuple[np.ndarray, np.ndarray]:
    """Per-robot (m_eff, I_eff) of the reduced model (6) as the compiled model realises it.

    m_eff = m + (I_wr + I_wl) / R^2 and I_eff = I + (I_wr + I_wl) L^2 / R^2, with m the
    subtree mass, I the yaw inertia about the axle midpoint (wheels locked) and I_w each
    wheel's inertia about its hinge axis. The casters are rigid parts of the chassis, so
    they enter only through m and I.
    """
    geo = index.geometry
    mass = model.body_subtreemass[index.chassis_body]
    yaw = _yaw_inertia(model, index)
    # Spin inertia about the hinge axis: axis^T (Q diag(I) Q^T) axis, Q from body_iquat.
    wheel = index.wheel_body.reshape(-1)
    joint = model.body_jntadr[wheel]
    # Rows of Q^T: the inertial axes in the body frame; (Q^T a)_k = sum_i Q_ik a_i.
    axis_in_inertial = np.einsum(
        "bik,bi->bk", _rotmats(model.body_iquat[wheel]), model.jnt_axis[joint]
    )
    spin = np.einsum("bk,bk->b", axis_in_inertial**2, model.body_inertia[wheel])
    spin = spin.reshape(-1, 2).sum(axis=1)
    r2 = geo.wheel_radius**2
    return mass + spin / r2, yaw + spin * geo.half_axle**2 / r2


def _yaw_inertia(model: mujoco.MjModel, index: SceneIndex) -> np.ndarray:
    """Yaw inertia of each robot about its chassis z axis (wheels locked), from the model.

    Evaluated at qpos0 on a scratch MjData; inertial frames are expressed in the chassis
    frame, so the robot's pose does not matter.
    """
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    return np.array(
        [
            _yaw_terms(model, data, root, np.flatnonzero(model.body_rootid == root)).sum()
            for root in index.chassis_body
        ]
    )


def _rotmats(quat: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4) ordered (w, x, y, z)."""
    w, x, y, z = np.moveaxis(quat, -1, 0)
    return np.stack(
        [
            1 - 2 * (y * y + z * z),
            2 * (x * y - w * z),
            2 * (x * z + w * y),
            2 * (x * y + w * z),
            1 - 2 * (x * x + z * z),
            2 * (y * z - w * x),
            2 * (x * z - w * y),
            2 * (y * z + w * x),
            1 - 2 * (x * x + y * y),
        ],
        axis=-1,
    ).reshape(quat.shape[:-1] + (3, 3))


def read_states(
    model: mujoco.MjModel, data: mujoco.MjData, index: SceneIndex
) -> tuple[np.ndarray, np.ndarray]:
    """Poses (m, 3) = (x, y, theta) with theta wrapped to (-pi, pi], and body velocities
    (m, 2) = (v, omega): forward speed of the axle midpoint and yaw rate (rad/s).

    Read from qpos/qvel directly, so the result is current after mj_step (xpos/xmat would
    lag one step behind). theta is the heading of the body x axis projected on the floor.
    """
    q = data.qpos[index.qpos_idx]
    qd = data.qvel[index.qvel_idx]
    w, x, y, z = q[:, 3], q[:, 4], q[:, 5], q[:, 6]
    # First column and last row of the rotation matrix (see _rotmats), written out as the
    # loop's kernel (kernels.mujoco_loop.read_robots) does.
    hx, hy = 1 - 2 * (y * y + z * z), 2 * (x * y + w * z)
    theta = np.arctan2(hy, hx)
    # Linear velocity is in the world frame: project on the horizontal heading.
    v = (qd[:, 0] * hx + qd[:, 1] * hy) / np.hypot(hx, hy)
    # Angular velocity is in the body frame: its world-z component is the yaw rate, exact
    # also while the chassis pitches a little on its casters.
    omega = (
        2 * (x * z - w * y) * qd[:, 3]
        + 2 * (y * z + w * x) * qd[:, 4]
        + (1 - 2 * (x * x + y * y)) * qd[:, 5]
    )
    return np.column_stack([q[:, 0], q[:, 1], theta]), np.column_stack([v, omega])
