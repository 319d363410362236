"""The scenario vocabulary: typed configuration classes, one per YAML section.

Every field has a default where a sensible one exists and a docstring under it; ``bound``
metadata gives its allowed range. :mod:`coopmj.scenario.loader` turns YAML into these
classes and refuses anything else with the key path and what is allowed.

A few defaults depend on the plant: the class defaults are the paper's (its 40 m circle at
2 rad/s, b = mu = 1, K = (20, 2), no torque limit), which suit the ideal plant; for
``plant: mujoco`` the loader first fills the keys a file does not give from
:data:`PLANT_DEFAULTS`, values sized for the MJCF robot. Their docstrings say so.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from ..control.config import ControllerCfg, EstimateBoundsCfg, EstimatesCfg
from ..control.graph import Topology
from ..control.reference import TrajectoryKind
from ..fields import bound
from ..plants.config import IntegratorCfg, NoiseCfg

PlantKind = Literal["ideal", "mujoco"]
"""``ideal``: the paper's reduced model (:mod:`coopmj.plants.ideal`); ``mujoco``: MJCF robots
in MuJoCo (:mod:`coopmj.plants.mujoco_plant`)."""

PLANT_DEFAULTS: dict[PlantKind, dict[str, Any]] = {
    "ideal": {},
    # The main job's operating point (scenarios/mujoco_circle.yaml), sized for the MJCF robot
    # of 2-6 kg on wheels of R = 0.05 m with friction 1: a 4 m circle at 1 m/s, lowered gains
    # and a torque limit near the traction of the lightest robot. With the paper's defaults a
    # MuJoCo run went unstable within 0.05 s (the 40 m circle at 2 rad/s is 80 m/s, with
    # 16 g of centripetal acceleration against wheels that hold 1 g).
    "mujoco": {
        "trajectory.radius": 4.0,
        "trajectory.rate": 0.25,
        "graph.weight": 0.1,
        "controller.mu": 0.1,
        "controller.K": [10.0, 1.0],
        "robots.torque_limit": 0.5,
    },
}
"""Per plant, key path -> default applied by :func:`coopmj.scenario.loader.load_scenario` for
every key the file (with its overrides) does not give, before typing; the class defaults
hold for the keys not listed. A resolved ``scenario.yaml`` holds the values used."""

FormationShape = Literal["polygon", "line", "wedge", "custom"]
"""The formation patterns :func:`coopmj.scenario.build.formation_offsets` draws."""

__all__ = [
    "ControllerCfg",
    "DisturbanceCfg",
    "EstimateBoundsCfg",
    "EstimatesCfg",
    "ExpectCfg",
    "FaultCfg",
    "FormationCfg",
    "GilbertElliottCfg",
    "FormationShape",
    "GraphCfg",
    "InitialCfg",
    "IntegratorCfg",
    "LinkFailureCfg",
    "NoiseCfg",
    "PLANT_DEFAULTS",
    "PayloadCfg",
    "PlantKind",
    "RobotsCfg",
    "Scenario",
    "SensingCfg",
    "Spread",
    "SwitchCfg",
    "TrajectoryCfg",
]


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
    """Per-wheel motor torque limit [N m] (MuJoCo plant); None: unlimited. Default by plant:
    ideal None, mujoco 0.5 (:data:`PLANT_DEFAULTS`)."""
    no_load_speed: float | None = bound(None, gt=0.0)
    """The motors' no-load wheel speed [rad/s] (MuJoCo plant, needs ``torque_limit``, the
    stall torque): the torque available falls linearly with the wheel speed, to 0 at this
    speed (a DC motor's back-EMF under a bounded drive voltage, beyond the paper,
    docs/motor_speed_limit.md). None: no speed limit, only the torque clip."""


@dataclass(kw_only=True)
class FormationCfg:
    shape: FormationShape = "polygon"
    radius: float = bound(1.0, gt=0.0)
    """polygon: circumradius; line and wedge: spacing between neighbouring robots [m]."""
    offsets: list[list[float]] | None = None
    """custom: [[x, y], ...] per robot, recentred to sum to zero."""


@dataclass(kw_only=True)
class GilbertElliottCfg:
    """Bursty packet loss: one two-state chain per directed link, stepped per message;
    no loss in the good state."""

    p_good_to_bad: float = bound(ge=0.0, le=1.0)
    """Probability per message of going from the good state to the bad one."""
    p_bad_to_good: float = bound(gt=0.0, le=1.0)
    """Probability per message of going back to the good state."""
    loss_in_bad: float = bound(ge=0.0, le=1.0)
    """Probability that a message is lost in the bad state."""


@dataclass(kw_only=True)
class SwitchCfg:
    """One entry of a switching schedule: the links up from ``at`` on."""

    at: float = bound(ge=0.0)
    """From when [s] (the first control instant at or after it)."""
    edges: list[list[float]] = field(default_factory=list)
    """[[i, j], ...] the links up from then on, weight graph.weight (or the base graph's
    weight for its own links); may include links not in the base graph."""


@dataclass(kw_only=True)
class LinkFailureCfg:
    """Random link failures: an up link fails at rate ``link_failure_rate`` and stays down
    ``dwell`` seconds (both directions)."""

    link_failure_rate: float = bound(gt=0.0)
    """lambda [1/s] per link."""
    dwell: float = bound(gt=0.0)
    """How long a failed link stays down [s]."""


@dataclass(kw_only=True)
class FaultCfg:
    """A robot dropping out (MuJoCo plant, beyond the paper; docs/network.md)."""

    robot: int = bound(ge=0)
    at: float = bound(ge=0.0)
    """When [s] (the first control instant at or after it)."""
    kind: Literal["stop_broadcasting", "stop_moving", "remove"]
    """``stop_broadcasting``: its messages stop; ``stop_moving``: zero wheel torque (it
    still broadcasts); ``remove``: its links go down and its torque is zero."""


@dataclass(kw_only=True)
class GraphCfg:
    topology: Topology = "ring"
    weight: float = bound(1.0, gt=0.0)
    """b_ij on every edge of a named topology. Default by plant: ideal 1, mujoco 0.1
    (:data:`PLANT_DEFAULTS`)."""
    edges: list[list[float]] | None = None
    """custom: [[i, j, weight], ...], undirected."""
    delays: float | list[float] | list[list[float]] = 0.0
    """Constant communication delay of each sender [s] (scalar or one per robot), Theorem 2;
    or per link [[i, j, delay], ...] (both directions; unlisted links 0; MuJoCo plant, the
    network model of docs/network.md)."""
    jitter: float = bound(0.0, ge=0.0)
    """Extra delay per message, uniform in [0, jitter] [s] (MuJoCo plant, network model)."""
    packet_loss: float | GilbertElliottCfg = bound(0.0, ge=0.0, lt=1.0)
    """Probability that a message is lost, or Gilbert-Elliott bursts (network model)."""
    switching: list[SwitchCfg] | LinkFailureCfg | None = None
    """A schedule [{at, edges}, ...] of the links up, or random link failures (network
    model)."""
    max_age: float | None = bound(None, gt=0.0)
    """A receiver drops a neighbour whose newest message is older than this [s]; None:
    it holds the last value for ever (network model)."""


@dataclass(kw_only=True)
class TrajectoryCfg:
    type: TrajectoryKind = "circle"
    radius: float = bound(40.0, gt=0.0)
    """circle radius, or figure8 half-length [m]. Default by plant: ideal 40 (the paper's),
    mujoco 4 (:data:`PLANT_DEFAULTS`)."""
    rate: float = 2.0
    """circle: theta_d' [rad/s] (negative: clockwise); figure8: rate of its parameter.
    Default by plant: ideal 2 (the paper's), mujoco 0.25 (:data:`PLANT_DEFAULTS`)."""
    center: list[float] = field(default_factory=lambda: [0.0, 0.0])
    speed: float = bound(1.0, gt=0.0)
    """line: speed [m/s] (a line violates Assumption 2 and is refused)."""
    heading: float = 0.0
    """line: direction [rad]."""


@dataclass(kw_only=True)
class SensingCfg:
    """What the controller measures (MuJoCo plant): the true state plus ``noise``, drawn
    afresh every control step from a generator seeded by the scenario's seed."""

    noise: NoiseCfg = field(default_factory=NoiseCfg)


@dataclass(kw_only=True)
class DisturbanceCfg:
    """An external push on one robot (MuJoCo plant), beyond the paper: a constant force and
    yaw torque at the chassis' centre of mass (the axle midpoint) over ``[at, at +
    duration)``, through MuJoCo's ``xfrc_applied``. Pushes that overlap add up."""

    robot: int = bound(ge=0)
    at: float = bound(ge=0.0)
    """Start [s]; applied from the first control period that starts at or after it."""
    duration: float = bound(gt=0.0)
    """How long the push lasts [s] (whole control periods, at least one)."""
    force: list[float] = field(default_factory=lambda: [0.0, 0.0])
    """[fx, fy] in the world frame [N]."""
    torque: float = 0.0
    """Yaw torque tz [N m]."""


@dataclass(kw_only=True)
class PayloadCfg:
    """A mass change of one robot mid-run (MuJoCo plant), beyond the paper: ``mass`` kg
    (negative: dropped) and ``inertia`` kg m^2 of yaw inertia added at the chassis' centre
    of mass, in the compiled model itself, which MuJoCo's own ``mj_setConst`` then
    re-derives from. The controller is not told: its estimates must follow."""

    robot: int = bound(ge=0)
    at: float = bound(ge=0.0)
    """When [s]; from the first control period that starts at or after it."""
    mass: float = 0.0
    """Added mass dm [kg]."""
    inertia: float = 0.0
    """Added yaw inertia dI [kg m^2] about the axle midpoint."""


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
    plant: PlantKind = "ideal"
    """Which plant runs; it also chooses the defaults of the keys in :data:`PLANT_DEFAULTS`."""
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
    disturbances: list[DisturbanceCfg] = field(default_factory=list)
    """Pushes on the robots (MuJoCo plant), beyond the paper."""
    payload: list[PayloadCfg] = field(default_factory=list)
    """Mass and inertia changes mid-run (MuJoCo plant), beyond the paper."""
    faults: list[FaultCfg] = field(default_factory=list)
    """Robots dropping out (MuJoCo plant, network model), beyond the paper."""
    expect: ExpectCfg | None = None
