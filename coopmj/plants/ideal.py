"""The paper's reduced model (6)-(7) as a plant: the "ideal" robots.

    x' = v cos(theta), y' = v sin(theta), theta' = omega
    m_j v' = (tau_r + tau_l) / R,   I_j omega' = L (tau_r - tau_l) / R

The controller runs in continuous time, as in the paper: robots, estimates a_hat and the
laws form one ODE integrated by an adaptive Runge-Kutta solver, DOP853 by default. Its
step control handles the fast first instants, where the law's gains are largest, and
then lengthens the step. By default the solver and the right-hand side run compiled
(:mod:`.dop853`: scipy's DOP853 tableau and step control, in numba); ``integrator.backend:
scipy`` steps scipy's own solver from Python on :meth:`IdealPlant._rhs`, the reference
(and the only way to the other methods). With communication delays the step is capped at the shortest
positive delay so that every delayed value lies in the stored history (method of steps).

With a projection box (``controller.estimate_bounds``) the solver integrates the projected
(19), whose rate stops at a bound. A Runge-Kutta step whose stages were taken inside the
box can still end slightly beyond it (the switch happens within the step), so the state's
estimates are clipped to the box wherever they are used: the controller is evaluated, and
a snapshot reports them, at the clipped values. The overshoot of the solver's own state is
at most one step's worth of (19) and never reaches the law or the record.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import integrate

from ..control.delay import SOLVER_STEP_NODES
from ..control.wheels import body_forces
from .base import LoopController, PlantMetrics, SimulationDiverged, Snapshot
from .config import IdealPlantCfg, InitialState
from .dop853 import CompiledDop853

__all__ = ["IdealPlant"]

_SOLVERS = {
    "DOP853": integrate.DOP853,
    "RK45": integrate.RK45,
    "Radau": integrate.Radau,
    "BDF": integrate.BDF,
    "LSODA": integrate.LSODA,
}


class IdealPlant:
    """m unicycles with the dynamics (6), true (m_j, I_j) known only here.

    Parameters
    ----------
    cfg
        True parameters, solver and tolerances, horizon and longest step.
    initial
        The closed loop's state at t = 0.
    controller
        The controller in the loop, evaluated in continuous time.
    """

    def __init__(self, cfg: IdealPlantCfg, initial: InitialState, controller: LoopController):
        self.cfg = cfg
        self.controller = controller
        if controller.history is not None and controller.history.step_nodes != SOLVER_STEP_NODES:
            raise ValueError(
                f"the ideal plant commits {SOLVER_STEP_NODES} broadcasts per step: build its "
                f"controller with delay_step_nodes={SOLVER_STEP_NODES}"
            )
        self._m = initial.size
        self._params = np.column_stack([cfg.mass, cfg.inertia])
        box = controller.estimate_bounds
        self._lo, self._hi = box[:, 0], box[:, 1]
        self._clip = bool(np.any(np.isfinite(box)))
        solver = cfg.integrator
        y0 = np.concatenate([initial.pose.ravel(), initial.nu.ravel(), initial.a_hat.ravel()])
        self._evaluations = 0
        self.extra_shapes: dict[str, tuple[int, ...]] = {}  # no plant-specific diagnostics
        tolerances = dict(
            t_bound=cfg.horizon, rtol=solver.rtol, atol=solver.atol, max_step=cfg.max_step
        )
        self._compiled: CompiledDop853 | None = None
        if solver.backend == "compiled":
            if solver.method != "DOP853":
                raise ValueError(
                    f"integrator.backend: compiled integrates DOP853 only (method is "
                    f"{solver.method}); allowed: scipy"
                )
            geometry = (cfg.wheel_radius, cfg.half_axle)
            self._compiled = CompiledDop853(y0, controller, self._params, geometry, **tolerances)
        else:
            self._solver = _SOLVERS[solver.method](self._rhs, 0.0, y0, **tolerances)
        self._t, self._y = 0.0, y0
        self._dense = None
        self._commit(0.0, y0)

    @property
    def evaluations(self) -> int:
        """Right-hand side evaluations so far (without delays the compiled path builds the
        dense output only for the steps that hold a requested time, so it counts fewer)."""
        if self._compiled is not None:
            return self._compiled.evaluations
        return self._evaluations

    @property
    def time(self) -> float:
        return self._t

    def _split(self, y: np.ndarray):
        """Poses, body velocities and the estimates clipped to the projection box (a copy
        when a bound is finite; see the module docstring)."""
        m = self._m
        a_hat = y[5 * m :].reshape(m, 2)
        if self._clip:
            a_hat = np.clip(a_hat, self._lo, self._hi)
        return y[: 3 * m].reshape(m, 3), y[3 * m : 5 * m].reshape(m, 2), a_hat

    def _rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """y' of the closed loop: (6) driven by the law's torques, and (19) (the compiled
        twin is :func:`coopmj.kernels.ideal.rhs`)."""
        self._evaluations += 1
        pose, nu, a_hat = self._split(y)
        out = self.controller.evaluate(t, pose, nu, a_hat)
        theta = pose[:, 2]
        pose_dot = np.column_stack([nu[:, 0] * np.cos(theta), nu[:, 0] * np.sin(theta), nu[:, 1]])
        nu_dot = body_forces(out.tau, self.cfg.wheel_radius, self.cfg.half_axle) / self._params
        return np.concatenate([pose_dot.ravel(), nu_dot.ravel(), out.a_hat_dot.ravel()])

    def _commit(self, t: float, y: np.ndarray) -> None:
        if self.controller.history is not None:
            pose, nu, a_hat = self._split(y)
            self.controller.commit(t, self.controller.evaluate(t, pose, nu, a_hat))

    def advance(self, t_end: float) -> None:
        if self._compiled is not None:
            self._y = self._compiled.advance(t_end)
            self._t = t_end
            return
        solver = self._solver
        while solver.t < t_end - 1e-12:
            if solver.status != "running":
                raise SimulationDiverged(
                    f"ideal plant: solver stopped at t = {solver.t:.6g} s before {t_end:.6g} s"
                )
            message = solver.step()
            if solver.status == "failed" or not np.all(np.isfinite(solver.y)):
                raise SimulationDiverged(
                    f"ideal plant diverged at t = {solver.t:.6g} s: {message or 'non-finite state'}"
                )
            self._dense = dense = solver.dense_output()
            if self.controller.history is not None:
                # Broadcasts inside the step, from its dense output (MessageHistory
                # interpolates each step's four with one degree-7 polynomial), as the
                # compiled path does.
                t_old, h = dense.t_old, dense.t - dense.t_old
                for k in range(1, SOLVER_STEP_NODES):
                    t_node = t_old + h * k / SOLVER_STEP_NODES
                    self._commit(t_node, dense(t_node))
            self._commit(solver.t, solver.y)
        if self._dense is not None and t_end < solver.t:
            self._y = self._dense(t_end)
        else:
            self._y = solver.y.copy()
        self._t = t_end

    def physics_view(self) -> tuple[Any, Any, Any] | None:
        """No MuJoCo model: displays pose a scene of their own."""
        return None

    def metrics(self) -> PlantMetrics:
        """Integrator diagnostics for metrics.json."""
        cfg = self.cfg.integrator
        return {
            "integrator": cfg.method,
            "rtol": cfg.rtol,
            "atol": cfg.atol,
            "rhs_evaluations": self.evaluations,
        }

    def snapshot(self) -> Snapshot:
        pose, nu, a_hat = (a.copy() for a in self._split(self._y))
        out = self.controller.evaluate(self._t, pose, nu, a_hat)
        return Snapshot(self._t, pose, nu, a_hat, out, out.tau, self._params)
