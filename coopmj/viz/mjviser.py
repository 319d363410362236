"""MuJoCo geoms as viser meshes: each part of the robot model becomes one batched mesh
with one instance per robot, posed from the parts' bodies (``xpos``, ``xquat``).

One batched update per part costs about as much as one node update, whatever the number of
robots, where a node per geom would cost ~50 us each per tick. Mesh vertices are moved into
the body frame once, so a tick only copies body poses. Needs no OpenGL.
"""

from __future__ import annotations

import mujoco
import numpy as np
import trimesh

__all__ = ["RobotMeshes", "geom_mesh", "geom_rgba"]

_G = mujoco.mjtGeom
_DEFAULT_RGBA = np.array([0.5, 0.5, 0.5, 1.0], np.float32)
_VISIBLE_GROUPS = (0, 1, 2)  # MuJoCo's viewer shows these by default; 3 holds collision-only geoms


def geom_rgba(model: mujoco.MjModel, gid: int) -> np.ndarray:
    """The colour MuJoCo draws: the material's when the geom's rgba is left at the default."""
    rgba = model.geom_rgba[gid].copy()
    matid = model.geom_matid[gid]
    if matid >= 0 and np.allclose(rgba, _DEFAULT_RGBA):
        rgba = model.mat_rgba[matid].copy()
    return rgba


def geom_mesh(model: mujoco.MjModel, gid: int) -> tuple[np.ndarray, np.ndarray] | None:
    """(vertices (V, 3), faces (F, 3)) of a geom in its own frame; None for planes and
    types without a mesh here (height fields, SDFs)."""
    t, s = model.geom_type[gid], model.geom_size[gid]
    if t == _G.mjGEOM_BOX:  # size: half extents
        tm = trimesh.creation.box(extents=2 * s)
    elif t == _G.mjGEOM_SPHERE:
        tm = trimesh.creation.icosphere(subdivisions=2, radius=s[0])
    elif t == _G.mjGEOM_CAPSULE:  # size: radius, half length along z
        tm = trimesh.creation.capsule(height=2 * s[1], radius=s[0], count=[16, 16])
    elif t == _G.mjGEOM_CYLINDER:
        tm = trimesh.creation.cylinder(radius=s[0], height=2 * s[1], sections=24)
    elif t == _G.mjGEOM_ELLIPSOID:
        tm = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
        tm.apply_scale(s)
    elif t == _G.mjGEOM_MESH:  # the compiler already moved the vertices into the geom frame
        mid = model.geom_dataid[gid]
        va, vn = model.mesh_vertadr[mid], model.mesh_vertnum[mid]
        fa, fn = model.mesh_faceadr[mid], model.mesh_facenum[mid]
        return model.mesh_vert[va:va + vn].astype(np.float32), model.mesh_face[fa:fa + fn]
    else:
        return None
    return tm.vertices.astype(np.float32), tm.faces.astype(np.uint32)


def _to_body_frame(model: mujoco.MjModel, gid: int, vertices: np.ndarray) -> np.ndarray:
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, model.geom_quat[gid])
    return (vertices @ rot.reshape(3, 3).T + model.geom_pos[gid]).astype(np.float32)


class RobotMeshes:
    """The robots of a composed scene (``index.geom_robot``) as batched viser meshes.

    Robot j's k-th geom is the k-th geom of every other robot: they are copies of one spec.
    Parts named ``deck`` take the robot's colour from ``colours`` (m, 3) uint8.
    """

    def __init__(self, server, model: mujoco.MjModel, index, colours: np.ndarray,
                 root: str = "/robots"):
        m = index.n_robots
        per_robot = [np.flatnonzero(index.geom_robot == j) for j in range(m)]
        if len({len(g) for g in per_robot}) != 1:
            raise ValueError("robots of the scene do not have the same geoms")
        self._parts: list[tuple[object, np.ndarray]] = []
        for k, gid in enumerate(per_robot[0]):
            rgba = geom_rgba(model, gid)
            mesh = geom_mesh(model, gid)
            if model.geom_group[gid] not in _VISIBLE_GROUPS or rgba[3] == 0 or mesh is None:
                continue
            name = (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, gid) or f"geom{k}")
            name = name.split("/", 1)[-1]
            bodies = np.array([model.geom_bodyid[g[k]] for g in per_robot])
            if name == "deck":
                colour = np.asarray(colours, np.uint8)
            else:
                colour = np.tile((rgba[:3] * 255).astype(np.uint8), (m, 1))
            vertices, faces = mesh
            handle = server.scene.add_batched_meshes_simple(
                f"{root}/{name}", _to_body_frame(model, gid, vertices), faces,
                batched_wxyzs=np.tile([1.0, 0, 0, 0], (m, 1)), batched_positions=np.zeros((m, 3)),
                batched_colors=colour, lod="off",
                flat_shading=bool(model.geom_type[gid] in (_G.mjGEOM_BOX, _G.mjGEOM_MESH)))
            self._parts.append((handle, bodies))

    def update(self, data: mujoco.MjData) -> None:
        """Pose every part from ``data`` (after ``mj_kinematics``); call inside
        ``server.atomic()`` so a client applies all parts of a tick together."""
        for handle, bodies in self._parts:
            handle.batched_positions = data.xpos[bodies]
            handle.batched_wxyzs = data.xquat[bodies]
