"""The ideal plant's compiled integrator: scipy's DOP853 on the closed loop, run in the
kernels of :mod:`coopmj.kernels.ideal` a record interval per call.

It holds the solver's state between calls (time, step size, the last step's stages and
dense output) and the buffers the kernels work in; the controller's broadcast history,
with delays, is the controller's own (:class:`..control.delay.MessageHistory`), which the
kernels append to in place.
"""

from __future__ import annotations

import numpy as np

from ..control.reference import pack_reference
from ..kernels import ideal as k
from .base import LoopController, SimulationDiverged

__all__ = ["CompiledDop853"]


class CompiledDop853:
    """DOP853 with scipy's tableau and step control on y' of the closed loop (6), (18)-(19).

    Parameters
    ----------
    y0
        (7 m,) the closed loop's state at t = 0: poses, body velocities, estimates.
    controller
        The controller in the loop; its compiled law (``law``) and reference
        are what the kernels evaluate.
    params
        (m, 2) the true (mass, inertia).
    t_bound, rtol, atol, max_step
        As for ``scipy.integrate.DOP853``.
    """

    def __init__(
        self,
        y0: np.ndarray,
        controller: LoopController,
        params: np.ndarray,
        geometry: tuple[float, float],
        *,
        t_bound: float,
        rtol: float,
        atol: float,
        max_step: float,
    ):
        law = controller.law
        if law is None:
            raise ValueError(
                "integrator.backend: compiled needs a controller with the compiled law "
                "(this one evaluates its own); allowed otherwise: scipy"
            )
        if controller.creep is not None:
            raise ValueError(
                "controller.creep_adaptation estimates the MuJoCo plant's wheel creep: the "
                "compiled ideal plant does not integrate it (allowed otherwise: scipy)"
            )
        self._law = law
        self._ref = pack_reference(controller.trajectory)
        m = controller.size
        R, L = (np.full(m, float(x)) for x in geometry)
        self._model = np.column_stack([params, R, L]).astype(float)
        box = controller.estimate_bounds
        self._clip = bool(np.any(np.isfinite(box)))
        self._history = controller.history
        m = controller.size
        self._no_history = (
            np.empty(0),
            np.empty((0, m, 2), np.complex128),
            np.full(1, -1, np.int64),  # a count of -1: every broadcast received at once
            np.zeros(m),
            1.0,
            1,
        )
        n = y0.size
        self.y = np.array(y0, dtype=float)
        self._f, self._y_old = np.empty(n), np.empty(n)
        self._K, self._F = np.empty((16, n)), np.empty((7, n))
        self._tab = k.dop853_tableau()
        self._solver = np.zeros(k.SOLVER_WIDTH)
        s = self._solver
        s[k.T], s[k.T_BOUND], s[k.RTOL], s[k.ATOL], s[k.MAX_STEP] = (
            0.0,
            t_bound,
            rtol,
            atol,
            max_step,
        )
        k.start(s, self.y, self._f, self._K, self._loop())

    def _loop(self) -> k.IdealLoop:
        """The closed loop as the kernels take it (the history's buffers as they are now)."""
        h = self._history
        if h is None:
            hist = self._no_history
        else:
            times, values, count = h.buffers()
            hist = (times, values, count, h.delays, h.derivative_scale, h.step_nodes)
        return k.IdealLoop(self._model, self._clip, self._ref, hist, self._law)

    @property
    def t(self) -> float:
        """Time [s] the solver has reached (the end of its last step)."""
        return float(self._solver[k.T])

    @property
    def evaluations(self) -> int:
        """Right-hand side evaluations so far."""
        return int(self._solver[k.NFEV])

    def advance(self, t_end: float) -> np.ndarray:
        """Step until the solver reaches t_end; returns the state at t_end (from the dense
        output of the step holding it). Raises SimulationDiverged as the scipy path does."""
        out = np.empty_like(self.y)
        while True:
            status = k.advance(
                t_end,
                self._solver,
                self.y,
                self._f,
                self._y_old,
                self._K,
                self._F,
                self._tab,
                self._loop(),
                out,
            )
            if status != k.HISTORY_FULL:
                break
            assert self._history is not None
            self._history.make_room(self.t)
        if status == k.FINISHED:
            raise SimulationDiverged(
                f"ideal plant: solver stopped at t = {self.t:.6g} s before {t_end:.6g} s"
            )
        if status != k.OK:
            reason = k.TOO_SMALL_MESSAGE if status == k.TOO_SMALL_STEP else "non-finite state"
            raise SimulationDiverged(f"ideal plant diverged at t = {self.t:.6g} s: {reason}")
        return out
