"""The viewer's 3D scene in viser: MuJoCo robots as batched meshes, and the overlays.

:class:`RobotMeshes`: each part of the robot model becomes one batched mesh with one
instance per robot, posed from the part's body (``xpos``, ``xquat``). One batched update
per part costs about as much as one node update, whatever the number of robots, where a
node per geom would cost ~50 us each per tick. Mesh vertices are moved into the body frame
once, so a tick only copies body poses.

:class:`FormationScene`: the robots plus the floor (a grid), reference path and point,
desired slots, graph edges (with a network model: the links up now), a cross over each
robot that dropped out, trails and labels. Needs no OpenGL.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
import trimesh

from ..scenario.build import Setup
from ..sim.network_state import NetworkState
from .overlays import (
    PoseScene,
    Trails,
    cross_segments,
    link_segments,
    overlay,
    reference_path,
    robot_scale,
    scene_bounds,
    trail_seconds,
)

__all__ = ["FormationScene", "RobotMeshes", "geom_mesh", "geom_rgba", "robot_extent"]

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
        return model.mesh_vert[va : va + vn].astype(np.float32), model.mesh_face[fa : fa + fn]
    else:
        return None
    return tm.vertices.astype(np.float32), tm.faces.astype(np.uint32)


def _to_body_frame(model: mujoco.MjModel, gid: int, vertices: np.ndarray) -> np.ndarray:
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, model.geom_quat[gid])
    return (vertices @ rot.reshape(3, 3).T + model.geom_pos[gid]).astype(np.float32)


def _visible_parts(model: mujoco.MjModel, index) -> list[int]:
    """Geom ids of robot 0 that are drawn: visible group, not transparent, with a mesh."""
    return [
        int(g)
        for g in np.flatnonzero(index.geom_robot == 0)
        if model.geom_group[g] in _VISIBLE_GROUPS
        and geom_rgba(model, int(g))[3] > 0
        and geom_mesh(model, int(g)) is not None
    ]


def robot_extent(model: mujoco.MjModel, index) -> tuple[float, float]:
    """(footprint radius, height) in metres of robot 0 as drawn, standing at its initial
    pose: the farthest drawn vertex from its chassis body's vertical axis, and the highest."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    root = data.xpos[index.chassis_body[0]]
    radius = height = 0.0
    for gid in _visible_parts(model, index):
        mesh = geom_mesh(model, gid)
        assert mesh is not None
        rot = data.geom_xmat[gid].reshape(3, 3)
        world = mesh[0] @ rot.T + data.geom_xpos[gid]
        radius = max(radius, float(np.max(np.linalg.norm(world[:, :2] - root[:2], axis=1))))
        height = max(height, float(np.max(world[:, 2])))
    return radius, height


class RobotMeshes:
    """The robots of a composed scene (``index.geom_robot``) as batched viser meshes.

    Robot j's k-th geom is the k-th geom of every other robot: they are copies of one spec.
    Parts named ``deck`` take the robot's colour from ``colours`` (m, 3) uint8. ``scale``
    draws every robot that many times larger about its chassis's vertical axis, wheels on
    the floor: positions become ``scale * p + (1 - scale) * (x_chassis, y_chassis, 0)``.
    """

    def __init__(
        self,
        server,
        model: mujoco.MjModel,
        index,
        colours: np.ndarray,
        root: str = "/robots",
        scale: float = 1.0,
    ):
        m = index.n_robots
        self.scale = float(scale)
        self._chassis = np.asarray(index.chassis_body)
        per_robot = [np.flatnonzero(index.geom_robot == j) for j in range(m)]
        if len({len(g) for g in per_robot}) != 1:
            raise ValueError("robots of the scene do not have the same geoms")
        self._parts: list[tuple[Any, np.ndarray]] = []  # (viser mesh handle, body ids)
        for k, g in enumerate(per_robot[0]):
            gid = int(g)
            rgba = geom_rgba(model, gid)
            mesh = geom_mesh(model, gid)
            if model.geom_group[gid] not in _VISIBLE_GROUPS or rgba[3] == 0 or mesh is None:
                continue
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, gid) or f"geom{k}"
            name = name.split("/", 1)[-1]
            bodies = np.array([model.geom_bodyid[g[k]] for g in per_robot])
            if name == "deck":
                colour = np.asarray(colours, np.uint8)
            else:
                colour = np.tile((rgba[:3] * 255).astype(np.uint8), (m, 1))
            vertices, faces = mesh
            handle = server.scene.add_batched_meshes_simple(
                f"{root}/{name}",
                self.scale * _to_body_frame(model, gid, vertices),
                faces,
                batched_wxyzs=np.tile([1.0, 0, 0, 0], (m, 1)),
                batched_positions=np.zeros((m, 3)),
                batched_colors=colour,
                lod="off",
                flat_shading=bool(model.geom_type[gid] in (_G.mjGEOM_BOX, _G.mjGEOM_MESH)),
            )
            self._parts.append((handle, bodies))

    def update(self, data: mujoco.MjData, offset=(0.0, 0.0, 0.0)) -> None:
        """Pose every part from ``data`` (after ``mj_kinematics``), positions minus
        ``offset``; call inside ``server.atomic()`` so a client applies all parts of a tick
        together."""
        offset = np.asarray(offset, dtype=float)
        s = self.scale
        anchor = data.xpos[self._chassis].copy()
        anchor[:, 2] = 0.0  # scaled about the floor: wheels stay on it
        base = (1.0 - s) * anchor - offset
        for handle, bodies in self._parts:
            handle.batched_positions = s * data.xpos[bodies] + base
            handle.batched_wxyzs = data.xquat[bodies]


class FormationScene:
    """The robots of ``view`` and the overlays of ``setup`` as viser nodes.

    Following the formation, the view's origin is its centroid: moving things are sent
    relative to it and the static ones (floor, path) hang under ``/world``, shifted by minus
    the centroid. Moving only a parent frame over children that move the other way would
    show them jumping apart on a slow client, which applies the two kinds of update in
    different frames; this way nothing that moves fast is summed on the client.

    ``links`` (e, 2): the network model's links (``Setup.links``, or a recording's), drawn
    while they are up (the ``network`` passed to :meth:`update`) instead of the graph's
    edges; None without a network model.
    """

    def __init__(
        self,
        server,
        setup: Setup,
        view: PoseScene,
        colours: np.ndarray,
        links: np.ndarray | None = None,
    ):
        self.server, self.setup = server, setup
        self.links = None if links is None else np.asarray(links, float).reshape(-1, 2).astype(int)
        sc, m = server.scene, setup.size
        self.trails = Trails(m, trail_seconds(setup))
        self._world = sc.add_frame("/world", show_axes=False)
        centre, half = scene_bounds(setup)
        cell = float(10 ** np.floor(np.log10(2.6 * half / 20)))
        # Infinite and fading with distance: a following view never reaches the edge.
        sc.add_grid(
            "/world/floor",
            position=(*centre, 0.0),
            cell_size=cell,
            section_size=5 * cell,
            infinite_grid=True,
            fade_distance=10 * half,
            plane_color=(235, 238, 242),
            plane_opacity=1.0,
        )
        path = reference_path(setup, 400)
        path3 = np.column_stack([path, np.full(len(path), 0.005)])
        sc.add_line_segments(
            "/world/path",
            np.stack([path3[:-1], path3[1:]], axis=1),
            colors=(120, 120, 120),
            thickness=2.0,
            thickness_units="screen",
        )
        radius, height = robot_extent(view.model, view.index)
        self.robot_scale = robot_scale(setup, radius)
        # Markers sized like the robots as drawn, so they grow with them on a large scene.
        size = self.robot_scale * radius  # drawn footprint radius [m]
        self._label_z = self.robot_scale * height + 0.5 * size
        self._arrow = 2.5 * size
        self._ref = sc.add_icosphere("/reference/point", radius=0.4 * size, color=(30, 30, 30))
        self._heading = sc.add_line_segments(
            "/reference/heading",
            np.zeros((1, 2, 3)),
            colors=(30, 30, 30),
            thickness=3.0,
            thickness_units="screen",
        )
        disc = trimesh.creation.cylinder(radius=1.2 * size, height=0.004, sections=32)
        self._slots = sc.add_batched_meshes_simple(
            "/slots",
            disc.vertices,
            disc.faces,
            batched_wxyzs=np.tile([1.0, 0, 0, 0], (m, 1)),
            batched_positions=np.zeros((m, 3)),
            batched_colors=colours,
            opacity=0.5,
            lod="off",
            cast_shadow=False,
        )
        self._robots = RobotMeshes(
            server, view.model, view.index, colours, root="/robots", scale=self.robot_scale
        )
        n_edges = len(setup.graph.edges if self.links is None else self.links)
        self._edges = sc.add_line_segments(
            "/graph",
            np.zeros((max(n_edges, 1), 2, 3)),
            colors=(60, 60, 60),
            thickness=2.0,
            thickness_units="screen",
            visible=n_edges > 0,
        )
        self._cross_half = 1.2 * size
        self._crosses = sc.add_line_segments(
            "/dropped",
            cross_segments(np.zeros((m, 2)), np.zeros(m, bool), self._cross_half, 0.0),
            colors=(230, 0, 0),
            thickness=4.0,
            thickness_units="screen",
        )
        self._dropped = np.zeros(m, bool)  # as the labels say
        k = self.trails.length - 1
        trail_colours = np.repeat(colours, k, axis=0)[:, None, :].repeat(2, axis=1)
        self._trail = sc.add_line_segments(
            "/trails",
            np.zeros((m * k, 2, 3)),
            colors=trail_colours,
            thickness=2.0,
            thickness_units="screen",
        )
        self._labels = [
            sc.add_label(
                f"/labels/{j}", f"robot {j}", font_screen_scale=0.8, anchor="bottom-center"
            )
            for j in range(m)
        ]

    def update(
        self,
        t: float,
        pose: np.ndarray,
        data: mujoco.MjData,
        *,
        origin: np.ndarray | None = None,
        labels: bool = True,
        recent: tuple[np.ndarray, np.ndarray] | None = None,
        network: NetworkState | None = None,
    ) -> np.ndarray:
        """Show robots posed in ``data`` and the overlays of ``pose`` (m, 3) at ``t``, all in
        one client-side update; returns the formation's centroid (2,).

        ``network``: the network now (links up, robots dropped out); None draws every
        link (or the graph's edges) and no robot as dropped.

        ``origin``: the world point (2,) at the view's origin; None follows the centroid.
        ``recent``: the recorded (times (k,), positions (k, m, 2)) of the last trail's
        length, to draw the trails from (a replay, whose time may jump) instead of from
        the poses shown so far."""
        ov = overlay(self.setup, t, pose)
        if recent is not None:
            self.trails.fill(*recent)
        else:
            self.trails.push(t, ov.positions)
        centre = ov.positions.mean(axis=0)
        o = centre if origin is None else np.asarray(origin, dtype=float)
        m = self.setup.size
        with self.server.atomic():
            self._world.position = (-o[0], -o[1], 0.0)
            self._robots.update(data, offset=(*o, 0.0))
            self._slots.batched_positions = np.column_stack([ov.slots - o, np.full(m, 0.006)])
            x, y = ov.reference[:2] - o
            th, s = ov.reference[2], self._arrow
            self._ref.position = (x, y, 0.1)
            self._heading.points = np.array(
                [[[x, y, 0.1], [x + s * np.cos(th), y + s * np.sin(th), 0.1]]]
            )
            if self.links is not None:
                if len(self.links):
                    active = None if network is None else network.link_active
                    self._edges.points = link_segments(
                        self.links, active, ov.positions - o, 0.15
                    ).astype(np.float32)
            elif len(ov.edges):
                edges = ov.edges - o
                self._edges.points = np.concatenate(
                    [edges, np.full(edges.shape[:2] + (1,), 0.15)], axis=2
                )
            dropped = np.zeros(m, bool) if network is None else ~network.robot_active
            if dropped.any() or self._dropped.any():  # nothing to move while none is out
                self._crosses.points = cross_segments(
                    ov.positions - o, dropped, self._cross_half, self._label_z
                ).astype(np.float32)
            for r in np.flatnonzero(dropped != self._dropped):
                self._labels[r].text = f"robot {r}" + (" (dropped out)" if dropped[r] else "")
            self._dropped = dropped
            self._trail.points = self._trail_segments(o)
            if labels:
                for j, label in enumerate(self._labels):
                    label.position = (*(ov.positions[j] - o), self._label_z)
        return centre

    def _trail_segments(self, origin: np.ndarray) -> np.ndarray:
        pts = self.trails.points() - origin  # (m, k, 2)
        m, k = pts.shape[:2]
        n = self.trails.length - 1
        seg = np.zeros((m, n, 2, 3))
        if k >= 2:
            seg[:, n - (k - 1) :, 0, :2] = pts[:, :-1]
            seg[:, n - (k - 1) :, 1, :2] = pts[:, 1:]
            # Unused segments collapse onto the oldest point: a fixed count keeps the
            # client's buffers the same size.
            seg[:, : n - (k - 1), :, :2] = pts[:, :1, None, :]
        elif k == 1:
            seg[:, :, :, :2] = pts[:, :1, None, :]
        seg[..., 2] = 0.01
        return seg.reshape(m * n, 2, 3).astype(np.float32)
