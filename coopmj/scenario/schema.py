"""The scenario vocabulary: typed configuration classes, one per YAML section.

Every field has a default where a sensible one exists and a docstring under it; ``bound``
metadata gives its allowed range. :mod:`coopmj.scenario.loader` turns YAML into these
classes and refuses anything else with the key path and what is allowed.
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, field
from typing import Literal


def bound(default=MISSING, *, gt=None, ge=None, lt=None, le=None, factory=None):
    """A dataclass field with an allowed range, checked by the loader."""
    meta = {"gt": gt, "ge": ge, "lt": lt, "le": le}
    if factory is not None:
        return field(default_factory=factory, metadata=meta)
    return field(default=default, metadata=meta)


@dataclass(kw_only=True)
class Spread:
    """A true parameter drawn per robot from the seed: U(nominal (1 - spread), nominal (1 + spread))."""

    nominal: float = bound(gt=0.0)
    spread: float = bound(0.0, ge=0.0, lt=1.0)


@dataclass(kw_only=True)
class InitialCfg:
    """Initial robot states, around each robot's slot at t = 0 unless ``poses`` is given."""

    position_spread: float = bound(0.1, ge=0.0)
    """Each robot starts at its slot plus U(-a, a) in x and in y [m]."""
    heading_spread: float = bound(0.0, ge=0.0, lt=3.14159)
    """Heading theta_d(0) plus U(-a, a) [rad]."""
    velocity: Literal["reference", "rest"] = "reference"
    """``reference``: moving with the reference at t = 0; ``rest``: standing still."""
    poses: list[list[float]] | None = None
    """Explicit [[x, y, theta], ...], one per robot; overrides the spreads."""


@dataclass(kw_only=True)
class RobotsCfg:
    count: int = bound(ge=2, le=10000)
    mass: Spread = field(default_factory=lambda: Spread(nominal=4.0, spread=0.5))
    """True total mass [kg], hidden from the controller."""
    inertia: Spread = field(default_factory=lambda: Spread(nominal=0.08, spread=0.5))
    """True yaw inertia about the axle midpoint [kg m^2], hidden from the controller."""
    initial: InitialCfg = field(default_factory=InitialCfg)
    torque_limit: float | None = bound(None, gt=0.0)
    """Per-wheel motor torque limit [N m] (MuJoCo plant); None: unlimited."""


@dataclass(kw_only=True)
class FormationCfg:
    shape: Literal["polygon", "line", "wedge", "custom"] = "polygon"
    radius: float = bound(1.0, gt=0.0)
    """polygon: circumradius; line and wedge: spacing between neighbouring robots [m]."""
    offsets: list[list[float]] | None = None
    """custom: [[x, y], ...] per robot, recentred to sum to zero."""


@dataclass(kw_only=True)
class GraphCfg:
    topology: Literal["ring", "line", "star", "complete", "custom"] = "ring"
    weight: float = bound(1.0, gt=0.0)
    """b_ij on every edge of a named topology."""
    edges: list[list[float]] | None = None
    """custom: [[i, j, weight], ...], undirected."""
    delays: float | list[float] = 0.0
    """Constant communication delay of each sender [s] (scalar or one per robot), Theorem 2."""


@dataclass(kw_only=True)
class TrajectoryCfg:
    type: Literal["circle", "figure8", "line"] = "circle"
    radius: float = bound(40.0, gt=0.0)
    """circle radius, or figure8 half-length [m]."""
    rate: float = 2.0
    """circle: theta_d' [rad/s] (negative: clockwise); figure8: rate of its parameter."""
    center: list[float] = field(default_factory=lambda: [0.0, 0.0])
    speed: float = bound(1.0, gt=0.0)
    """line: speed [m/s] (a line violates Assumption 2 and is refused)."""
    heading: float = 0.0
    """line: direction [rad]."""


@dataclass(kw_only=True)
class EstimatesCfg:
    mass: float = 1.0
    """Initial m_hat [kg]."""
    inertia: float = 0.01
    """Initial I_hat [kg m^2]."""


@dataclass(kw_only=True)
class ControllerCfg:
    law: Literal["paper", "corrected"] = "corrected"
    """Kinematic law (14) as printed, or with the -w1 z3 cancellation (math.md section 3)."""
    dynamics: Literal["adaptive", "kinematic"] = "adaptive"
    """``adaptive``: torques from (18)-(19); ``kinematic``: nu_d of (13)-(14) tracked by a
    fixed-gain inner loop F = -K e_nu on nominal parameters (the ablation)."""
    k: float = bound(1.0, gt=0.0)
    """k3 of phi_2 = -k3 w1 z3."""
    mu: float | list[float] = 1.0
    """Damping mu_j >= 0 per robot (scalar or list), sum > 0."""
    K: list[float] = field(default_factory=lambda: [20.0, 2.0])
    """Diagonal of K_j (velocity-error gain)."""
    gain_frame: Literal["body", "chained"] = "body"
    """K on body velocity errors (default) or on chained ones as printed (stiff, slow)."""
    Gamma: list[float] = field(default_factory=lambda: [5.0, 0.5])
    """Diagonal of Gamma_j (adaptation gain)."""
    initial_estimates: EstimatesCfg = field(default_factory=EstimatesCfg)
    adapt: bool = True


@dataclass(kw_only=True)
class NoiseCfg:
    """Standard deviations of zero-mean Gaussian noise on what the controller measures."""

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
class SensingCfg:
    """What the controller measures (MuJoCo plant): the true state plus ``noise``, drawn
    afresh every control step from a generator seeded by the scenario's seed."""

    noise: NoiseCfg = field(default_factory=NoiseCfg)


@dataclass(kw_only=True)
class IntegratorCfg:
    """The ideal plant's ODE solver (scipy), an explicit adaptive Runge-Kutta method."""

    method: Literal["DOP853", "RK45", "Radau", "BDF", "LSODA"] = "DOP853"
    rtol: float = bound(1e-9, gt=0.0, lt=1.0)
    atol: float = bound(1e-11, gt=0.0)


@dataclass(kw_only=True)
class ExpectCfg:
    """Pass criteria: max over t >= ``after`` of each error stays below its bound."""

    after: float = bound(ge=0.0)
    formation_error_below: float | None = bound(None, gt=0.0)
    centroid_error_below: float | None = bound(None, gt=0.0)
    heading_error_below: float | None = bound(None, gt=0.0)  # the heading spread, eq. (23)


@dataclass(kw_only=True)
class Scenario:
    name: str
    seed: int = bound(0, ge=0)
    plant: Literal["ideal", "mujoco"] = "ideal"
    duration: float = bound(gt=0.0)
    """Simulated time [s]."""
    control_dt: float = bound(0.01, gt=0.0)
    """Control period [s] (MuJoCo: a multiple of physics_dt); the ideal plant runs the law in
    continuous time and records at this period."""
    physics_dt: float = bound(0.002, gt=0.0)
    """MuJoCo physics step [s]."""
    record_dt: float | None = bound(None, gt=0.0)
    """Period of the recorded time series [s]; default max(control_dt, 0.02)."""
    robots: RobotsCfg
    formation: FormationCfg = field(default_factory=FormationCfg)
    graph: GraphCfg = field(default_factory=GraphCfg)
    trajectory: TrajectoryCfg = field(default_factory=TrajectoryCfg)
    controller: ControllerCfg = field(default_factory=ControllerCfg)
    sensing: SensingCfg = field(default_factory=SensingCfg)
    integrator: IntegratorCfg = field(default_factory=IntegratorCfg)
    expect: ExpectCfg | None = None
