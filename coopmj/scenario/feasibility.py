"""Can the robots follow the reference at all? Torque and traction its motion needs.

Warnings, not refusals: a scenario may ask for more than the robots can give on purpose
(to watch saturation), but a new user should hear before the run that it does. Only the
MuJoCo plant has limits: the ideal plant is the paper's reduced model (6), whose wheels
neither slip nor saturate.

Every robot follows a translated copy of the reference (the offsets p_j are constant in
the world frame), so each needs the reference's own speed v_d, tangential acceleration
a_t = v_d', turn rate w1 = theta_d' and its rate w1', sampled over the duration. Against

- **the torque limit**: model (6), m v' = (tau_r + tau_l) / R and I w' = L (tau_r - tau_l) / R,
  gives per wheel tau_{r,l} = R/2 (m a_t +- I w1' / L), with the effective m and I (the
  wheels' spin inertia included) of the heaviest robot the scenario can draw,
  nominal (1 + spread). A uniform circle (a_t = w1' = 0) needs no torque in this model,
  whatever its speed.
- **traction**: the floor pushes each wheel with (m a_t +- I w1' / L) / 2 along it and
  m v_d w1 / 2 across it (centripetal; the casters are frictionless and carry no load), and
  the normal load is m g / 2, so each wheel needs
  sqrt((a_t +- (I / m) w1' / L)^2 + (v_d w1)^2) <= mu g, with m, I the rigid body's (spin
  inertia is reacted by the motor, not the floor) at the worst ratio I_max / m_min.

R, L, the wheels' spin inertia, the wheel-floor friction coefficient mu (MuJoCo's pair
rule: the geom of higher priority, else the larger of the two) and g are read from the
shipped MJCF, compiled for one robot, so a change of the model changes the check.
Transients (initial offsets, the feedback's own torques) are not part of it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..control.reference import check_times
from .build import make_trajectory
from .schema import Scenario

__all__ = ["RobotLimits", "feasibility_warnings", "robot_limits"]


@dataclass(frozen=True)
class RobotLimits:
    """What bounds the robots of a scenario, from its mass and inertia ranges and the MJCF."""

    mass_eff: float
    """Largest effective mass m + (I_wr + I_wl) / R^2 [kg]."""
    inertia_eff: float
    """Largest effective yaw inertia I + (I_wr + I_wl) L^2 / R^2 [kg m^2]."""
    inertia_per_mass: float
    """Largest I / m of the rigid body, I_max / m_min [m^2]."""
    wheel_radius: float
    """R [m]."""
    half_axle: float
    """L [m]."""
    friction: float
    """Sliding friction coefficient of the wheel-floor contact."""
    gravity: float
    """g [m/s^2]."""


def robot_limits(s: Scenario) -> RobotLimits:
    """The bounds of :class:`RobotLimits` for ``s``'s robots, from the compiled MJCF.

    Loads MuJoCo and compiles the arena with one robot at the upper mass and inertia."""
    from ..plants.scene import compose_scene, effective_parameters, robot_spec

    def extremes(cfg) -> tuple[float, float]:
        return cfg.nominal * (1 - cfg.spread), cfg.nominal * (1 + cfg.spread)

    m_lo, m_hi = extremes(s.robots.mass)
    i_lo, i_hi = extremes(s.robots.inertia)
    model, index = compose_scene(robot_spec(), np.array([m_hi]), np.array([i_hi]), np.zeros((1, 3)))
    m_eff, i_eff = effective_parameters(model, index)
    geo = index.geometry
    return RobotLimits(
        mass_eff=float(m_eff[0]),
        inertia_eff=float(i_eff[0]),
        inertia_per_mass=i_hi / m_lo,
        wheel_radius=geo.wheel_radius,
        half_axle=geo.half_axle,
        friction=min(_pair_friction(model, int(w), index.floor_geom) for w in index.wheel_geom[0]),
        gravity=float(-model.opt.gravity[2]),
    )


def _pair_friction(model, geom: int, floor: int) -> float:
    """Sliding friction MuJoCo uses for the contact of ``geom`` with ``floor``: an explicit
    <pair>'s if one names them, else the higher-priority geom's, else the larger one."""
    for k in range(model.npair):
        if {int(model.pair_geom1[k]), int(model.pair_geom2[k])} == {geom, floor}:
            return float(model.pair_friction[k, 0])
    pa, pb = model.geom_priority[geom], model.geom_priority[floor]
    if pa != pb:
        return float(model.geom_friction[geom if pa > pb else floor, 0])
    return float(max(model.geom_friction[geom, 0], model.geom_friction[floor, 0]))


def feasibility_warnings(s: Scenario, limits: RobotLimits | None = None) -> list[str]:
    """One-line warnings (no prefix) for what ``s``'s reference needs beyond the robots'
    torque limit or traction (module docstring: the formulas); empty when it is feasible or
    the plant is ideal.

    ``limits`` defaults to :func:`robot_limits` of ``s`` (which compiles one robot)."""
    if s.plant != "mujoco":
        return []
    lim = robot_limits(s) if limits is None else limits
    traj = make_trajectory(s.trajectory)
    t = check_times(traj, s.duration)
    jet = traj.jet(t)
    d = traj.derivatives(t)
    v = np.asarray(jet.speed, dtype=float) + 0.0 * t
    w1 = np.asarray(jet.w1, dtype=float) + 0.0 * t
    w1_dot = np.asarray(jet.w1_dot, dtype=float) + 0.0 * t
    # v_d' = (x' x'' + y' y'') / |v| along the direction of travel.
    a_t = np.sign(v) * (d[1, 0] * d[2, 0] + d[1, 1] * d[2, 1]) / np.maximum(np.abs(v), 1e-12)
    a_c = v * w1
    R, L = lim.wheel_radius, lim.half_axle
    warnings = []

    # Per wheel the larger of the two signs: |a| + |b| = max(|a + b|, |a - b|).
    longitudinal = np.abs(a_t) + lim.inertia_per_mass * np.abs(w1_dot) / L
    need = np.hypot(longitudinal, a_c)
    k = int(np.argmax(need))
    hold = lim.friction * lim.gravity
    if need[k] > hold:
        warnings.append(
            f"traction: following the reference needs a wheel-floor friction coefficient of "
            f"{need[k] / lim.gravity:.3g} at t = {t[k]:.3g} s (v_d = {_num(abs(v[k]))} m/s, "
            f"w1 = {_num(w1[k])} rad/s: centripetal v_d w1 = {_num(abs(a_c[k]))} m/s^2, "
            f"tangential {_num(abs(a_t[k]))} m/s^2) but the MJCF's is {lim.friction:g} "
            f"(mu g = {hold:.3g} m/s^2): the wheels will slide"
        )

    limit = s.robots.torque_limit
    if limit is not None:
        tau = R / 2 * (lim.mass_eff * np.abs(a_t) + lim.inertia_eff * np.abs(w1_dot) / L)
        k = int(np.argmax(tau))
        if tau[k] > limit:
            warnings.append(
                f"torque: following the reference needs {tau[k]:.3g} N m per wheel at "
                f"t = {t[k]:.3g} s, R/2 (m a_t + I |w1'| / L) with m = {lim.mass_eff:.3g} kg, "
                f"I = {lim.inertia_eff:.3g} kg m^2 (a_t = {_num(abs(a_t[k]))} m/s^2, "
                f"w1' = {_num(abs(w1_dot[k]))} rad/s^2), above robots.torque_limit = {limit:g} N m"
            )
    return warnings


def _num(x: float) -> str:
    """A sampled value for a message: round-off of a zero (a circle's a_t) printed as 0."""
    return "0" if abs(x) < 1e-9 else f"{x:.3g}"
