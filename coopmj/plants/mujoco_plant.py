"""MuJoCo physics in the loop: robots driven by wheel torques, state read from ``MjData``.

Every ``control_dt`` the controller reads the robots' poses (continuous heading) and body
velocities (optionally with Gaussian sensor noise), computes wheel torques through
Bbar^-1, and those torques, clipped to the motor limit, are held over the physics steps of
the control period (zero-order hold). The estimates a_hat follow (19) with the same hold.
The true masses and inertias exist only inside the compiled model.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..control.controller import ControlOutput, CooperativeController
from ..scenario.build import Setup
from ._compiled import clip_torques, floor_contacts_into, read_robots
from .base import SimulationDiverged, Snapshot
from .scene import compose_scene, effective_parameters, read_states, settle

__all__ = ["MujocoPlant", "SLIP_THRESHOLD"]

SLIP_THRESHOLD = 0.02
"""Wheel slip [m/s] above which traction counts as exceeded (rolling creep is ~1 mm/s)."""


class MujocoPlant:
    """m MJCF robots in one MuJoCo model with the cooperative controller in the loop."""

    def __init__(self, setup: Setup, controller: CooperativeController):
        s = setup.scenario
        m = setup.size
        self.setup, self.controller = setup, controller
        self.model, self.index = compose_scene(setup.mass_true, setup.inertia_true, setup.pose0)
        self.model.opt.timestep = s.physics_dt
        self.data = mujoco.MjData(self.model)
        settle(self.model, self.data)
        self._set_velocity(setup.nu0)
        mujoco.mj_forward(self.model, self.data)
        # Per-robot diagnostics recorded with every sample (see snapshot()).
        self.extra_shapes = {"wheel_slip": (m, 2), "saturated": (m, 2), "floor_contact": (m,)}
        # What the reduced model (6) sees: wheel spin inertia adds to mass and inertia.
        m_eff, i_eff = effective_parameters(self.model, self.index)
        self._params = np.column_stack([m_eff, i_eff])
        self._substeps = int(round(s.control_dt / s.physics_dt))
        self._dt = s.control_dt
        self._limit = s.robots.torque_limit
        self._noise = s.sensing.noise
        self._rng = np.random.default_rng([s.seed, 1])
        self._k = 0  # control steps taken; time = k * control_dt, no drift
        self.a_hat = setup.a_hat0.copy()
        pose, _ = read_states(self.model, self.data, self.index)
        # Continuous heading on the branch of the initial pose (near theta_d(0)).
        self._theta = setup.pose0[:, 2] + np.angle(np.exp(1j * (pose[:, 2] - setup.pose0[:, 2])))
        self._raw_theta = pose[:, 2].copy()
        self._pose, self._nu, self._slip = np.empty((m, 3)), np.empty((m, 2)), np.empty((m, 2))
        self._read_args = (self.index.qpos_adr, self.index.qvel_adr, self.index.wheel_qvel_adr,
                           np.ascontiguousarray(self.index.wheel_y, dtype=float),
                           float(self.index.geometry.wheel_radius))
        self._read()
        idx = self.index
        self._contact_args = (idx.floor_geom, idx.geom_role, idx.geom_robot,
                              self.model.body_jntadr[self.model.geom_bodyid].astype(np.int64),
                              float(idx.geometry.wheel_radius), float(idx.geometry.tread_half_width))
        self._contact = np.zeros(m, dtype=bool)  # since the last snapshot
        self._contact_ever = np.zeros(m, dtype=bool)
        self._check_contacts()
        self._cached: tuple | None = None
        self._tau = np.zeros((m, 2))
        self._saturated_steps = 0
        self._saturated_wheel_steps = 0
        self._slip_peak = 0.0
        self._slip_over_steps = 0
        self._warnings0 = self._warning_counts()

    @property
    def time(self) -> float:
        return self._k * self._dt

    def _set_velocity(self, nu: np.ndarray) -> None:
        idx, d = self.index, self.data
        theta = read_states(self.model, d, idx)[0][:, 2]
        v, w = nu[:, 0], nu[:, 1]
        qv = idx.qvel_idx
        d.qvel[qv[:, 0]] = v * np.cos(theta)
        d.qvel[qv[:, 1]] = v * np.sin(theta)
        d.qvel[qv[:, 5]] = w
        R, L = idx.geometry.wheel_radius, idx.geometry.half_axle
        d.qvel[idx.wheel_qvel_adr[:, 0]] = (v + w * L) / R
        d.qvel[idx.wheel_qvel_adr[:, 1]] = (v - w * L) / R

    def _warning_counts(self) -> np.ndarray:
        return self.data.warning.number.copy()

    def _read(self) -> float:
        """Refresh poses (continuous heading), body velocities and wheel slip from MjData;
        returns the peak slip, NaN if the state is not finite."""
        qpos_adr, qvel_adr, wheel_adr, wheel_y, R = self._read_args
        return read_robots(self.data.qpos, self.data.qvel, qpos_adr, qvel_adr, wheel_adr, wheel_y,
                           R, self._raw_theta, self._theta, self._pose, self._nu, self._slip)

    def _check_contacts(self) -> None:
        """Chassis or wheel-hub contact with the floor, checked after every control step."""
        d = self.data
        floor, role, robot, joint, R, tread = self._contact_args
        floor_contacts_into(d.ncon, d.contact.geom, d.contact.pos, floor, role, robot, joint,
                            d.xaxis, d.xanchor, R, tread, self._contact)

    def _measure(self, pose: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self._noise
        if not (n.position or n.heading or n.velocity or n.yaw_rate):
            return pose, nu
        m = len(pose)
        pose = pose + self._rng.normal(size=(m, 3)) * [n.position, n.position, n.heading]
        nu = nu + self._rng.normal(size=(m, 2)) * [n.velocity, n.yaw_rate]
        return pose, nu

    def _control(self) -> tuple[ControlOutput, np.ndarray, np.ndarray]:
        """The controller at the current control instant (evaluated once per instant)."""
        if self._cached is not None and self._cached[0] == self._k:
            return self._cached[1], self._cached[2], self._cached[3]
        pose, nu = self._pose, self._nu
        out = self.controller.evaluate(self.time, *self._measure(pose, nu), self.a_hat)
        self._cached = (self._k, out, pose, nu)
        return out, pose, nu

    def advance(self, t_end: float) -> None:
        model, data, actuators = self.model, self.data, self.index.actuator_id
        limit = self._limit
        while self.time < t_end - 1e-9:
            out, _, _ = self._control()
            self.controller.commit(self.time, out)
            tau = out.tau
            if limit is not None:
                clipped = np.empty_like(tau)
                hits = clip_torques(tau, limit, clipped)
                if hits:
                    self._saturated_steps += 1
                    self._saturated_wheel_steps += hits
                tau = clipped
            self._tau = tau
            data.ctrl[actuators] = tau
            mujoco.mj_step(model, data, nstep=self._substeps)
            self.a_hat = self.a_hat + self._dt * out.a_hat_dot
            self._k += 1
            peak = self._read()
            self._check_contacts()
            if not peak <= self._slip_peak:  # a new peak, or NaN: look closer
                if peak != peak:
                    self._unstable("non-finite state")
                self._slip_peak = peak
            if peak > SLIP_THRESHOLD:
                self._slip_over_steps += 1
        # MuJoCo's warning counters, once per call: a warning means it has already reset or
        # clamped something, so the run must stop (the counters say which).
        if np.any(data.warning.number > self._warnings0):
            self._unstable("")

    def _unstable(self, reason: str) -> None:
        warned = np.flatnonzero(self.data.warning.number > self._warnings0)
        names = [mujoco.mjtWarning(i).name for i in warned]
        raise SimulationDiverged(f"MuJoCo physics went unstable at t = {self.time:.4g} s: "
                                 f"{', '.join(names) or reason}")

    def snapshot(self) -> Snapshot:
        out, pose, nu = self._control()
        extras = {
            "wheel_slip": self._slip.copy(),
            "saturated": (np.abs(self._tau) >= self._limit) if self._limit is not None
            else np.zeros_like(self._tau, dtype=bool),
            "floor_contact": self._contact.copy(),
        }
        self._contact_ever |= self._contact
        self._contact[:] = False
        return Snapshot(self.time, pose.copy(), nu.copy(), self.a_hat.copy(), out, self._tau.copy(),
                        self._params, extras)

    def metrics(self, arrays: dict[str, np.ndarray]) -> dict:
        """Physics honesty: torque limits, traction, chassis contacts."""
        steps = max(self._k, 1)
        wheels = steps * 2 * self.setup.size
        return {
            "torque_limit": self._limit,
            "torque_saturation_fraction": self._saturated_steps / steps,
            "torque_saturation_fraction_wheels": self._saturated_wheel_steps / wheels,
            "wheel_slip_peak": self._slip_peak,
            "wheel_slip_threshold": SLIP_THRESHOLD,
            "traction_exceeded_fraction": self._slip_over_steps / steps,
            "traction_exceeded": self._slip_over_steps > 0,
            "chassis_floor_contact": bool((self._contact_ever | self._contact).any()),
            "physics_dt": self.model.opt.timestep,
            "control_dt": self._dt,
        }
