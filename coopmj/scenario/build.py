"""From a validated scenario to the objects a run needs: graph, reference, offsets, the
hidden true parameters and the initial states, all drawn from the scenario's seed."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..control.controller import ControllerParams
from ..control.graph import Graph, make_graph
from ..control.reference import Circle, Figure8, Line, Trajectory
from .schema import FormationCfg, Scenario, TrajectoryCfg

__all__ = ["Setup", "build", "formation_offsets", "make_trajectory"]


@dataclass(frozen=True)
class Setup:
    """Everything a plant and the runner need for one scenario."""

    scenario: Scenario
    graph: Graph
    trajectory: Trajectory
    offsets: np.ndarray  # (m, 2), sum zero
    mass_true: np.ndarray  # (m,) hidden from the controller
    inertia_true: np.ndarray  # (m,) hidden from the controller
    pose0: np.ndarray  # (m, 3)
    nu0: np.ndarray  # (m, 2)
    a_hat0: np.ndarray  # (m, 2)
    delays: np.ndarray  # (m,)
    params: ControllerParams

    @property
    def size(self) -> int:
        return self.graph.size


def make_trajectory(cfg: TrajectoryCfg) -> Trajectory:
    if cfg.type == "circle":
        return Circle(cfg.radius, cfg.rate, tuple(cfg.center))
    if cfg.type == "figure8":
        return Figure8(cfg.radius, cfg.rate, tuple(cfg.center))
    return Line(cfg.speed, cfg.heading, tuple(cfg.center))


def formation_offsets(cfg: FormationCfg, count: int) -> np.ndarray:
    """Offsets p_j of the desired pattern, recentred so that sum_j p_j = 0."""
    j = np.arange(count)
    if cfg.shape == "polygon":
        angle = 2 * np.pi * j / count
        p = cfg.radius * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    elif cfg.shape == "line":
        p = np.stack([cfg.radius * j, np.zeros(count)], axis=1)
    elif cfg.shape == "wedge":
        # Robot 0 at the apex, the others alternately on the two arms, 60 degrees apart.
        rank = (j + 1) // 2
        side = np.where(j % 2 == 1, 1.0, -1.0)
        p = cfg.radius * np.stack(
            [-rank * np.cos(np.pi / 6), side * rank * np.sin(np.pi / 6)], axis=1
        )
    else:
        p = np.asarray(cfg.offsets, dtype=float)
    return p - p.mean(axis=0)


def build(s: Scenario) -> Setup:
    """Draw the true parameters and initial states from ``s.seed`` (always in the same order,
    so a seed fixes the whole run)."""
    m = s.robots.count
    rng = np.random.default_rng(s.seed)

    def draw(cfg):
        return cfg.nominal * (1 + cfg.spread * rng.uniform(-1, 1, m))

    mass, inertia = draw(s.robots.mass), draw(s.robots.inertia)
    graph = make_graph(s.graph.topology, m, s.graph.weight, s.graph.edges)
    trajectory = make_trajectory(s.trajectory)
    offsets = formation_offsets(s.formation, m)
    jet = trajectory.jet(0.0)
    init = s.robots.initial
    position_noise = rng.uniform(-1, 1, (m, 2)) * init.position_spread
    heading_noise = rng.uniform(-1, 1, m) * init.heading_spread
    if init.poses is not None:
        pose0 = np.asarray(init.poses, dtype=float)
        # Controllers need a continuous heading: start on the branch nearest theta_d(0).
        pose0[:, 2] = jet.pose[2] + np.angle(np.exp(1j * (pose0[:, 2] - jet.pose[2])))
    else:
        pose0 = np.column_stack(
            [
                jet.pose[0] + offsets[:, 0] + position_noise[:, 0],
                jet.pose[1] + offsets[:, 1] + position_noise[:, 1],
                jet.pose[2] + heading_noise,
            ]
        )
    if init.velocity == "reference":
        nu0 = np.tile([float(jet.speed), float(jet.w1)], (m, 1))
    else:
        nu0 = np.zeros((m, 2))
    est = s.controller.initial_estimates
    a_hat0 = np.tile([est.mass, est.inertia], (m, 1))
    mu = np.broadcast_to(np.asarray(s.controller.mu, dtype=float), (m,)).copy()
    delays = np.broadcast_to(np.asarray(s.graph.delays, dtype=float), (m,)).copy()
    c = s.controller
    params = ControllerParams(
        law=c.law,
        k3=c.k,
        mu=mu,
        K=np.asarray(c.K, float),
        Gamma=np.asarray(c.Gamma, float),
        adapt=c.adapt,
        gain_frame=c.gain_frame,
        dynamics=c.dynamics,
    )
    return Setup(s, graph, trajectory, offsets, mass, inertia, pose0, nu0, a_hat0, delays, params)
