"""The controller's configuration: gains and options of laws (13)-(14), (18)-(19), (20)-(21).

:class:`ControllerCfg` is both what :class:`~coopmj.control.controller.CooperativeController`
is built from and the ``controller:`` section of a scenario file (the schema imports it),
so each concept has one name. Importing it loads nothing beyond numpy.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ..fields import bound

__all__ = [
    "GainFrame",
    "KinematicLaw",
    "CommandLimitsCfg",
    "ControllerCfg",
    "CreepAdaptationCfg",
    "Dynamics",
    "EstimateBoundsCfg",
    "EstimatesCfg",
]

KinematicLaw = Literal["paper", "corrected"]
"""``paper``: (14) as printed; ``corrected``: eta2 with the backstepping term -w1 z3 that
cancels the cross term w1 z2 z3 left in V' (docs/math.md section 3, erratum to Lemma 3)."""

GainFrame = Literal["body", "chained"]
"""Where K of (18) acts: ``chained``, on the chained velocity error u - eta = P e_nu, as
printed (-P^T K P e_nu); ``body``, on e_nu itself (-K e_nu). Theorem 1's proof holds for
both (docs/math.md section 4)."""

Dynamics = Literal["adaptive", "kinematic"]
"""``adaptive``: torques from (18)-(19); ``kinematic``: the ablation without them."""


@dataclass(kw_only=True)
class EstimatesCfg:
    """Initial estimates a_hat_j(0), the same for every robot."""

    mass: float = 1.0
    """Initial m_hat [kg]."""
    inertia: float = 0.01
    """Initial I_hat [kg m^2]."""


@dataclass(kw_only=True)
class CommandLimitsCfg:
    """Soft bounds on the desired body velocity nu_d = (v_d, omega_d) (beyond the paper;
    the identity below 0.8 of each bound, docs/command_limits.md)."""

    speed: float = bound(gt=0.0)
    """Bound on |v_d| [m/s]."""
    rate: float = bound(gt=0.0)
    """Bound on |omega_d| [rad/s]."""


@dataclass(kw_only=True)
class EstimateBoundsCfg:
    """The box [lo, hi] that projection keeps a_hat_j in, the same for every robot (beyond
    the paper: docs/robust_adaptation.md). It must contain the true (effective) parameters
    for the proof of Theorem 1 to go through."""

    mass: list[float]
    """[lo, hi] of m_hat [kg], 0 < lo < hi."""
    inertia: list[float]
    """[lo, hi] of I_hat [kg m^2], 0 < lo < hi."""


@dataclass(kw_only=True)
class CreepAdaptationCfg:
    """Adaptive rejection of a lateral wheel creep (beyond the paper; docs/creep.md): each
    robot estimates theta_j in a creep d_j = w1 theta_j of its q3 channel, adapted by
    theta_hat' = gain w1 (z3 + k3 w1 z2) and projected onto [-limit, limit]."""

    gain: float = bound(gt=0.0)
    """Adaptation gain gamma_c > 0 [1/s]."""
    limit: float = bound(gt=0.0)
    """|theta_hat_j| <= limit [m] (projection; the true theta must lie inside)."""


@dataclass(kw_only=True)
class ControllerCfg:
    """Gains and options of the cooperative controller (``mu`` scalar or one per robot; K and
    Gamma are the diagonals of K_j and Gamma_j, the same for every robot)."""

    law: KinematicLaw = "corrected"
    """Kinematic law (14) as printed (``paper``), or with the -w1 z3 cancellation of the
    erratum to Lemma 3 (``corrected``; docs/math.md)."""
    dynamics: Dynamics = "adaptive"
    """``adaptive``: torques from (18)-(19); ``kinematic``: nu_d of (13)-(14) tracked by a
    fixed-gain inner loop F = -K e_nu on nominal parameters (the ablation)."""
    k: float = bound(1.0, gt=0.0)
    """k_3 > 0 of phi_2 = -k_3 w1 z3 (the YAML key is ``k``)."""
    mu: float | list[float] = 1.0
    """Damping mu_j >= 0 towards the reference per robot (scalar or list), sum > 0. A scenario's
    default depends on its plant: ideal 1, mujoco 0.1 (coopmj.scenario.schema.PLANT_DEFAULTS).
    Per robot: :meth:`mu_for`."""
    K: list[float] = field(default_factory=lambda: [20.0, 2.0])
    """Diagonal of K_j (velocity-error gain). A scenario's default depends on its plant: ideal
    (20, 2), mujoco (10, 1) (coopmj.scenario.schema.PLANT_DEFAULTS)."""
    gain_frame: GainFrame = "body"
    """K on body velocity errors (default) or on chained ones as printed (stiff, slow)."""
    Gamma: list[float] = field(default_factory=lambda: [5.0, 0.5])
    """Diagonal of Gamma_j (adaptation gain of (19))."""
    initial_estimates: EstimatesCfg = field(default_factory=EstimatesCfg)
    adapt: bool = True
    """False freezes a_hat at its initial value (the non-adaptive ablation)."""
    command_limits: CommandLimitsCfg | None = None
    """Soft limits on nu_d (beyond the paper); None: nu_d = P^-1 eta exactly, as in (18)."""
    estimate_bounds: EstimateBoundsCfg | None = None
    """Projection of (19) onto a box (beyond the paper); null: the paper's unprojected law."""
    adapt_when_saturated: bool | Literal["directional"] = True
    """False stops (19) for a robot while one of its wheels is at the torque limit
    (conditional integration, beyond the paper); ``directional`` stops only the components
    of (19) that would drive a saturated wheel further into its limit (directional
    conditional integration); true: the paper's law, which keeps adapting. No effect
    without a known torque limit (docs/robust_adaptation.md)."""
    creep_adaptation: CreepAdaptationCfg | None = None
    """Estimate and cancel a lateral wheel creep in the kinematic law (beyond the paper,
    MuJoCo plant only; docs/creep.md); null: the paper's law (13)-(14) exactly."""

    def mu_for(self, m: int) -> np.ndarray:
        """(m,) mu_j of (13)-(14): the scalar or the list of :attr:`mu`, one per robot."""
        return np.broadcast_to(np.asarray(self.mu, dtype=float), (m,)).copy()
