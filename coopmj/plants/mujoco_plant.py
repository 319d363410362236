"""MuJoCo physics in the loop: robots driven by wheel torques, state read from ``MjData``.

Every ``control_dt`` the controller reads the robots' poses (continuous heading) and body
velocities (optionally with Gaussian sensor noise), computes wheel torques through
Bbar^-1, and those torques, clipped to the motor limit, are held over the physics steps of
the control period (zero-order hold). The estimates a_hat follow (19) with the same hold,
clipped to the controller's projection box (if any) after each period, and so does the
creep estimate theta_hat of ``controller.creep_adaptation`` (docs/creep.md).
The true masses and inertias exist only inside the compiled model.

Between two physics calls the loop makes one compiled call
(:func:`coopmj.kernels.mujoco_loop.control_period`; compiled at install, or by numba: :mod:`coopmj.aot`)
whenever the controller's law is compiled: with sensor noise (drawn in Python ahead of the
periods, the same numbers in the same order as drawn period by period), with constant
delays (the history's buffers read and appended to in that call) and with the network
model (its link states, losses, jitter and faults, which do not depend on the robots'
state, drawn ahead of the periods in the order :meth:`..control.network.Network.exchange`
draws them, :meth:`..control.network.Network.plan`; the delivery, the law with the held
values and the faults' torques in that call) too. Otherwise (a law without compiled
kernels, or ``cfg.fused`` off) the same steps run one by one from Python; the tests check
both paths agree.

With that call, whole blocks of periods up to the time the plant is advanced to run in one
compiled call that also steps MuJoCo, through its C API (:func:`coopmj.kernels.mujoco_loop.run_periods`,
:mod:`.mujoco_c`; ``cfg.compiled_physics``, see docs/performance.md): the same run, bit for
bit, as calling ``mj_step`` from Python period by period, without the Python in between.
Blocks end at pushes and payload changes, and where the delay history is full (it makes
room between two blocks, at the instant its own push would have).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import mujoco
import numpy as np

from ..aot.load import loop_kernels
from ..control.controller import ControlOutput
from ..heap import trim_heap
from ..kernels.layout import A_HAT_DOT, TAU, WIDTH
from ..kernels.loop_layout import (
    BLOCK_DONE,
    BLOCK_LAYOUT,
    COUNTERS,
    CREEP,
    NOISE_WIDTH,
    STATE_COLUMNS,
    STATE_WIDTH,
    History,
    LoopArgs,
    MjViews,
    Taken,
    net_record_width,
    no_net,
)
from . import mujoco_c
from .base import LoopController, PlantMetrics, Samples, SimulationDiverged, Snapshot
from .config import InitialState, MujocoPlantCfg
from .events import EventSchedule
from .scene import compose_scene, effective_parameters, read_states, robot_spec, settle

__all__ = ["MujocoPlant", "SLIP_THRESHOLD", "mujoco_warnings"]

SLIP_THRESHOLD = 0.02
"""Wheel slip [m/s] above which traction counts as exceeded (rolling creep is ~1 mm/s)."""

_REFERENCE_BLOCK = 256
"""Control instants whose reference is computed together (one vectorised call)."""

_SAMPLE_BLOCK_BYTES = 4 << 20
"""At most this many bytes of samples per compiled call of :meth:`MujocoPlant.samples`
(at least one sample): its buffers are allocated per call and live until the recorder has
copied them, so for 500 robots a whole block of references (128 samples, 22 MB) would
have added twice that to a run's peak memory, for nothing (the call costs microseconds)."""

_NETWORK_BLOCK_BYTES = 4 << 20
"""At most this many bytes of the network model's inputs drawn ahead of a block (at least
one period's; at most :data:`_REFERENCE_BLOCK` periods): a dense graph of many robots has
hundreds of thousands of channels, whose inputs for a whole block of references would
take a gigabyte. Blocks end where the drawn inputs do."""


def motor_back_emf(model: mujoco.MjModel, index, cfg: MujocoPlantCfg) -> float:
    """The motors' back-EMF constant k = torque_limit / no_load_speed [N m s] (0 without a
    speed limit), set into ``model``: each motor becomes MuJoCo's affine actuator
    ``ctrl - k omega`` on its wheel hinge (velocity-dependent bias, integrated implicitly by
    ``implicitfast`` like any actuator damping), so that a wheel spinning free under a
    voltage-limited drive tends to the no-load speed instead of running away. The drive's
    side (adding k omega to the command, clipping the voltage) is :func:`coopmj.kernels.mujoco_loop.hold`."""
    if cfg.no_load_speed is None:
        return 0.0
    if cfg.torque_limit is None:
        raise ValueError("no_load_speed needs a torque_limit (the stall torque)")
    k = float(cfg.torque_limit) / float(cfg.no_load_speed)
    ids = np.asarray(index.actuator_id).reshape(-1)
    model.actuator_biastype[ids] = mujoco.mjtBias.mjBIAS_AFFINE
    model.actuator_biasprm[ids, :3] = (0.0, 0.0, -k)
    return k


@contextmanager
def mujoco_warnings() -> Iterator[list[str]]:
    """Collect MuJoCo's warning texts into the yielded list, instead of MuJoCo printing them
    and appending them to MUJOCO_LOG.TXT in the working folder; the previous handler is put
    back on exit. The plant stops at any warning anyway (it watches MuJoCo's counters), so a
    sweep keeps the text in the point's row rather than in the terminal."""
    messages: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(messages.append)
    try:
        yield messages
    finally:
        mujoco.set_mju_user_warning(previous)


class MujocoPlant:
    """m MJCF robots in one MuJoCo model with the cooperative controller in the loop.

    Parameters
    ----------
    cfg
        The plant's configuration: true parameters, time steps, torque limit, sensor noise,
        whether to take the single compiled call per control period (``cfg.fused``)
        whenever the controller allows it, and whether to run whole blocks of them with
        the physics from compiled code (``cfg.compiled_physics``).
    initial
        The closed loop's state at t = 0.
    controller
        The controller in the loop; it sees only what it measures.
    robot
        The robot's MJCF spec (default: the shipped robot, :func:`.scene.robot_spec`).
    """

    def __init__(
        self,
        cfg: MujocoPlantCfg,
        initial: InitialState,
        controller: LoopController,
        *,
        robot: mujoco.MjSpec | None = None,
    ):
        m = initial.size
        if controller.history is not None and controller.history.step_nodes != 1:
            raise ValueError(
                "the MuJoCo plant commits one broadcast per control period: build its "
                "controller with delay_step_nodes=1"
            )
        if controller.torque_limit != cfg.torque_limit:
            # The compiled loop holds torques at the limit the law knows (one value).
            raise ValueError(
                f"the controller's torque_limit ({controller.torque_limit}) is not the "
                f"motors' ({cfg.torque_limit}): build it with the plant's"
            )
        self.cfg, self.controller = cfg, controller
        self.model, self.index = compose_scene(
            robot_spec() if robot is None else robot, cfg.mass, cfg.inertia, initial.pose
        )
        self.model.opt.timestep = cfg.physics_dt
        trim_heap()  # the compiler's freed memory (100 MB at 500 robots): see coopmj.heap
        self.data = mujoco.MjData(self.model)
        settle(self.model, self.data)
        self._set_velocity(initial.nu)
        mujoco.mj_forward(self.model, self.data)
        # Per-robot diagnostics recorded with every sample (see snapshot()); the last two as
        # 0/1: a wheel at the torque limit, a floor contact since the previous sample.
        self.extra_shapes = {"wheel_slip": (m, 2), "saturated": (m, 2), "floor_contact": (m,)}
        # The network model's record (docs/network.md), when the controller has one.
        self._network = controller.network
        if self._network is not None:
            self.extra_shapes.update(self._network.extra_shapes)
        if controller.creep is not None:  # its own estimate, beside a_hat (docs/creep.md)
            self.extra_shapes["creep_estimate"] = (m,)
        # What the reduced model (6) sees: wheel spin inertia adds to mass and inertia.
        m_eff, i_eff = effective_parameters(self.model, self.index)
        self._params = np.column_stack([m_eff, i_eff])
        self._substeps = round(cfg.control_dt / cfg.physics_dt)
        if (
            self._substeps < 1
            or abs(self._substeps * cfg.physics_dt - cfg.control_dt) > 1e-9 * cfg.control_dt
        ):
            # A held torque spans whole physics steps: any other ratio changes the period.
            raise ValueError(
                f"control_dt ({cfg.control_dt}) must be a whole multiple of physics_dt "
                f"({cfg.physics_dt})"
            )
        self._dt = cfg.control_dt
        self._limit = cfg.torque_limit
        self._back_emf = motor_back_emf(self.model, self.index, cfg)
        self._noise = cfg.noise
        self._rng = np.random.default_rng([cfg.noise_seed, 1])
        self._k = 0  # control steps taken; time = k * control_dt, no drift
        # Pushes and payload changes take effect at period boundaries: blocks stop there.
        self._events = EventSchedule(cfg.pushes, cfg.payloads, self.index.chassis_body)
        self._next_event = self._events.next_period()

        # Everything the loop updates lives in three buffers the kernels write in place.
        self._state = np.zeros((m, STATE_WIDTH))
        self._counters = np.zeros(COUNTERS)
        self._out, self._broadcast = np.zeros((m, WIDTH)), np.zeros((m, 2), complex)
        col = {name: self._state[:, a:b] for name, (a, b) in STATE_COLUMNS.items()}
        self._pose, self._nu, self.a_hat = col["pose"], col["nu"], col["a_hat"]
        self._slip, self._tau, self._saturated = col["slip"], col["tau"], col["saturated"]
        self._contact = col["contact"][:, 0]  # since the last snapshot
        self._creep = controller.creep is not None
        self._theta_hat = col["creep"][:, 0]  # the creep estimate (zero without it)
        # Index tuples of the columns a snapshot hands out (built once: indexing is cheaper).
        views: list[tuple[slice, slice | int]] = [
            (slice(None), slice(*STATE_COLUMNS[name]))
            for name in ("pose", "nu", "a_hat", "tau", "slip", "saturated")
        ]
        views.append((slice(None), STATE_COLUMNS["contact"][0]))
        self._views = tuple(views)
        self.a_hat[:] = initial.a_hat
        pose, _ = read_states(self.model, self.data, self.index)
        # Continuous heading on the branch of the initial pose (near theta_d(0)).
        self._pose[:, 2] = initial.pose[:, 2] + np.angle(
            np.exp(1j * (pose[:, 2] - initial.pose[:, 2]))
        )
        col["raw_heading"][:, 0] = pose[:, 2]

        # The kernels' arguments, bound once: MjData's arrays never move, and looking them up
        # again every period would cost more than the kernels themselves.
        d, idx, model = self.data, self.index, self.model
        robot_adr = np.column_stack(
            [idx.qpos_adr, idx.qvel_adr, idx.wheel_qvel_adr, idx.actuator_id]
        ).astype(np.int64)
        geom_info = np.column_stack(
            [idx.geom_role, idx.geom_robot, model.body_jntadr[model.geom_bodyid]]
        ).astype(np.int64)
        # MuJoCo's warning counters: any rise stops the run (see kernels.mujoco_loop.observe).
        self._warnings = d.warning.number
        self._warnings0 = self._warnings.copy()
        loop = LoopArgs(
            warnings=self._warnings,
            qpos=d.qpos,
            qvel=d.qvel,
            xaxis=d.xaxis,
            xanchor=d.xanchor,
            ctrl=d.ctrl,
            robot_adr=robot_adr,
            wheel_y=np.ascontiguousarray(idx.wheel_y, dtype=float),
            geom_info=geom_info,
            R=float(idx.geometry.wheel_radius),
            tread=float(idx.geometry.tread_half_width),
            floor=int(idx.floor_geom),
            slip_threshold=SLIP_THRESHOLD,
            warnings0=self._warnings0,
            back_emf=self._back_emf,
            dt=self._dt,
            state=self._state,
            counters=self._counters,
            out=self._out,
            s=self._broadcast,
        )
        # The compiled loop serves every controller with a compiled law, the network
        # model's too (its random inputs drawn ahead of each block: Network.plan).
        law = controller.law
        self.fused = cfg.fused and law is not None
        self._history = controller.history
        # Periods whose network inputs are drawn ahead of a block (unbounded without one).
        self._net_rows = np.iinfo(np.int64).max
        if self._network is not None:
            c, e = len(self._network.sender), len(self._network.links)
            per_period = 10 * c + 8 * e + 10 * m  # Net's live, arrive, channel_up, ...
            self._net_rows = int(min(_REFERENCE_BLOCK, max(1, _NETWORK_BLOCK_BYTES // per_period)))
        # A period's and a block's noise when there is none.
        self._quiet, self._quiet_block = np.zeros((0, NOISE_WIDTH)), np.zeros((0, m, NOISE_WIDTH))
        if self.fused and law is not None:
            # The fused loop's two kernels: compiled at install, or numba's (coopmj.aot).
            self._kernels = kernels = loop_kernels()
            self.kernels_compiled_ahead = kernels.compiled
            """Whether the loop runs the kernels compiled at install (else numba's JIT)."""
            # control_period's records after the per-period arguments (loop_layout.PER_CALL).
            net = (
                no_net(law)
                if self._network is None
                else self._network.block_record(law, self._net_rows)
            )
            self._period_args: tuple = (loop, law, self._history_record(m), net)
            self._control_period = kernels.control_period.bind(self._period_args)
        else:
            # The period's steps one by one from Python, with numba's kernels.
            from ..kernels.mujoco_loop import hold, integrate_estimates, observe

            self.kernels_compiled_ahead = False
            limit = np.inf if self._limit is None else float(self._limit)
            held = (limit, loop.back_emf, loop.robot_adr, loop.qvel, loop.ctrl, loop.state)
            self._observe = lambda ncon, geom, pos: observe(ncon, geom, pos, loop)
            self._hold = lambda tau: hold(tau, *held)
            self._integrate_estimates = integrate_estimates
            self._period_args = ()
        self._references, self._reference_k0 = np.empty((0, 8)), 0
        # run_periods' records after the per-block arguments (loop_layout.PER_BLOCK), when
        # whole blocks of periods, physics included, run in one compiled call.
        block_args = self._bind_blocks() if self.fused and cfg.compiled_physics else ()
        self.compiled_physics = bool(block_args)
        if block_args:
            self._mj_views = block_args[0]
            self._run_periods = kernels.run_periods.bind(block_args)
        # advance() takes no samples: empty marks and sample buffers.
        self._no_samples = Taken(
            np.zeros(0, dtype=np.int64),
            np.zeros((0, m, STATE_WIDTH)),
            np.zeros((0, m, WIDTH)),
            np.zeros((0, m, 2), complex),
            np.zeros((0, 0)),
        )
        # A sample's packed network record (Taken.net): its width, 0 without one.
        self._net_width = (
            0 if self._network is None else net_record_width(len(self._network.links), m)
        )

        # The first instant: read, evaluate, hold (out is still zero: nothing to integrate,
        # and no torque was held before: no saturation to count). A failure is reported by
        # the first advance(), so that the runner records the start and says why it stopped.
        self._failed_at_start = not self._end_period()
        self._counters[2:4] = 0.0  # the settled start's slip is not part of the run

    def _history_record(self, m: int) -> History:
        """The delay history's buffers and constants as the loop's kernels take them (empty
        without delays)."""
        h = self._history
        if h is None:
            empty = np.zeros(0)
            return History(
                empty, np.zeros((0, m, 2), complex), np.zeros(1, np.int64), empty, 0.0, 1
            )
        times, values, count = h.buffers()
        delays = np.array(h.delays, dtype=float)  # a writeable copy, as the record says
        return History(times, values, count, delays, h.derivative_scale, h.step_nodes)

    def _make_room(self, t: float) -> int:
        """Room in the delay history for broadcasts from time t on, as its own push would
        make it (:meth:`..control.delay.MessageHistory.make_room`): how many periods the
        loop can now run before it is full again (unbounded without delays). Rebinds the
        loop's kernels if the buffers moved."""
        h = self._history
        if h is None:
            return np.iinfo(np.int64).max
        h.make_room(t)
        times, values, count = h.buffers()
        loop, law, record, net = self._period_args
        if times is not record.times or values is not record.values:
            record = record._replace(times=times, values=values)
            self._period_args = (loop, law, record, net)
            self._control_period = self._kernels.control_period.bind(self._period_args)
            if self.compiled_physics:
                self._run_periods = self._kernels.run_periods.bind(
                    (self._mj_views, *self._period_args)
                )
        return len(times) - int(count[0])

    def _noise_draws(self, n: int) -> np.ndarray:
        """The sensor noise of the next n periods, (n, m, NOISE_WIDTH) (no rows without
        noise): per period the pose's (m, 3), then the velocity's (m, 2), scaled by the
        noise's standard deviations; the same numbers whether drawn a period or a block at
        a time."""
        c, m = self._noise, self._state.shape[0]
        if not c.active:
            return self._quiet_block
        draws = self._rng.normal(size=(n, NOISE_WIDTH * m))
        noise = np.empty((n, m, NOISE_WIDTH))
        noise[:, :, :3] = draws[:, : 3 * m].reshape(n, m, 3) * [c.position, c.position, c.heading]
        noise[:, :, 3:] = draws[:, 3 * m :].reshape(n, m, 2) * [c.velocity, c.yaw_rate]
        return noise

    def _bind_blocks(self) -> tuple:
        """run_periods' constant arguments, or () with a warning if MuJoCo's C API cannot
        be used here (the run then takes one mj_step call from Python per period)."""
        try:
            step = np.array(
                [
                    mujoco_c.mj_step_address(),
                    self.model._address,
                    self.data._address,
                    self._substeps,
                ],
                dtype=np.int64,
            )
            views = mujoco_c.data_views(self.data)
        except mujoco_c.Unavailable as exc:
            warnings.warn(
                f"MuJoCo's C API is not usable ({exc}): stepping from Python instead",
                RuntimeWarning,
                stacklevel=3,
            )
            return ()
        return (MjViews(step, *views), *self._period_args)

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

    def _reference(self, k: int) -> np.ndarray:
        """(q_d, w1, w1', w1'', w2, w2') at instant k, from a block computed ahead."""
        i = k - self._reference_k0
        if not 0 <= i < len(self._references):
            times = (k + np.arange(_REFERENCE_BLOCK)) * self._dt
            block = self.controller.trajectory.chained_reference(times)
            self._references, self._reference_k0, i = np.ascontiguousarray(block), k, 0
        return self._references[i]

    def _end_period(self) -> bool:
        """Read the state after a control period, integrate a_hat over it, evaluate the law
        at the new instant and hold its torques; False if the state or the torques are not
        finite, or MuJoCo has warned."""
        contact = self.data.contact  # a view of the current ncon contacts
        if self.fused:
            k, network = self._k, self._network
            self._make_room(self.time)
            noise = self._noise_draws(1)[0] if self._noise.active else self._quiet
            if network is not None:
                network.plan(k, 1, self._dt)
            ok = self._control_period(
                self.data.ncon, contact.geom, contact.pos, self._reference(k), k, noise
            )
            if network is not None:
                network.settle()
            return ok
        if not self._observe(self.data.ncon, contact.geom, contact.pos):
            return False
        self._integrate_estimates(
            self._out[:, A_HAT_DOT : A_HAT_DOT + 2],
            self._dt,
            self.controller.estimate_bounds,
            0.0,  # the controller integrates its creep estimate itself on this path
            self._state,
        )
        t = self.time
        out = self.controller.evaluate(t, *self._measure(self._pose, self._nu), self.a_hat)
        self.controller.commit(t, out)
        if self._creep:
            self._theta_hat[:] = self.controller.creep_estimate(t)
        self._out[:], self._broadcast[:] = out.values, out.broadcast
        self.controller.apply_faults(self._out, self._nu)
        return self._hold(self._out[:, TAU : TAU + 2])

    def _measure(self, pose: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What the controller measures on the step-by-step path: the state plus this
        period's sensor noise, drawn as the compiled loop's are (:meth:`_noise_draws`)."""
        if not self._noise.active:
            return pose, nu
        noise = self._noise_draws(1)[0]
        return pose + noise[:, :3], nu + noise[:, 3:]

    @property
    def periods(self) -> int:
        """Control periods run so far."""
        return self._k

    def _apply_events(self) -> None:
        """Pushes and payload changes due at the period about to run (see :mod:`.events`);
        a payload change also moves the truth recorded beside the estimates."""
        if self._k < self._next_event:
            return
        if self._events.apply(self._k, self.model, self.data):
            self._params = np.column_stack(effective_parameters(self.model, self.index))
        self._next_event = self._events.next_period()

    def _step_physics(self) -> None:
        """The physics of one control period (MuJoCo steps under the held torques): with
        :meth:`_close_period`, one period of the step-by-step path."""
        self._apply_events()
        mujoco.mj_step(self.model, self.data, nstep=self._substeps)
        self._k += 1

    def _close_period(self) -> None:
        """Close the period that :meth:`_step_physics` ran: read the state, update the
        estimates, evaluate the law, hold its torques; raise :class:`SimulationDiverged`
        as :meth:`advance` does."""
        if not self._end_period():
            self._unstable("non-finite state or torque")

    def advance(self, t_end: float) -> None:
        if self._failed_at_start:
            self._unstable("non-finite initial state or torque")
        k_end = math.ceil((t_end - 1e-9) / self._dt)
        if not self.compiled_physics:
            while self._k < k_end:
                self._step_physics()
                self._close_period()
            return
        while self._k < k_end:
            if not self._run_block(k_end, self._no_samples)[1]:
                self._unstable("non-finite state or torque")

    def _run_block(self, k_end: int, taken: Taken) -> tuple[int, bool]:
        """One call of run_periods: periods up to k_end, or to the end of the current block
        of references (the same blocks as period by period, hence the same reference
        values), taking the samples ``marks`` asks for. Returns how many it took, and
        False if the last period failed as :meth:`_close_period` fails."""
        self._apply_events()
        self._reference(self._k + 1)
        first = self._k + 1 - self._reference_k0
        room = self._make_room((self._k + 1) * self._dt)
        n = int(
            min(
                k_end - self._k,
                len(self._references) - first,
                self._next_event - self._k,
                room,
                self._net_rows,
            )
        )
        noise = self._noise_draws(n)
        if self._network is not None:
            self._network.plan(self._k + 1, n, self._dt)
        ran, status, count = self._run_periods(n, self._references, first, self._k, noise, taken)
        if self._network is not None:
            self._network.settle()
        self._k += ran
        if status == BLOCK_LAYOUT:
            raise RuntimeError(
                f"MuJoCo's contacts left the arena at t = {self.time:.4g} s "
                "(a layout the C API path did not expect); run with compiled_physics off"
            )
        return count, status == BLOCK_DONE

    def samples(self, times: np.ndarray) -> Iterator[Samples]:
        """Snapshots at ``times`` (increasing), as :func:`..sim.loop.drive` would yield them
        (a time not after the plant's own: snapshotted without advancing), but taken
        inside the compiled loop and handed out in stacked blocks (within one block of
        references, and of at most :data:`_SAMPLE_BLOCK_BYTES`), for a consumer that does
        not look at the plant between samples.
        Without :attr:`compiled_physics`, one snapshot per block. Raises
        :class:`SimulationDiverged` after yielding the samples taken before it."""
        ks = np.ceil((np.asarray(times, dtype=float) - 1e-9) / self._dt).astype(np.int64)
        i, m = 0, self._state.shape[0]
        sample_bytes = m * (STATE_WIDTH + WIDTH + 4) * 8  # a sample's rows of the 3 buffers
        per_call = max(1, _SAMPLE_BLOCK_BYTES // sample_bytes)
        while i < len(ks):
            if ks[i] <= self._k or not self.compiled_physics:
                if ks[i] > self._k:
                    self.advance(float(times[i]))
                yield self._stack(self.snapshot())
                i += 1
                continue
            if self._failed_at_start:
                self._unstable("non-finite initial state or torque")
            # The samples that fall in the current block of references.
            self._reference(self._k + 1)
            last = self._reference_k0 + len(self._references) - 1
            j = i + int(np.searchsorted(ks[i:], last, side="right"))
            j = min(j, i + per_call)
            n = max(j - i, 1)
            taken_state = np.empty((n, m, STATE_WIDTH))
            taken_out = np.empty((n, m, WIDTH))
            taken_s = np.empty((n, m, 2), complex)
            taken_net = np.empty((n, self._net_width) if self._net_width else (0, 0))
            at = ks[i:j]
            buffers = Taken(at - self._k, taken_state, taken_out, taken_s, taken_net)
            taken, ok = self._run_block(int(at[-1]) if j > i else last, buffers)
            if taken:
                yield self._samples(at * self._dt, *buffers[1:], taken)
            if not ok:
                self._unstable("non-finite state or torque")
            i += taken

    def _samples(self, t, state, out, s, net, n: int) -> Samples:
        """The first n samples of a block's buffers, as views (each block has its own)."""
        t, state = t[:n], state[:n]
        pose, nu, a_hat, tau, slip, saturated, contact = (
            state[(slice(None), *v)] for v in self._views
        )
        extras = {"wheel_slip": slip, "saturated": saturated, "floor_contact": contact}
        if self._network is not None:
            e, m = len(self._network.links), state.shape[1]
            net = net[:n]
            extras["link_active"] = net[:, :e]
            extras["message_age"] = net[:, e : 3 * e].reshape(n, e, 2)
            extras["messages_received"] = net[:, 3 * e : 3 * e + m]
            extras["robot_active"] = net[:, 3 * e + m :]
        if self._creep:
            extras["creep_estimate"] = state[:, :, CREEP]
        return Samples(t, pose, nu, a_hat, ControlOutput(out[:n], s[:n]), tau, self._params, extras)

    @staticmethod
    def _stack(snap: Snapshot) -> Samples:
        """One snapshot as a block of one sample."""
        return Samples(
            np.array([snap.t]),
            snap.pose[None],
            snap.nu[None],
            snap.a_hat[None],
            ControlOutput(snap.control.values[None], snap.control.broadcast[None]),
            snap.tau[None],
            snap.params_true,
            {k: v[None] for k, v in snap.extras.items()},
        )

    def _unstable(self, reason: str) -> None:
        warned = np.flatnonzero(self._warnings > self._warnings0)
        names = [mujoco.mjtWarning(i).name for i in warned]
        raise SimulationDiverged(
            f"MuJoCo physics went unstable at t = {self.time:.4g} s: {', '.join(names) or reason}"
        )

    def snapshot(self) -> Snapshot:
        # One copy of the state buffer, handed out as views: a snapshot is taken every
        # recorded sample, and eight small copies cost more than the physics of a period.
        state = self._state.copy()
        self._contact.fill(0.0)  # contacts are reported per sample
        pose, nu, a_hat, tau, slip, saturated, contact = (state[v] for v in self._views)
        extras = {"wheel_slip": slip, "saturated": saturated, "floor_contact": contact}
        if self._network is not None:
            extras.update(self._network.record())
        if self._creep:
            extras["creep_estimate"] = state[:, CREEP]
        return Snapshot(
            self.time,
            pose,
            nu,
            a_hat,
            ControlOutput(self._out.copy(), self._broadcast.copy()),
            tau,
            self._params,
            extras,
        )

    def physics_view(self) -> tuple[Any, Any, Any] | None:
        """The live model and data, for displays to mirror (never written)."""
        return self.model, self.data, self.index

    def metrics(self) -> PlantMetrics:
        """Physics honesty: torque limits, traction, chassis contacts."""
        steps = max(self._k, 1)  # control periods run
        wheels = steps * 2 * self._state.shape[0]
        saturated_steps, saturated_wheels, slip_peak, slip_over, contact = self._counters
        metrics: PlantMetrics = {
            "torque_limit": self._limit,
            "no_load_speed": self.cfg.no_load_speed,
            "torque_saturation_fraction": saturated_steps / steps,
            "torque_saturation_fraction_wheels": saturated_wheels / wheels,
            "wheel_slip_peak": float(slip_peak),
            "wheel_slip_threshold": SLIP_THRESHOLD,
            "traction_exceeded_fraction": slip_over / steps,
            "traction_exceeded": bool(slip_over > 0),
            "chassis_floor_contact": bool(contact),
            "physics_dt": self.model.opt.timestep,
            "control_dt": self._dt,
        }
        if self._network is not None:
            metrics.update(self._network.metrics())
        return metrics
