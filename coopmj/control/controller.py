"""The decentralised adaptive cooperative controller: laws (13)-(14) or (20)-(21) under
(18)-(19), evaluated for all robots at once by the kernels of :mod:`coopmj.kernels.law`.

Each robot uses only its own pose and body velocity, the broadcasts s_i = (z1_i + Delta_i,
z2_i) of its neighbours (current, or ``delays[i]`` seconds old), the reference and its own
estimate a_hat_j. It never sees the true mass or inertia.

Law (18) needs nu_d' and so eta' = d/dt eta, which depends on the robots' velocities and on
w1', w1'', w2'. It is computed exactly by a complex-step (forward-mode) derivative: every
input x is lifted to x + i h x', with x' its known time derivative (q' from the velocities,
q_d' = (w1, w2, w1 q_d2), ...), and the law is evaluated once in complex arithmetic; the
imaginary part over h is the derivative to machine precision, because the law is a
polynomial in its inputs. A neighbour's broadcast carries its own derivative in the same
way, so eta' uses the neighbours' (delayed) velocities, as Theorem 2 requires. Nothing is
differenced over past samples.
"""

from __future__ import annotations

import math
from functools import cached_property

import numpy as np

from ..kernels.layout import A_HAT_DOT, COLUMNS, TAU, WIDTH
from ..kernels.records import ADAPT_AT_LIMIT, DIRECTIONAL_AT_LIMIT, STOP_AT_LIMIT, Law
from .config import ControllerCfg
from .delay import MessageHistory
from .graph import Graph
from .network import Network, NetworkSpec
from .reference import Trajectory
from .wheels import velocity_loop, wheel_torques

__all__ = ["ControlOutput", "CooperativeController"]

_H = 1e-30  # complex-step size: no subtractive cancellation, so it can be tiny


def _column(name: str, doc: str) -> property:
    a, b = COLUMNS[name]
    index = a if b == a + 1 else slice(a, b)
    return property(lambda self: self.values[..., index], doc=doc)  # also stacked samples


class ControlOutput:
    """One evaluation of the controller for all m robots.

    All real outputs live in one (m, 23) array, columns :mod:`coopmj.kernels.layout` (one allocation per
    control step, which matters with a few robots); the named fields are views into it."""

    __slots__ = ("values", "broadcast")

    def __init__(self, values: np.ndarray, broadcast: np.ndarray):
        self.values = values
        self.broadcast = broadcast  # (m, 2) complex: s_j + i h s_j', what robot j sends

    tau = _column("tau", "(m, 2) wheel torques (right, left) [N m]")
    a_hat_dot = _column("a_hat_dot", "(m, 2) update law (19)")
    force = _column("force", "(m, 2) Bbar tau = (forward force [N], yaw torque [N m])")
    z = _column("z", "(m, 3) tracking errors (9)")
    z_dot = _column("z_dot", "(m, 3) their exact time derivative")
    delta = _column("delta", "(m,) Delta_j")
    eta = _column("eta", "(m, 2) kinematic law (13)-(14) / (20)-(21)")
    eta_dot = _column("eta_dot", "(m, 2) its exact time derivative")
    nu_d = _column("nu_d", "(m, 2) desired body velocity P^-1 eta (soft-limited if set)")
    nu_d_dot = _column("nu_d_dot", "(m, 2) its exact time derivative")
    e_nu = _column("e_nu", "(m, 2) velocity error nu - nu_d")


class CooperativeController:
    """Dong & Farrell's controller for m differential-drive robots (Theorems 1 and 2):
    laws (13)-(14), or (20)-(21) with delays, under (18)-(19).

    Parameters
    ----------
    cfg
        Gains and options (``mu`` a scalar or one per robot).
    graph
        The communication graph (Assumption 1).
    offsets
        (m, 2) formation offsets p_j [m], summing to zero.
    wheel_radius, half_axle
        The robots' R_j and L_j [m] (scalars or (m,)): the only robot constants it knows.
    trajectory
        The reference (Assumption 2).
    delays
        (m,) constant per-sender communication delays delta_i [s]; None or all zero:
        Theorem 1.
    torque_limit
        The actuators' limit |tau| <= torque_limit [N m] per wheel, which
        ``cfg.adapt_when_saturated`` (false or directional) needs to know when to stop (19); None: no
        limit known (the law then never stops adapting).
    network
        Discrete messages on lossy, delayed, switching links (:mod:`.network`, beyond the
        paper) instead of ``delays`` (which must then be None): each evaluation sends the
        broadcasts of its instant and combines the values each robot holds; None: the
        paper's communication.
    delay_step_nodes
        How the plant commits broadcasts, which sets how the delay history interpolates
        them (:class:`.delay.MessageHistory`): 1, once per control period (MuJoCo); 3,
        three times per solver step (the ideal plant).

    With ``cfg.creep_adaptation`` (beyond the paper, docs/creep.md) the controller carries
    one more estimate per robot, theta_hat_j, which it integrates itself (explicit Euler
    between :meth:`commit` calls, as the MuJoCo plant integrates a_hat). The MuJoCo plant's
    compiled loop holds its own copy instead (:mod:`coopmj.kernels.mujoco_loop`),
    integrated the same way.
    """

    def __init__(
        self,
        cfg: ControllerCfg,
        graph: Graph,
        offsets: np.ndarray,
        wheel_radius,
        half_axle,
        trajectory: Trajectory,
        delays=None,
        torque_limit: float | None = None,
        network: NetworkSpec | None = None,
        delay_step_nodes: int = 1,
    ):
        m = graph.size
        self.cfg = cfg
        self.graph = graph
        self.offsets = np.asarray(offsets, dtype=float).reshape(m, 2)
        self.mu = cfg.mu_for(m)
        self.K = np.asarray(cfg.K, dtype=float)
        self.Gamma = np.asarray(cfg.Gamma, dtype=float)
        self.R = np.broadcast_to(np.asarray(wheel_radius, dtype=float), (m,)).copy()
        self.L = np.broadcast_to(np.asarray(half_axle, dtype=float), (m,)).copy()
        self.trajectory = trajectory
        delays = None if delays is None else np.broadcast_to(np.asarray(delays, float), (m,))
        self.history = (
            MessageHistory(delays, _H, step_nodes=delay_step_nodes)
            if delays is not None and np.any(delays > 0)
            else None
        )
        if network is not None and self.history is not None:
            raise ValueError("a network model carries its own delays: pass delays=None")
        self.network = None if network is None else Network(network)
        """The network model's message buffers (None: the paper's communication)."""
        box = cfg.estimate_bounds
        self.estimate_bounds = (
            np.array([[-np.inf, np.inf]] * 2)
            if box is None
            else np.array([box.mass, box.inertia], dtype=float)
        )
        """(2, 2) the projection box of (19), rows (mass, inertia) of [lo, hi]; infinite
        without ``cfg.estimate_bounds`` (projection is then the identity)."""
        self.torque_limit = torque_limit
        self._freeze_limit = (
            None
            if cfg.adapt_when_saturated is True or torque_limit is None
            else float(torque_limit)
        )
        self._directional = cfg.adapt_when_saturated == "directional"
        self.creep = cfg.creep_adaptation
        limit = math.inf if self.creep is None else self.creep.limit
        # theta_hat and its rate at the last commit, and that instant (docs/creep.md)
        self._creep_state = (np.zeros(m), np.zeros(m), 0.0)
        self._creep_pending = self._creep_state
        # The compiled law's creep buffer: theta_hat in, its rate out (see kernels.law).
        self._creep_buffer = np.zeros((m, 2))
        if self._freeze_limit is None:
            at_limit = ADAPT_AT_LIMIT
        else:
            at_limit = DIRECTIONAL_AT_LIMIT if self._directional else STOP_AT_LIMIT
        p, csr, limits = cfg, graph.csr, cfg.command_limits
        self.law: Law | None = Law(
            k3=float(p.k),
            K1=float(self.K[0]),
            K2=float(self.K[1]),
            Gamma1=float(self.Gamma[0]),
            Gamma2=float(self.Gamma[1]),
            h=_H,
            speed_limit=math.inf if limits is None else float(limits.speed),
            rate_limit=math.inf if limits is None else float(limits.rate),
            torque_limit=math.inf if torque_limit is None else float(torque_limit),
            at_limit=at_limit,
            corrected=p.law == "corrected",
            chained_gain=p.gain_frame == "chained",
            kinematic=p.dynamics == "kinematic",
            adapt=bool(p.adapt),
            project=bool(np.any(np.isfinite(self.estimate_bounds))),
            creep=self.creep is not None,
            creep_gain=0.0 if self.creep is None else float(self.creep.gain),
            creep_limit=limit,
            bounds=np.ascontiguousarray(self.estimate_bounds, dtype=float),
            offsets=np.ascontiguousarray(self.offsets),
            mu=self.mu,
            R=self.R,
            L=self.L,
            degree=np.ascontiguousarray(graph.degree, dtype=float),
            indptr=csr.indptr.astype(np.int64),
            cols=csr.indices.astype(np.int64),
            weights=csr.data.astype(float),
        )
        """The law's constants as the kernels of :mod:`coopmj.kernels.law` take them."""

    @cached_property
    def _kernels(self):
        """The law's kernels, imported at the first evaluation from Python: a plant whose
        loop is compiled ahead of time (:mod:`coopmj.aot`) calls the law inside that loop,
        and then the run never imports numba."""
        from ..kernels import law

        return law

    @cached_property
    def _read_history(self):
        """The delay history's read-out (:func:`coopmj.kernels.history.received`), imported
        as :attr:`_kernels` is."""
        from ..kernels.history import received

        return received

    @property
    def size(self) -> int:
        return self.graph.size

    def evaluate(
        self, t: float, pose: np.ndarray, nu: np.ndarray, a_hat: np.ndarray
    ) -> ControlOutput:
        """Torques (18) and update (19) at time t from poses (m, 3) with continuous headings,
        body velocities nu (m, 2) = (v, omega) and estimates a_hat (m, 2) = (m_hat, I_hat)."""
        k, law, m = self._kernels, self.law, self.size
        assert law is not None  # an oracle subclass (tests/oracle.py) has none
        ref = self.trajectory.chained_reference(t)
        pose = np.ascontiguousarray(pose, dtype=float)
        nu = np.ascontiguousarray(nu, dtype=float)
        a_hat = np.ascontiguousarray(a_hat, dtype=float)
        out = np.empty((m, WIDTH))
        s = np.empty((m, 2), complex)
        creep = self._creep_buffer
        if self.creep is not None:
            creep[:, 0] = theta = self.creep_estimate(t)
        if self.network is None and self.history is None:
            k.evaluate_current(pose, nu, a_hat, creep, ref, law, out, s)
        else:
            self._finish_compiled(t, pose, nu, a_hat, creep, ref, out, s)
        if self.creep is not None:
            self._creep_pending = (theta, creep[:, 1].copy(), t)
        return ControlOutput(out, s)

    def _finish_compiled(self, t, pose, nu, a_hat, creep, ref, out, s) -> None:
        """:meth:`evaluate`'s two passes, with the broadcasts received through the
        network model or the delay history in between."""
        k, law, m = self._kernels, self.law, self.size
        assert law is not None
        q3, delta = np.empty(m, complex), np.empty(m, complex)
        z = np.empty((m, 3), complex)
        k.local_terms(pose, nu, creep, ref, law, q3, z, delta, s)
        if self.network is not None:
            net = self.network
            held, weights, degree = net.exchange(t, s)
            links = net.law_on_links(law, weights, degree)
            k.finish_law(nu, a_hat, creep, ref, links, q3, z, delta, s, held, out)
        else:
            # The history's kernel: the values of history.received without numpy's
            # per-call cost (the ideal plant's snapshots read the history every sample).
            h, received = self.history, np.empty((m, 2), complex)
            assert h is not None
            self._read_history(
                *h.buffers(), h.delays, h.derivative_scale, h.step_nodes, t, s, received
            )
            k.finish_law(nu, a_hat, creep, ref, law, q3, z, delta, s, received, out)

    def apply_faults(self, values: np.ndarray, nu: np.ndarray) -> None:
        """The network model's faults (docs/network.md) on an evaluation's outputs
        ``values`` (m, WIDTH), in place, given the robots' velocities ``nu`` (m, 2): a
        stop_moving robot gets no wheel torque (it coasts), a removed one is braked to rest
        and held there by the fixed-gain velocity loop F = -K nu (K the law's gains,
        within the torque limit as every torque); neither adapts, since (19) would integrate
        errors of torques its law never applied. Nothing without a network model."""
        net = self.network
        if net is None or not net.halted.any():
            return
        halted, parked = net.halted, net.parked
        values[halted, TAU : TAU + 2] = 0.0
        values[halted, A_HAT_DOT : A_HAT_DOT + 2] = 0.0
        if parked.any():
            force = velocity_loop(nu[parked], np.zeros(2), self.K)
            values[parked, TAU : TAU + 2] = wheel_torques(force, self.R[parked], self.L[parked])

    def creep_estimate(self, t: float) -> np.ndarray:
        """theta_hat_j at time t >= the last commit (docs/creep.md): the committed value
        moved on by its rate then (explicit Euler), within the projection's limits."""
        theta, rate, t0 = self._creep_state
        if self.creep is None:
            return theta
        return np.clip(theta + (t - t0) * rate, -self.creep.limit, self.creep.limit)

    def commit(self, t: float, output: ControlOutput) -> None:
        """Record the broadcasts of an accepted step at time t (needed only with delays),
        and the creep estimate of the evaluation at t (with ``creep_adaptation``)."""
        if self.history is not None:
            self.history.push(t, output.broadcast)
        if self.creep is not None:
            theta, rate, t0 = self._creep_pending
            if self.network is not None and self.network.halted.any():
                rate = np.where(self.network.halted, 0.0, rate)  # halted robots stop adapting
            self._creep_state = (theta, rate, t0)
