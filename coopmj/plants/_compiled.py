"""Compiled read-out of the robots' state from ``MjData`` for the control loop (numba).

Same quantities as :func:`.scene.read_states` and :func:`.scene.wheel_slip` (the readable
reference, which the tests compare against), plus the heading unwrapping, in one pass over
the robots instead of ~40 small numpy operations per control step.
"""

from __future__ import annotations

import math

import numba


@numba.njit(cache=True, nogil=True)
def read_robots(qpos, qvel, qpos_adr, qvel_adr, wheel_qvel_adr, wheel_y, R, raw_theta, theta,
                pose_out, nu_out, slip_out):
    """Poses with continuous heading (``theta`` and ``raw_theta`` updated in place), body
    velocities (v, omega) and wheel slip |v_centre - R omega_wheel| of every robot.

    Returns the largest slip, or NaN if any pose or velocity is not finite."""
    peak = 0.0
    for j in range(qpos_adr.shape[0]):
        a, b = qpos_adr[j], qvel_adr[j]
        w, x, y, z = qpos[a + 3], qpos[a + 4], qpos[a + 5], qpos[a + 6]
        hx, hy, hz = 1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)
        yaw = math.atan2(hy, hx)
        # Unwrap: the heading moves by far less than pi per control step.
        step = yaw - raw_theta[j]
        step -= 2 * math.pi * math.floor((step + math.pi) / (2 * math.pi))
        theta[j] += step
        raw_theta[j] = yaw
        vx, vy, vz = qvel[b], qvel[b + 1], qvel[b + 2]
        wx, wy, wz = qvel[b + 3], qvel[b + 4], qvel[b + 5]
        pose_out[j, 0], pose_out[j, 1], pose_out[j, 2] = qpos[a], qpos[a + 1], theta[j]
        nu_out[j, 0] = (vx * hx + vy * hy) / math.hypot(hx, hy)
        nu_out[j, 1] = 2 * (x * z - w * y) * wx + 2 * (y * z + w * x) * wy + (1 - 2 * (x * x + y * y)) * wz
        forward = hx * vx + hy * vy + hz * vz
        for k in range(2):
            centre = forward - wz * wheel_y[j, k]
            spin = qvel[wheel_qvel_adr[j, k]] + wy
            slip_out[j, k] = abs(centre - R * spin)
            peak = max(peak, slip_out[j, k])
        if not (math.isfinite(pose_out[j, 0] + pose_out[j, 1] + pose_out[j, 2])
                and math.isfinite(nu_out[j, 0] + nu_out[j, 1] + peak)):
            return math.nan
    return peak


@numba.njit(cache=True, nogil=True)
def clip_torques(tau, limit, out):
    """out = tau clipped to +-limit; returns how many wheels were at the limit."""
    hits = 0
    for j in range(tau.shape[0]):
        for k in range(2):
            x = tau[j, k]
            if x >= limit:
                out[j, k] = limit
                hits += 1
            elif x <= -limit:
                out[j, k] = -limit
                hits += 1
            else:
                out[j, k] = x
    return hits


@numba.njit(cache=True, nogil=True)
def floor_contacts_into(ncon, pairs, points, floor, geom_role, geom_robot, geom_joint, xaxis,
                        xanchor, R, tread, hit):
    """:func:`.scene.floor_contacts`, accumulated into ``hit`` (m,) bool: a chassis geom on
    the floor, or a wheel touching it off its tread (about the hinge axle: radial distance
    below 0.9 R, or axial offset beyond the tread half width + 0.1 R)."""
    tol = 0.1 * R
    for c in range(ncon):
        g0, g1 = pairs[c, 0], pairs[c, 1]
        if g0 == floor:
            g = g1
        elif g1 == floor:
            g = g0
        else:
            continue
        role = geom_role[g]
        if role == 1:  # ROLE_CHASSIS
            hit[geom_robot[g]] = True
        elif role == 2:  # ROLE_WHEEL
            jnt = geom_joint[g]
            rx = points[c, 0] - xanchor[jnt, 0]
            ry = points[c, 1] - xanchor[jnt, 1]
            rz = points[c, 2] - xanchor[jnt, 2]
            axial = rx * xaxis[jnt, 0] + ry * xaxis[jnt, 1] + rz * xaxis[jnt, 2]
            px, py, pz = rx - axial * xaxis[jnt, 0], ry - axial * xaxis[jnt, 1], rz - axial * xaxis[jnt, 2]
            radial = math.sqrt(px * px + py * py + pz * pz)
            if radial < R - tol or abs(axial) > tread + tol:
                hit[geom_robot[g]] = True
