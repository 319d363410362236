"""From a validated scenario to the objects a run is made of: graph, reference, offsets, the
plant's own configuration (with the hidden true parameters) and the initial state, all
drawn from the scenario's seed.

This is the one place that reads the scenario on behalf of the other layers: the
controller is built from :attr:`Setup.controller` and the plant from :attr:`Setup.plant`
(:mod:`coopmj.sim.loop`), and neither reads the scenario itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..control.config import ControllerCfg
from ..control.graph import Graph, make_graph
from ..control.network import NetworkSpec
from ..control.reference import Circle, Figure8, Line, Trajectory
from ..plants.config import IdealPlantCfg, InitialState, MujocoPlantCfg, PlantCfg
from .errors import ScenarioError
from .network import network_spec
from .schema import FormationCfg, Scenario, TrajectoryCfg

if TYPE_CHECKING:
    from ..plants.scene import RobotGeometry

__all__ = ["Setup", "build", "formation_offsets", "make_trajectory"]


@dataclass(frozen=True)
class Setup:
    """Everything the controller, the plant and the runner need for one scenario."""

    scenario: Scenario
    """The validated scenario (names, duration, expect: what the runner reports against)."""
    graph: Graph
    trajectory: Trajectory
    offsets: np.ndarray
    """(m, 2) formation offsets p_j, summing to zero."""
    geometry: RobotGeometry
    """The robots' wheel radius R and half axle L, the only robot constants the controller
    knows."""
    controller: ControllerCfg
    delays: np.ndarray
    """(m,) constant per-sender communication delays [s] (Theorem 2); zeros with a network
    model, which carries the delays itself."""
    plant: PlantCfg
    """The plant's own configuration, with the true parameters hidden from the controller."""
    initial: InitialState
    network: NetworkSpec | None = None
    """The network model (docs/network.md; MuJoCo plant), None: the paper's communication."""

    @property
    def links(self) -> np.ndarray | None:
        """(e, 2) the network model's links (i, j), i < j; None without a network model."""
        return None if self.network is None else self.network.links

    @property
    def size(self) -> int:
        return self.graph.size

    @property
    def mass_true(self) -> np.ndarray:
        """(m,) true masses [kg] (for reports; the controller never sees them)."""
        return self.plant.mass

    @property
    def inertia_true(self) -> np.ndarray:
        """(m,) true yaw inertias [kg m^2] (for reports)."""
        return self.plant.inertia

    @property
    def pose0(self) -> np.ndarray:
        return self.initial.pose


def make_trajectory(cfg: TrajectoryCfg) -> Trajectory:
    """The reference of a ``trajectory:`` section (``center`` is checked to be [x, y])."""
    center = (float(cfg.center[0]), float(cfg.center[1]))
    if cfg.type == "circle":
        return Circle(cfg.radius, cfg.rate, center)
    if cfg.type == "figure8":
        return Figure8(cfg.radius, cfg.rate, center)
    return Line(cfg.speed, cfg.heading, center)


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
    """The objects a run is made of, for a validated scenario.

    The true parameters and initial states are drawn from ``s.seed``, always in the same
    order, so a seed fixes the whole run.

    Parameters
    ----------
    s
        A scenario from :func:`coopmj.scenario.load_scenario`.

    Returns
    -------
    Setup
        Graph, reference, offsets, controller configuration, the plant's own configuration
        (holding the hidden true parameters) and the initial state.

    Raises
    ------
    ScenarioError
        On the MuJoCo plant, a drawn mass or inertia that does not exceed what the robot's
        wheels and casters already carry (the chassis takes the rest).
    """
    m = s.robots.count
    rng = np.random.default_rng(s.seed)

    def draw(cfg):
        return cfg.nominal * (1 + cfg.spread * rng.uniform(-1, 1, m))

    mass, inertia = draw(s.robots.mass), draw(s.robots.inertia)
    if s.plant == "mujoco":
        _check_physical(s, mass, inertia)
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
    network = network_spec(s, graph)
    delays = (
        np.zeros(m)
        if network is not None
        else np.broadcast_to(np.asarray(s.graph.delays, dtype=float), (m,)).copy()
    )
    # The ideal plant is the reduced model of the same robot: R and L from the same MJCF.
    geometry = _robot_geometry()
    return Setup(
        scenario=s,
        graph=graph,
        trajectory=trajectory,
        offsets=offsets,
        geometry=geometry,
        controller=s.controller,
        delays=delays,
        plant=plant_cfg(s, mass, inertia, delays, geometry),
        initial=InitialState(pose=pose0, nu=nu0, a_hat=a_hat0),
        network=network,
    )


def plant_cfg(
    s: Scenario, mass: np.ndarray, inertia: np.ndarray, delays: np.ndarray, geometry: RobotGeometry
) -> MujocoPlantCfg | IdealPlantCfg:
    """The configuration of the scenario's plant, with the drawn true parameters."""
    if s.plant == "mujoco":
        return MujocoPlantCfg(
            mass=mass,
            inertia=inertia,
            physics_dt=s.physics_dt,
            control_dt=s.control_dt,
            torque_limit=s.robots.torque_limit,
            no_load_speed=s.robots.no_load_speed,
            noise=s.sensing.noise,
            # A stream of its own: noise never shifts the draws of the true parameters.
            noise_seed=s.seed,
            **_events(s),
        )
    positive = delays[delays > 0]
    return IdealPlantCfg(
        mass=mass,
        inertia=inertia,
        wheel_radius=float(geometry.wheel_radius),
        half_axle=float(geometry.half_axle),
        integrator=s.integrator,
        horizon=s.duration,
        max_step=float(positive.min()) if positive.size else np.inf,
    )


def _events(s: Scenario) -> dict:
    """The scenario's pushes and payload changes in control periods (MuJoCo plant)."""
    from ..plants.events import Payload, Push, period_of

    dt = s.control_dt
    pushes = []
    for d in s.disturbances:
        start = period_of(d.at, dt)
        stop = max(start + 1, period_of(d.at + d.duration, dt))
        pushes.append(Push(d.robot, start, stop, (d.force[0], d.force[1]), d.torque))
    payloads = tuple(Payload(p.robot, period_of(p.at, dt), p.mass, p.inertia) for p in s.payload)
    return {"pushes": tuple(pushes), "payloads": payloads}


def _check_physical(s: Scenario, mass: np.ndarray, inertia: np.ndarray) -> None:
    """Every drawn mass and inertia exceeds the wheels' and casters' of the MJCF robot (the
    scene would refuse it later, after minutes for a large scene)."""
    from ..plants.scene import parts_mass_and_yaw_inertia

    parts = parts_mass_and_yaw_inertia()
    for key, drawn, own, unit in zip(
        ("mass", "inertia"), (mass, inertia), parts, ("kg", "kg m^2"), strict=True
    ):
        j = int(np.argmin(drawn))
        if not drawn[j] > own + 1e-6:
            spread = getattr(s.robots, key)
            raise ScenarioError(
                f"robots.{key}",
                f"robot {j} draws {drawn[j]:.4g} {unit} (nominal {spread.nominal:g}, spread "
                f"{spread.spread:g}, seed {s.seed}); allowed with plant: mujoco: above the "
                f"wheels' and casters' {own:.4g} {unit}",
            )
        # Payload changes add up: each robot must stay above its parts' at every instant.
        total = drawn.copy()
        for k, p in sorted(enumerate(s.payload), key=lambda kp: kp[1].at):
            total[p.robot] += getattr(p, key)
            if not total[p.robot] > own + 1e-6:
                raise ScenarioError(
                    f"payload[{k}].{key}",
                    f"leaves robot {p.robot} {total[p.robot]:.4g} {unit} at t = {p.at:g} s; "
                    f"allowed: a total above the wheels' and casters' {own:.4g} {unit}",
                )


def _robot_geometry() -> RobotGeometry:
    from ..plants.scene import robot_geometry  # loads mujoco: only when a run is built

    return robot_geometry()
