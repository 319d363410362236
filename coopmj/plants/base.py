"""The interface every plant offers the runner, viewer and renderer.

A plant owns the closed loop: it holds the controller's own state (the estimates a_hat and
the broadcast history) next to the physics, because how the two are advanced together is
the plant's business (one ODE for the ideal model, zero-order hold over physics steps for
MuJoCo). Consumers only call :meth:`Plant.advance` and read :class:`Snapshot` objects.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, TypedDict

import numpy as np

from ..control.controller import ControlOutput

if TYPE_CHECKING:
    from ..control.config import CreepAdaptationCfg
    from ..control.delay import MessageHistory
    from ..control.network import Network
    from ..control.reference import Trajectory
    from ..kernels.records import Law

__all__ = ["LoopController", "Plant", "PlantMetrics", "Samples", "SimulationDiverged", "Snapshot"]


class SimulationDiverged(RuntimeError):
    """The simulation cannot go on (non-finite state, solver failure, physics warning)."""


@dataclass(slots=True)
class Snapshot:
    """The closed loop at time t, as the runner records it: a value of its own (its arrays
    do not change when the plant advances), taken once per recorded sample. Not frozen,
    because a frozen dataclass costs four times as much to create."""

    t: float
    pose: np.ndarray  # (m, 3) true poses, continuous heading
    nu: np.ndarray  # (m, 2) true body velocities (v, omega)
    a_hat: np.ndarray  # (m, 2) the controller's estimates (m_hat, I_hat)
    control: ControlOutput  # the controller evaluated at t on what it measures
    tau: np.ndarray  # (m, 2) torques applied to the wheels from t on: the law's, after any limit
    params_true: np.ndarray  # (m, 2) (m, I) as the reduced model (6) sees them
    extras: dict[str, np.ndarray] = field(default_factory=dict)  # plant-specific diagnostics


@dataclass(slots=True)
class Samples:
    """Consecutive snapshots stacked, for a plant that takes them in compiled code: the
    fields of :class:`Snapshot` with a leading sample axis (``t`` is (n,)), except
    ``params_true``, the same (m, 2) for all."""

    t: np.ndarray
    pose: np.ndarray
    nu: np.ndarray
    a_hat: np.ndarray
    control: ControlOutput  # values (n, m, WIDTH), broadcast (n, m, 2)
    tau: np.ndarray
    params_true: np.ndarray
    extras: dict[str, np.ndarray] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.t)


class PlantMetrics(TypedDict, total=False):
    """The keys a plant's :meth:`Plant.metrics` adds at the end of ``metrics.json``: each
    plant sets its own group, so every key is optional."""

    # the MuJoCo plant: physics honesty
    torque_limit: float | None  # [N m]; None: unlimited
    no_load_speed: float | None  # [rad/s] the motors' speed limit; None: none
    torque_saturation_fraction: float  # of control periods with a clipped wheel
    torque_saturation_fraction_wheels: float  # of wheel-periods clipped
    wheel_slip_peak: float  # [m/s]
    wheel_slip_threshold: float  # [m/s]
    traction_exceeded_fraction: float  # of control periods with slip over the threshold
    traction_exceeded: bool
    chassis_floor_contact: bool
    physics_dt: float  # [s]
    control_dt: float  # [s]
    # the MuJoCo plant with a network model (docs/network.md): control.network.NetworkMetrics
    network_messages_sent: float  # messages put on directed links that are up
    network_message_loss_fraction: float  # of those sent
    network_message_age_mean: float  # [s] of the messages the law combines, per instant and link
    network_message_age_max: float  # [s]
    network_link_uptime_fraction: float  # mean over links of the fraction of periods up
    robots_active_final: float  # robots without a fault at the end
    # the ideal plant: integrator diagnostics
    integrator: str
    rtol: float
    atol: float
    rhs_evaluations: int


class LoopController(Protocol):
    """What a plant uses of the controller in its loop, and nothing else
    (:class:`coopmj.control.controller.CooperativeController` is one). The controller
    does not see the plant: what it must know of the robots and the motors (wheel radius,
    half axle, torque limit) it is told when it is built."""

    law: Law | None
    """The law's constants, which the plant's compiled loop evaluates itself
    (:mod:`coopmj.kernels.law`); None: the plant calls :meth:`evaluate` every period."""
    trajectory: Trajectory
    """The reference, which the compiled loop evaluates."""
    history: MessageHistory | None
    """The delayed broadcasts of laws (20)-(21), which the plant commits and the compiled
    loop reads (None: every broadcast received at once)."""
    network: Network | None
    """The network model, whose state the plant records (None: the paper's links)."""
    estimate_bounds: np.ndarray
    """(2, 2) the projection box of (19), to which the plant clips the estimates it
    integrates."""
    torque_limit: float | None
    """The torque limit the law knows, which must be the motors' own."""
    creep: CreepAdaptationCfg | None
    """The creep estimate's configuration (docs/creep.md), None without it."""

    @property
    def size(self) -> int:
        """The number of robots."""
        ...

    def evaluate(
        self, t: float, pose: np.ndarray, nu: np.ndarray, a_hat: np.ndarray
    ) -> ControlOutput:
        """The law at time t on the measured poses (m, 3), velocities (m, 2) and the
        estimates (m, 2)."""
        ...

    def commit(self, t: float, output: ControlOutput) -> None:
        """Accept the evaluation at t (store its broadcasts, move the creep estimate on)."""
        ...

    def apply_faults(self, values: np.ndarray, nu: np.ndarray) -> None:
        """The network model's faults on an evaluation's outputs, in place."""
        ...

    def creep_estimate(self, t: float) -> np.ndarray:
        """theta_hat (m,) at t."""
        ...


class Plant(Protocol):
    """A closed loop of robots and the controller: everything the drive loop
    (:func:`coopmj.sim.loop.drive`), the recorder and the displays use of a plant."""

    extra_shapes: dict[str, tuple[int, ...]]
    """Per-sample shapes of the plant-specific diagnostics in :attr:`Snapshot.extras`
    (empty when the plant has none)."""

    @property
    def time(self) -> float:
        """Simulated time [s] of the current state."""
        ...

    def advance(self, t_end: float) -> None:
        """Run the closed loop up to ``t_end``; raise :class:`SimulationDiverged` on failure,
        a non-finite state among them (the runner records snapshots unchecked)."""
        ...

    def snapshot(self) -> Snapshot:
        """The state at :attr:`time`."""
        ...

    def metrics(self) -> PlantMetrics:
        """Plant-specific entries of ``metrics.json`` (physics honesty, solver statistics)."""
        ...

    def physics_view(self) -> tuple[Any, Any, Any] | None:
        """The plant's ``(MjModel, MjData, SceneIndex)`` for a display to mirror (read only),
        or None when the plant has no MuJoCo model (the ideal plant)."""
        ...
