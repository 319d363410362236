"""What the renderer and the viewer draw besides the robots, computed from poses and a setup.

The desired slots are the reference position plus the formation offsets (world frame, as
in the paper's goal (22)); graph edges join the robots that communicate (with a network
model: the links up now, :func:`link_segments`); robots that dropped out are crossed out
(:func:`cross_segments`); trails are short ring buffers of recent positions. :class:`PoseScene` is a MuJoCo scene for display only,
posed from (m, 3) poses, for plants without a MuJoCo model and for replays.

Pure numpy apart from :class:`PoseScene`, which imports mujoco when it is built.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..plants.base import Plant
from ..scenario.build import Setup

__all__ = [
    "Overlay",
    "PoseScene",
    "Trails",
    "cross_segments",
    "display_scene",
    "link_segments",
    "overlay",
    "reference_path",
    "robot_scale",
    "scene_bounds",
    "trail_seconds",
]


@dataclass(frozen=True)
class Overlay:
    """Everything drawn on top of the robots at time ``t`` (positions in metres, xy)."""

    t: float
    positions: np.ndarray  # (m, 2) robot positions
    reference: np.ndarray  # (3,) x_d, y_d, theta_d
    slots: np.ndarray  # (m, 2) desired positions: reference + offsets
    edges: np.ndarray  # (E, 2, 2) segments between communicating robots


def overlay(setup: Setup, t: float, pose: np.ndarray, edges: np.ndarray | None = None) -> Overlay:
    """The overlay of robots at ``pose`` (m, 3) at time ``t``; ``edges`` (E, 2): the robot
    pairs to join (the links up now), by default the graph's edges."""
    reference = np.asarray(setup.trajectory.jet(float(t)).pose, dtype=float)
    xy = np.asarray(pose, dtype=float)[:, :2]
    edges = setup.graph.edges if edges is None else np.asarray(edges, int).reshape(-1, 2)
    return Overlay(
        float(t),
        xy,
        reference,
        reference[:2] + setup.offsets,
        np.stack([xy[edges[:, 0]], xy[edges[:, 1]]], axis=1),
    )


HIDDEN_Z = -1.0
"""Height [m] at which :func:`link_segments` and :func:`cross_segments` park what is not
drawn: collapsed to a point under the opaque floor, so that a fixed number of segments
keeps the client's buffers the same size."""


def link_segments(
    links: np.ndarray, active: np.ndarray | None, xy: np.ndarray, z: float
) -> np.ndarray:
    """(e, 2, 3) segments joining the robots of each link (e, 2) at positions ``xy`` (m, 2)
    at height ``z``; a link that is not ``active`` (e,) is parked out of sight
    (:data:`HIDDEN_Z`). ``active`` None: all drawn."""
    links = np.asarray(links, int).reshape(-1, 2)
    seg = np.zeros((len(links), 2, 3))
    seg[:, 0, :2], seg[:, 1, :2] = xy[links[:, 0]], xy[links[:, 1]]
    seg[..., 2] = z
    if active is not None:
        off = ~np.asarray(active, bool)
        seg[off, 1] = seg[off, 0]
        seg[off, :, 2] = HIDDEN_Z
    return seg


def cross_segments(xy: np.ndarray, crossed: np.ndarray, half: float, z: float) -> np.ndarray:
    """(2 m, 2, 3) the two strokes of an x of half width ``half`` over each robot at ``xy``
    (m, 2) that is ``crossed`` (m,), at height ``z``; the others' are parked out of sight
    (:data:`HIDDEN_Z`)."""
    xy = np.asarray(xy, dtype=float)
    m = len(xy)
    seg = np.zeros((m, 2, 2, 3))  # robot, stroke, end, xyz
    d = np.array([[[-1, -1], [1, 1]], [[-1, 1], [1, -1]]], dtype=float) * half
    seg[..., :2] = xy[:, None, None, :] + d[None]
    seg[..., 2] = z
    off = ~np.asarray(crossed, bool)
    seg[off] = seg[off][:, :, :1]
    seg[off, ..., 2] = HIDDEN_Z
    return seg.reshape(2 * m, 2, 3)


def reference_path(setup: Setup, samples: int = 600) -> np.ndarray:
    """(samples, 2) reference positions over the scenario's duration, or over one period of
    a periodic reference (circle, figure eight) when the run is longer: later laps would
    only be drawn on top of the first."""
    end = setup.scenario.duration
    rate = getattr(setup.trajectory, "rate", 0.0)
    if rate:
        end = min(end, 2 * np.pi / abs(rate))
    t = np.linspace(0.0, end, samples)
    return np.asarray(setup.trajectory.jet(t).pose)[:, :2]


def scene_bounds(setup: Setup) -> tuple[np.ndarray, float]:
    """Centre (2,) and half extent (m) of a square holding the reference path with the
    formation around it and the initial poses."""
    path = reference_path(setup, 300)
    reach = float(np.max(np.linalg.norm(setup.offsets, axis=1), initial=0.0))
    points = np.vstack([path - reach, path + reach, setup.pose0[:, :2]])
    lo, hi = points.min(axis=0), points.max(axis=0)
    return (lo + hi) / 2, float(max(np.max(hi - lo) / 2, 1.0))


def trail_seconds(setup: Setup) -> float:
    """Trail length: 5 s, at most a quarter of the run and half a turn of the reference (a
    fast circle would otherwise close its trail into a ring)."""
    t = np.linspace(0.0, setup.scenario.duration, 200)
    turn_rate = float(np.max(np.abs(setup.trajectory.jet(t).w1), initial=0.0))
    limit = np.pi / turn_rate if turn_rate > 1e-9 else np.inf
    return float(min(5.0, 0.25 * setup.scenario.duration, limit))


def robot_scale(setup: Setup, radius: float) -> float:
    """How much larger than life to draw robots of footprint ``radius`` (m) so that they
    can be seen on the whole scene: at least 2 % of the scene's width across (the paper's
    40 m circle makes 0.2 m robots specks), but never so large that neighbouring robots in
    their slots would overlap (at most a third of the closest slots' distance), and never
    smaller than life."""
    _centre, half = scene_bounds(setup)
    wanted = 0.02 * half  # radius: a diameter of 2 % of the width (2 * half)
    offsets = np.asarray(setup.offsets, dtype=float)
    if len(offsets) > 1:
        gaps = np.linalg.norm(offsets[:, None] - offsets[None], axis=2)
        closest = float(np.min(gaps[~np.eye(len(offsets), dtype=bool)]))
        wanted = min(wanted, closest / 6)  # two radii: a third of the distance
    return max(1.0, wanted / radius) if radius > 0 else 1.0


class Trails:
    """Positions of m robots over the last ``seconds``, at least ``seconds / (length - 1)``
    apart, at most ``length`` of them."""

    def __init__(self, m: int, seconds: float, length: int = 60):
        self.length = max(2, int(length))
        self.seconds = float(seconds)
        self.spacing = self.seconds / (self.length - 1)
        self._buf = np.zeros((m, self.length, 2))
        self._times = np.zeros(self.length)
        self.clear()

    def clear(self) -> None:
        self._count, self._head, self._last_t = 0, 0, -np.inf

    def push(self, t: float, xy: np.ndarray) -> None:
        """Add positions (m, 2) taken at ``t`` unless the last ones are too recent; a time
        going backwards (reset, replay seek) restarts the trails."""
        if t < self._last_t:
            self.clear()
        if t - self._last_t < self.spacing - 1e-12:
            return
        self._buf[:, self._head] = xy
        self._times[self._head] = t
        self._head = (self._head + 1) % self.length
        self._count = min(self._count + 1, self.length)
        self._last_t = t

    def fill(self, times: np.ndarray, xy: np.ndarray) -> None:
        """Start over from recorded positions ``xy`` (k, m, 2) at increasing ``times``
        (k,), e.g. a recording's samples up to the instant a replay shows: the sample at
        or before each of ``length`` instants ``spacing`` apart, ending at the last."""
        times, xy = np.asarray(times, dtype=float), np.asarray(xy, dtype=float)
        self.clear()
        if len(times) == 0:
            return
        grid = times[-1] - self.spacing * np.arange(self.length)[::-1]
        idx = np.searchsorted(times, grid + 1e-9, side="right") - 1
        idx = np.unique(idx[idx >= 0])
        k = len(idx)
        self._buf[:, :k] = np.swapaxes(xy[idx], 0, 1)
        self._times[:k] = times[idx]
        self._count, self._head, self._last_t = k, k % self.length, float(times[idx[-1]])

    def points(self) -> np.ndarray:
        """(m, k, 2) positions of the last ``seconds``, oldest first (k <= length)."""
        order = (self._head - self._count + np.arange(self._count)) % self.length
        order = order[self._times[order] >= self._last_t - self.seconds - 1e-9]
        return self._buf[:, order]


class PoseScene:
    """The setup's robots in a MuJoCo scene for display only: posed, never stepped.

    Built with :func:`coopmj.plants.scene.compose_scene` from the setup's masses and initial
    poses, or around an existing ``model`` (a MuJoCo plant's) whose state is mirrored, so
    that the plant's own ``MjData`` is never written by a consumer.
    """

    def __init__(self, setup: Setup, model=None, index=None):
        import mujoco

        from ..plants.scene import compose_scene, robot_spec

        self._mujoco = mujoco
        if model is None:
            try:
                model, index = compose_scene(
                    robot_spec(), setup.mass_true, setup.inertia_true, setup.pose0
                )
            except ValueError:  # values the robot model cannot hold: any robot will do
                m = setup.size
                model, index = compose_scene(
                    robot_spec(), np.full(m, 4.0), np.full(m, 0.08), setup.pose0
                )
        self.model, self.index = model, index
        self.data = mujoco.MjData(model)
        self._qpos = index.qpos_idx
        self._height = model.qpos0[index.qpos_adr + 2].copy()
        mujoco.mj_kinematics(model, self.data)

    def colour_decks(self, rgba: np.ndarray) -> None:
        """Paint robot j's top plate (geom ``robot{j}/deck``) with ``rgba[j]`` (floats 0-1),
        so that a robot, its slot and its trail share a colour. Visual only."""
        for j, colour in enumerate(np.asarray(rgba, dtype=float)):
            gid = self._mujoco.mj_name2id(
                self.model, self._mujoco.mjtObj.mjOBJ_GEOM, f"robot{j}/deck"
            )
            if gid >= 0:
                self.model.geom_rgba[gid] = colour

    def set_poses(self, pose: np.ndarray) -> None:
        """Place the robots at (m, 3) = (x, y, theta), upright on their wheels."""
        pose = np.asarray(pose, dtype=float)
        half = pose[:, 2] / 2
        q = np.column_stack(
            [
                pose[:, 0],
                pose[:, 1],
                self._height,
                np.cos(half),
                np.zeros_like(half),
                np.zeros_like(half),
                np.sin(half),
            ]
        )
        self.data.qpos[self._qpos] = q
        self._mujoco.mj_kinematics(self.model, self.data)

    def mirror(self, data) -> None:
        """Copy the full state (wheel angles, chassis tilt) of ``data`` of the same model."""
        self.data.qpos[:] = data.qpos
        self._mujoco.mj_kinematics(self.model, self.data)


def display_scene(setup: Setup, plant: Plant) -> tuple[PoseScene, Callable[[np.ndarray], None]]:
    """A display scene for ``plant`` and how to bring it up to date: a MuJoCo plant's full
    state is mirrored (wheel spin, tilt), other plants are posed from (m, 3) poses."""
    physics = plant.physics_view()
    if physics is not None:
        model, data, index = physics
        view = PoseScene(setup, model, index)
        return view, lambda pose: view.mirror(data)
    view = PoseScene(setup)
    return view, view.set_poses
