"""The plants' own configuration classes (light: importing this loads neither mujoco nor scipy).

Each plant is configured by one frozen ``*Cfg`` built by :func:`coopmj.scenario.build.build`
from a scenario; the plant reads nothing else of the scenario. The sections a scenario file
writes for a plant (``sensing.noise``, ``integrator``) are typed here too, by their owner,
and the scenario schema imports them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, Literal

import numpy as np

from ..control.delay import SOLVER_STEP_NODES
from ..fields import bound

__all__ = [
    "IdealPlantCfg",
    "InitialState",
    "IntegratorBackend",
    "IntegratorCfg",
    "IntegratorMethod",
    "MujocoPlantCfg",
    "NoiseCfg",
    "PlantCfg",
]

IntegratorMethod = Literal["DOP853", "RK45", "Radau", "BDF", "LSODA"]
"""The scipy ODE solvers the ideal plant can use."""

IntegratorBackend = Literal["compiled", "scipy"]
"""``compiled``: DOP853 in compiled code (:mod:`coopmj.plants.dop853`), scipy's tableau and
step control; ``scipy``: scipy's own solver object, stepped from Python (the reference)."""


@dataclass(kw_only=True)
class NoiseCfg:
    """Standard deviations of zero-mean Gaussian noise on what the controller measures
    (MuJoCo plant), drawn afresh every control period."""

    position: float = bound(0.0, ge=0.0)
    """Standard deviation on x, y [m]."""
    heading: float = bound(0.0, ge=0.0)
    """On theta [rad]."""
    velocity: float = bound(0.0, ge=0.0)
    """On v [m/s]."""
    yaw_rate: float = bound(0.0, ge=0.0)
    """On omega [rad/s]."""

    @property
    def active(self) -> bool:
        """Whether any of the deviations is non-zero."""
        return any((self.position, self.heading, self.velocity, self.yaw_rate))


@dataclass(kw_only=True)
class IntegratorCfg:
    """The ideal plant's ODE solver, an adaptive Runge-Kutta method of scipy's."""

    method: IntegratorMethod = "DOP853"
    backend: IntegratorBackend = "compiled"
    """``compiled``: DOP853 and the closed loop's right-hand side compiled (numba), with
    scipy's tableau and step control, so it takes the steps scipy's takes (DOP853 only);
    ``scipy``: scipy's solver stepped from Python, the reference (every method)."""
    rtol: float = bound(1e-9, gt=0.0, lt=1.0)
    atol: float = bound(1e-11, gt=0.0)


@dataclass(frozen=True, kw_only=True)
class InitialState:
    """The closed loop at t = 0, for m robots."""

    pose: np.ndarray
    """(m, 3) poses (x [m], y [m], theta [rad]), heading on the branch of theta_d(0)."""
    nu: np.ndarray
    """(m, 2) body velocities (v [m/s], omega [rad/s])."""
    a_hat: np.ndarray
    """(m, 2) the controller's initial estimates (m_hat [kg], I_hat [kg m^2])."""

    @property
    def size(self) -> int:
        return self.pose.shape[0]


@dataclass(frozen=True, kw_only=True)
class MujocoPlantCfg:
    """MJCF robots in MuJoCo, driven by wheel torques under a zero-order hold."""

    broadcasts_per_step: ClassVar[int] = 1
    """The controller's broadcasts the plant commits per step: one per control period
    (what the delay history interpolates between, :class:`coopmj.control.delay.MessageHistory`)."""

    mass: np.ndarray
    """(m,) true total masses [kg]: written into the compiled model, hidden from the controller."""
    inertia: np.ndarray
    """(m,) true yaw inertias about the axle midpoint [kg m^2], likewise hidden."""
    physics_dt: float
    """MuJoCo's time step [s]."""
    control_dt: float
    """Control period [s], a multiple of ``physics_dt``: torques are held over it."""
    torque_limit: float | None = None
    """Per-wheel motor torque limit [N m]; None: unlimited."""
    no_load_speed: float | None = None
    """The motors' no-load speed [rad/s] (needs ``torque_limit``): a DC motor's torque-speed
    line, the torque falling from the limit at rest to 0 at this wheel speed (back-EMF,
    beyond the paper); None: no speed limit, the torque is only clipped to the limit."""
    noise: NoiseCfg = field(default_factory=NoiseCfg)
    """Sensor noise on what the controller measures."""
    noise_seed: int = 0
    """Seed of the noise generator."""
    fused: bool = True
    """Run each control period as one compiled call when the controller allows it (a
    compiled law, no network model); False forces the step-by-step reference path."""
    pushes: tuple = ()
    """External pushes (:class:`.events.Push`), by control period; beyond the paper."""
    payloads: tuple = ()
    """Mass and inertia changes mid-run (:class:`.events.Payload`); beyond the paper."""
    compiled_physics: bool = True
    """With the fused period, run whole blocks of periods (up to the next time the plant
    is advanced to) in one compiled call that also steps MuJoCo, through its C API; False:
    one ``mj_step`` call from Python per period (the reference, which gives the same run)."""


@dataclass(frozen=True, kw_only=True)
class IdealPlantCfg:
    """The paper's reduced model (6), integrated with the continuous-time law."""

    broadcasts_per_step: ClassVar[int] = SOLVER_STEP_NODES
    """Three per solver step (its start, a third and two thirds, from the dense output)."""
    torque_limit: ClassVar[None] = None
    """The reduced model applies no torque limit."""

    mass: np.ndarray
    """(m,) true masses [kg], hidden from the controller."""
    inertia: np.ndarray
    """(m,) true yaw inertias [kg m^2], hidden from the controller."""
    wheel_radius: float
    """The robots' wheel radius R [m] (B_j of (6))."""
    half_axle: float
    """Their half axle L [m]."""
    integrator: IntegratorCfg = field(default_factory=IntegratorCfg)
    horizon: float
    """Time [s] the solver may integrate up to (the scenario's duration)."""
    max_step: float = np.inf
    """Longest solver step [s]: the shortest positive delay, so that every delayed value
    lies in the stored history (method of steps)."""


PlantCfg = MujocoPlantCfg | IdealPlantCfg
