"""Compiled kernels of the MuJoCo control loop (numba).

One control period ends and the next begins with one call, :func:`control_period`: read
the robots' state out of ``MjData``, check floor contacts, integrate the estimates over the
ended period, evaluate the law at the new instant and hold its torques. With a few robots
a control period costs about as much as MuJoCo's own physics step, so every Python
operation and every argument of that call counts (see ``benchmarks/throughput.py``).

The read-out computes what :func:`coopmj.plants.scene.read_states` does, plus the heading
unwrapping, wheel slip and floor contacts (``tests/oracle.py`` holds an array-wise version
of each, which the tests compare against).

The buffers' layout and the packed arguments are in :mod:`.loop_layout`.
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from . import layout
from .history import push, received
from .jit import kernel
from .law import finish_law, local_terms
from .loop_layout import (  # noqa: F401 (the layout, also read from here by the tests)
    A_HAT,
    ADR_CTRL,
    ADR_QPOS,
    ADR_QVEL,
    ADR_WHEEL_QVEL,
    BLOCK_DIVERGED,
    BLOCK_DONE,
    BLOCK_LAYOUT,
    CONTACT,
    COUNTERS,
    CREEP,
    F8_2A,
    GEOM_JOINT,
    GEOM_ROBOT,
    GEOM_ROLE,
    I4_2A,
    NU,
    PER_BLOCK,
    PER_CALL,
    POSE,
    RAW_HEADING,
    ROLE_CHASSIS,
    ROLE_WHEEL,
    SATURATED,
    SLIP,
    STATE_COLUMNS,
    STATE_WIDTH,
    TORQUE,
    History,
    LoopArgs,
    MjViews,
    Net,
    Taken,
)
from .network import deliver
from .records import F8_1, F8_2, F8_3, Law


@kernel
def read_robots(qpos, qvel, robot_adr, wheel_y, R, raw_theta, pose_out, nu_out, slip_out):
    """Poses with continuous heading (``pose_out[:, 2]`` and ``raw_theta`` carry it from the
    previous read), body velocities (v, omega) and wheel slip |v_centre - R omega_wheel|.

    Returns the largest slip, or NaN if any pose or velocity is not finite."""
    peak = 0.0
    for j in range(robot_adr.shape[0]):
        a, b = robot_adr[j, ADR_QPOS], robot_adr[j, ADR_QVEL]
        w, x, y, z = qpos[a + 3], qpos[a + 4], qpos[a + 5], qpos[a + 6]
        hx, hy, hz = 1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)
        yaw = math.atan2(hy, hx)
        # Unwrap: the heading moves by far less than pi per control step.
        step = yaw - raw_theta[j]
        step -= 2 * math.pi * math.floor((step + math.pi) / (2 * math.pi))
        raw_theta[j] = yaw
        vx, vy, vz = qvel[b], qvel[b + 1], qvel[b + 2]
        wx, wy, wz = qvel[b + 3], qvel[b + 4], qvel[b + 5]
        pose_out[j, 0], pose_out[j, 1] = qpos[a], qpos[a + 1]
        pose_out[j, 2] += step
        nu_out[j, 0] = (vx * hx + vy * hy) / math.hypot(hx, hy)
        nu_out[j, 1] = (
            2 * (x * z - w * y) * wx + 2 * (y * z + w * x) * wy + (1 - 2 * (x * x + y * y)) * wz
        )
        forward = hx * vx + hy * vy + hz * vz
        for k in range(2):
            centre = forward - wz * wheel_y[j, k]
            spin = qvel[robot_adr[j, ADR_WHEEL_QVEL + k]] + wy
            slip_out[j, k] = abs(centre - R * spin)
            peak = max(peak, slip_out[j, k])
        if not (
            math.isfinite(pose_out[j, 0] + pose_out[j, 1] + pose_out[j, 2])
            and math.isfinite(nu_out[j, 0] + nu_out[j, 1] + peak)
        ):
            return math.nan
    return peak


@kernel
def floor_contacts_into(ncon, pairs, points, floor, geom_info, xaxis, xanchor, R, tread, hit):
    """The robots with a part other than tyre tread or caster on the floor, accumulated into
    ``hit`` (m,) (set to 1): a chassis geom on the floor, or a wheel touching it off its
    tread (about the hinge axle: radial distance below 0.9 R, or axial offset beyond the
    tread half width + 0.1 R). Casters on the floor are expected and ignored.

    Returns whether any robot was hit in this call."""
    tol = 0.1 * R
    any_hit = False
    for c in range(ncon):
        g0, g1 = pairs[c, 0], pairs[c, 1]
        if g0 == floor:
            g = g1
        elif g1 == floor:
            g = g0
        else:
            continue
        role, robot = geom_info[g, GEOM_ROLE], geom_info[g, GEOM_ROBOT]
        if role == ROLE_CHASSIS:
            hit[robot] = 1
            any_hit = True
        elif role == ROLE_WHEEL:
            jnt = geom_info[g, GEOM_JOINT]
            rx = points[c, 0] - xanchor[jnt, 0]
            ry = points[c, 1] - xanchor[jnt, 1]
            rz = points[c, 2] - xanchor[jnt, 2]
            axial = rx * xaxis[jnt, 0] + ry * xaxis[jnt, 1] + rz * xaxis[jnt, 2]
            px, py, pz = (
                rx - axial * xaxis[jnt, 0],
                ry - axial * xaxis[jnt, 1],
                rz - axial * xaxis[jnt, 2],
            )
            radial = math.sqrt(px * px + py * py + pz * pz)
            if radial < R - tol or abs(axial) > tread + tol:
                hit[robot] = 1
                any_hit = True
    return any_hit


@kernel
def observe(ncon, contact_geom, contact_pos, loop):
    """After a control period: the saturation of the torques held over it and the state
    read into ``state`` (:func:`read_robots`), floor contacts (:func:`floor_contacts_into`)
    and the slip statistics, all counted in ``counters``.

    Returns False if the state is not finite or MuJoCo has counted a warning (``warnings``,
    MjData's counters, above ``warnings0``): it has then already reset or clamped something.
    ``loop``: the plant's :class:`.loop_layout.LoopArgs`."""
    warnings, warnings0, state, counters = loop.warnings, loop.warnings0, loop.state, loop.counters
    R, tread = loop.R, loop.tread
    for i in range(warnings.shape[0]):
        if warnings[i] > warnings0[i]:
            return False
    # The torques held over the ended period: count the wheels that were at the limit.
    hits = 0
    for j in range(state.shape[0]):
        hits += (state[j, SATURATED] > 0) + (state[j, SATURATED + 1] > 0)
    if hits:
        counters[0] += 1
        counters[1] += hits
    peak = read_robots(
        loop.qpos,
        loop.qvel,
        loop.robot_adr,
        loop.wheel_y,
        R,
        state[:, RAW_HEADING],
        state[:, POSE : POSE + 3],
        state[:, NU : NU + 2],
        state[:, SLIP : SLIP + 2],
    )
    if peak != peak:
        return False
    if floor_contacts_into(
        ncon,
        contact_geom,
        contact_pos,
        loop.floor,
        loop.geom_info,
        loop.xaxis,
        loop.xanchor,
        R,
        tread,
        state[:, CONTACT],
    ):
        counters[4] = 1.0
    counters[2] = max(counters[2], peak)
    if peak > loop.slip_threshold:
        counters[3] += 1
    return True


@kernel
def integrate_estimates(a_hat_dot, dt, bounds, creep_limit, state):
    """a_hat += dt a_hat_dot: (19) under the zero-order hold of one control period, then
    clipped to the projection box ``bounds`` (2, 2) (rows mass, inertia: [lo, hi]). The
    projected rate stops only at a bound, so a discrete step taken from inside can overshoot
    it; clipping (the identity for infinite bounds) keeps the estimates in the box.

    With ``creep_limit`` > 0, the creep estimate too (docs/creep.md): theta_hat += dt
    theta_hat', the rate the law computed at the start of the period (``state``'s second
    :data:`CREEP` column), clipped to [-creep_limit, creep_limit]: explicit Euler from the
    last evaluation, as :meth:`..control.controller.CooperativeController.creep_estimate`
    integrates it. 0: no creep estimate (its columns are left alone)."""
    for j in range(state.shape[0]):
        for i in range(2):
            a = state[j, A_HAT + i] + dt * a_hat_dot[j, i]
            if a < bounds[i, 0]:
                a = bounds[i, 0]
            elif a > bounds[i, 1]:
                a = bounds[i, 1]
            state[j, A_HAT + i] = a
        if creep_limit > 0.0:
            theta = state[j, CREEP] + dt * state[j, CREEP + 1]
            if theta < -creep_limit:
                theta = -creep_limit
            elif theta > creep_limit:
                theta = creep_limit
            state[j, CREEP] = theta


@kernel
def hold(tau, limit, back_emf, robot_adr, qvel, ctrl, state):
    """The law's wheel torques into ``ctrl`` and ``state`` (with the wheels at the limit
    flagged) for the coming control period. Returns False, with nothing held, if a torque
    is not finite.

    Without a speed limit (``back_emf`` 0) a torque is clipped to +-limit. With one, the
    motor is a DC motor whose drive voltage is bounded (beyond the paper,
    docs/motor_speed_limit.md): the actuator delivers ``ctrl - back_emf * omega`` (MuJoCo's
    affine bias), so the drive adds the back-EMF of the wheel speed omega read now and
    clips the sum (the voltage) to +-limit: the law's torque is delivered at the start of
    the period while it lies in [-limit - k omega, limit - k omega], and no torque at all
    at the no-load speed limit / k."""
    for j in range(tau.shape[0]):
        if not (math.isfinite(tau[j, 0]) and math.isfinite(tau[j, 1])):
            return False
    for j in range(tau.shape[0]):
        for k in range(2):
            emf = back_emf * qvel[robot_adr[j, ADR_WHEEL_QVEL + k]] if back_emf > 0.0 else 0.0
            x = tau[j, k] + emf
            at_limit = x >= limit or x <= -limit
            if at_limit:
                x = limit if x > 0 else -limit
            state[j, TORQUE + k] = x - emf
            state[j, SATURATED + k] = 1.0 if at_limit else 0.0
            ctrl[robot_adr[j, ADR_CTRL + k]] = x
    return True


@kernel
def measure(state, noise, pose_out, nu_out):
    """What the law measures: the state's pose and body velocity, plus the period's sensor
    noise ``noise`` (m, :data:`.loop_layout.NOISE_WIDTH`: x, y, theta, v, omega) when it has
    rows (none: no noise)."""
    noisy = noise.shape[0] > 0
    for j in range(state.shape[0]):
        for i in range(3):
            x = state[j, POSE + i]
            pose_out[j, i] = x + noise[j, i] if noisy else x
        for i in range(2):
            x = state[j, NU + i]
            nu_out[j, i] = x + noise[j, 3 + i] if noisy else x


@kernel
def apply_faults(row, net, law, nu, out, state):
    """The network model's faults at row ``row`` of ``net``'s inputs on the law's outputs
    ``out`` (m, layout.WIDTH), as :meth:`coopmj.control.controller.CooperativeController.apply_faults`
    applies them: a halted robot gets no wheel torque and does not adapt (nor does its
    creep estimate: its rate in ``state`` is zeroed); a parked one is braked by the
    fixed-gain velocity loop F = -K nu on its true velocity ``nu`` (m, 2), turned into
    wheel torques by Bbar^-1."""
    halted, parked = net.halted[row], net.parked[row]
    for j in range(halted.shape[0]):
        if not halted[j]:
            continue
        for i in range(2):
            out[j, layout.TAU + i] = 0.0
            out[j, layout.A_HAT_DOT + i] = 0.0
        state[j, CREEP + 1] = 0.0
        if parked[j]:
            fv = -law.K1 * (nu[j, 0] - 0.0)
            fw = -law.K2 * (nu[j, 1] - 0.0)
            R, L = law.R[j], law.L[j]
            out[j, layout.TAU] = R * (0.5 * fv + fw / (2 * L))
            out[j, layout.TAU + 1] = R * (0.5 * fv - fw / (2 * L))


@kernel
def record_net(net, row, target):
    """The network's per-sample record after instant ``row`` of ``net``'s inputs, packed
    into ``target`` (:attr:`.loop_layout.Taken.net`): links up, message ages per channel
    (NaN: none yet), messages received, robots active."""
    link_up, age = net.link_up[row], net.out.age
    e, i = link_up.shape[0], 0
    for c in range(e):
        target[i] = link_up[c]
        i += 1
    for c in range(age.shape[0]):
        target[i] = age[c] if math.isfinite(age[c]) else math.nan
        i += 1
    received = net.box.received
    for j in range(received.shape[0]):
        target[i] = received[j]
        i += 1
    active = net.active[row]
    for j in range(active.shape[0]):
        target[i] = active[j]
        i += 1


@kernel
def control_period(
    ncon: int,
    contact_geom: I4_2A,
    contact_pos: F8_2A,
    ref: F8_1,
    k: int,
    noise: F8_2,
    loop: LoopArgs,
    law: Law,
    history: History,
    net: Net,
) -> bool:
    """End one control period and start the next at instant ``k`` (t = k ``loop.dt``), law
    (13)-(14) or, with ``history``'s delays, (20)-(21) under (18)-(19): :func:`observe`;
    a_hat integrated with the a_hat' held over the ended period (still in ``loop.out``)
    and clipped to ``law.bounds``, and with the creep estimate theta_hat with its rate held
    in ``loop.state`` (:func:`integrate_estimates`); the law evaluated at t (reference
    ``ref``) on the measured state (:func:`measure`: the state plus ``noise``; the state
    buffer keeps the true one) into ``loop.out`` and ``loop.s``: its own terms
    (:func:`.law.local_terms`), the broadcasts as received (with delays, read from the
    history at t: :func:`.history.received`; with the network model, ``net.on``, the
    values each robot holds after :func:`.network.deliver` of instant k's messages, whose
    random inputs were drawn ahead, and ``net.law``'s per-entry weights),
    :func:`.law.finish_law`, with delays the new broadcasts stored at t
    (:func:`.history.push`), with the network model its faults (:func:`apply_faults`);
    :func:`hold` at ``law.torque_limit``. Returns False as soon as the state or the torques are not finite
    or MuJoCo has warned (see :func:`observe`), or if the history had no room (the caller
    makes room first: :meth:`coopmj.control.delay.MessageHistory.make_room`).

    Arguments: :data:`.loop_layout.PER_CALL`, then the plant's :class:`.loop_layout.LoopArgs`,
    the law's :class:`.records.Law`, the delay history's :class:`.loop_layout.History` and
    the network model's :class:`.loop_layout.Net`."""
    if not observe(ncon, contact_geom, contact_pos, loop):
        return False
    state, out, s = loop.state, loop.out, loop.s
    creep_limit = law.creep_limit if law.creep else 0.0
    integrate_estimates(
        out[:, layout.A_HAT_DOT : layout.A_HAT_DOT + 2], loop.dt, law.bounds, creep_limit, state
    )
    m = state.shape[0]
    pose, nu = np.empty((m, 3)), np.empty((m, 2))
    measure(state, noise, pose, nu)
    a_hat, creep = state[:, A_HAT : A_HAT + 2], state[:, CREEP : CREEP + 2]
    q3, delta = np.empty(m, np.complex128), np.empty(m, np.complex128)
    z = np.empty((m, 3), np.complex128)
    local_terms(pose, nu, creep, ref, law, q3, z, delta, s)
    if net.on:
        row = k - net.first[0]
        slots = net.box.slot_sent.shape[0]
        live, arrive, up = net.live[row], net.arrive[row], net.channel_up[row]
        deliver(k * loop.dt, k % slots, live, arrive, s, up, net.channels, net.box, net.out)
        net.last[0] = k
        finish_law(nu, a_hat, creep, ref, net.law, q3, z, delta, s, net.out.held, out)
        apply_faults(row, net, law, state[:, NU : NU + 2], out, state)
    elif history.delays.shape[0] == 0:
        finish_law(nu, a_hat, creep, ref, law, q3, z, delta, s, s, out)
    else:
        t = k * loop.dt
        times, values, count = history.times, history.values, history.fill
        got = np.empty((m, 2), np.complex128)
        received(times, values, count, history.delays, history.h, history.step_nodes, t, s, got)
        finish_law(nu, a_hat, creep, ref, law, q3, z, delta, s, got, out)
        if not push(times, values, count, t, s):
            return False
    tau = out[:, layout.TAU : layout.TAU + 2]
    return hold(tau, law.torque_limit, loop.back_emf, loop.robot_adr, loop.qvel, loop.ctrl, state)


@kernel
def copy_into(target, source):
    """``target[:, :] = source`` for two arrays of one 2-d shape, element by element.

    Why not the slice assignment: numba compiles, for every array-to-slice assignment, a
    shape-mismatch error whose message is formatted in compiled string code, and those
    string routines were 4.3 of the 19 s a first run spent compiling (measured with numba's
    compile events). The shapes here are equal by construction (the plant allocates the
    sample buffers from the state's own shapes)."""
    for i in range(source.shape[0]):
        for k in range(source.shape[1]):
            target[i, k] = source[i, k]


@intrinsic
def call_c(typingctx, address, first, second):
    """Call ``void f(void*, void*)`` at ``address`` with two pointers, all three passed as
    integers: ``mj_step(model, data)`` through MuJoCo's C API from compiled code.

    The addresses are arguments, never constants, because the library and the structs
    move from process to process while numba's cache keeps a kernel across processes: a
    kernel compiled with an address folded in would call into nowhere when loaded."""
    if not all(isinstance(t, types.Integer) for t in (address, first, second)):
        return None

    def codegen(context, builder, signature, args):
        ptr = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [ptr, ptr])
        function = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(function, [builder.inttoptr(args[1], ptr), builder.inttoptr(args[2], ptr)])
        return context.get_dummy_value()

    return types.void(address, first, second), codegen


@kernel
def run_periods(
    n: int,
    refs: F8_2,
    first: int,
    k: int,
    noise: F8_3,
    taken: Taken,
    mj: MjViews,
    loop: LoopArgs,
    law: Law,
    history: History,
    net: Net,
) -> tuple[int, int, int]:
    """``n`` whole control periods after the ``k`` run so far, physics included: for
    period i, ``mj.step[3]`` calls of ``mj_step`` through the C API (:func:`call_c`;
    ``mj.step`` = its address, the MjModel's and the MjData's) under the held torques, then
    :func:`control_period` at instant k + i + 1, whose reference is ``refs[first + i]`` and
    sensor noise ``noise[i]`` (``noise`` (n, m, NOISE_WIDTH), or no rows: no noise). The
    same work as stepping MuJoCo from Python and calling :func:`control_period`, period by
    period, with nothing between them. With delays, the history must have room for the
    block's n broadcasts (the caller cuts blocks where it fills).

    The contacts are read as :mod:`coopmj.plants.mujoco_c` lays them out
    (:class:`.loop_layout.MjViews`): ``ncon``, ``contact`` and ``arena`` are views of
    ``d->ncon``, ``d->contact`` and ``d->arena``, the arena is seen through ``arena_i32``
    and ``arena_f64``, and ``arena_layout`` gives its address, size, sizeof(mjContact) and
    the byte offsets of its ``geom`` and ``pos``. ``d->contact`` is read again after every
    period, as MuJoCo sets it anew in each collision pass.

    Samples are taken in the loop too, as the plant's ``snapshot`` takes them
    (:class:`.loop_layout.Taken`): after period ``taken.marks[j]`` (counted from 1,
    non-decreasing) the loop's ``state``, ``out`` and ``s`` are copied into row j of
    ``taken.state``, ``taken.out`` and ``taken.s`` (with the network model, its record
    into ``taken.net``: :func:`record_net`), and the contact column is cleared (contacts
    are reported per sample). With the network model, ``net``'s rows hold the block's
    inputs from instant k + 1 on.

    Returns (periods whose physics ran, status ``BLOCK_*``, samples taken); on a failure
    the last period run is the one that failed, as when a failed control period follows its
    physics, and no sample is taken after it."""
    step, ncon, contact, arena = mj.step, mj.ncon, mj.contact, mj.arena
    arena_i32, arena_f64, arena_layout = mj.arena_i32, mj.arena_f64, mj.arena_layout
    marks, state, out, s = taken.marks, loop.state, loop.out, loop.s
    function, model, data, nstep = step[0], step[1], step[2], step[3]
    size, geom_at, pos_at = arena_layout[2], arena_layout[3] // 4, arena_layout[4] // 8
    count = 0
    quiet = np.empty((0, noise.shape[2]))
    for i in range(n):
        for _ in range(nstep):
            call_c(function, model, data)
        m = np.int64(ncon[0])
        start = 0
        if m > 0:
            start = contact[0] - arena_layout[0]
            if (
                arena[0] != arena_layout[0]
                or start < 0
                or start % 8 != 0
                or start + m * size > arena_layout[1]
            ):
                return i + 1, BLOCK_LAYOUT, count
        rows = arena_i32[start // 4 : start // 4 + m * (size // 4)].reshape((m, size // 4))
        words = arena_f64[start // 8 : start // 8 + m * (size // 8)].reshape((m, size // 8))
        if not control_period(
            m,
            rows[:, geom_at : geom_at + 2],
            words[:, pos_at : pos_at + 3],
            refs[first + i],
            k + i + 1,
            noise[i] if noise.shape[0] > 0 else quiet,
            loop,
            law,
            history,
            net,
        ):
            return i + 1, BLOCK_DIVERGED, count
        while count < marks.shape[0] and marks[count] == i + 1:
            copy_into(taken.state[count], state)
            copy_into(taken.out[count], out)
            copy_into(taken.s[count], s)
            if net.on:
                record_net(net, k + i + 1 - net.first[0], taken.net[count])
            state[:, CONTACT] = 0.0
            count += 1
    return n, BLOCK_DONE, count
